"""Fused small products in the step's kernels, side by side in one process
(``python benchmarks/probes/step_fused_products.py [Ns] [rounds] [problems]``, default
N = 4,16 and 4 rounds, problems P5,P6,P6c,P3): CPU ms per step on one core, best of ``rounds``
runs interleaved between ``small.FUSED`` = False (the kinematics, rigid-body inertia and
joints with ``@`` products, as before 2026-12-18) and True (broadcast multiply-adds that XLA
fuses).  P6c is P6 with consistent beam inertia, P3 the step-loaded cantilever with
consistent inertia and generalised-alpha at dt = 2e-3 (bench_peers' point).  Each variant is traced with its
own model, so one process holds both programs; ``dz`` is the largest difference of the
trajectories (m)."""
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import _bench_env  # noqa: E402,F401  (one core, settings of the benchmarks)

os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
import numpy as np  # noqa: E402
from bench_dynamics import fresh, p3_model, p5_model, p6_model  # noqa: E402

import jfvbeam as jf  # noqa: E402
from jfvbeam import small  # noqa: E402

Ns = [int(x) for x in (sys.argv[1] if len(sys.argv) > 1 else "4,16").split(",")]
rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 4
names = (sys.argv[3] if len(sys.argv) > 3 else "P5,P6,P6c").split(",")
problems = {"P5": (lambda n: p5_model(n), 1.0, 1e-3, "ms"), "P6": (lambda n: p6_model(n), 2.0, 1e-3, "ms"),
            "P6c": (lambda n: p6_model(n, inertia="consistent"), 2.0, 1e-3, "ms"),
            "P3": (lambda n: p3_model(n, "consistent"), 1.0, 2e-3, "galpha")}
variants = (False, True)
for N in Ns:
    for name in names:
        mk, t_end, dt, kind = problems[name]
        runs = {}
        for b in variants:
            small.FUSED = b  # read when the loop is traced
            model, params, _ = mk(N)
            t0 = time.perf_counter()
            sim = jf.simulate(model, fresh(params), t_end, dt, integrator=kind, rho_inf=0.6,
                              raise_on_failure=False)
            runs[b] = (model, params, time.perf_counter() - t0, sim)
        best = dict.fromkeys(variants, np.inf)
        for _ in range(rounds):
            for b in variants:
                model, params = runs[b][:2]
                t = time.process_time()
                sim = jf.simulate(model, fresh(params), t_end, dt, integrator=kind, rho_inf=0.6,
                              raise_on_failure=False)
                best[b] = min(best[b], 1e3 * (time.process_time() - t) / int(sim.steps))
        ref = runs[variants[0]][3].position
        print(f"{name} N={N:3d}: " + ", ".join(
            f"fused {b}: first call {runs[b][2]:.1f} s, {best[b]:.3f} ms/step, "
            f"dz {float(np.max(np.abs(runs[b][3].position - ref))):.1e}" for b in variants)
            + f"; ratio {best[True] / best[False]:.2f}", flush=True)
