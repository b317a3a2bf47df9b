"""The time loop's beam kernel, side by side in one process
(``python benchmarks/probes/step_element_last.py [Ns] [rounds]``, default N = 4,16,32 and 4 rounds):
P5 and P6 (``bench_dynamics``), CPU ms per step on one core, best of ``rounds`` runs
interleaved between ``dynamic.STEP_BATCHED_MIN_ELEMENTS`` = 64 (the per-element kernel below
64 beams, as before 2026-12-18) and 1 (the element-last kernel at every size).  Each
variant is traced with its own model, so one process holds both programs; ``dz`` is the
largest difference of the trajectories (m)."""
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import _bench_env  # noqa: E402,F401  (one core, settings of the benchmarks)

os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
import numpy as np  # noqa: E402
from bench_dynamics import fresh, p5_model, p6_model  # noqa: E402

import jfvbeam as jf  # noqa: E402
from jfvbeam.analyses import dynamic  # noqa: E402

Ns = [int(x) for x in (sys.argv[1] if len(sys.argv) > 1 else "4,16,32").split(",")]
rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 4
variants = (64, 1)
for N in Ns:
    for name, mk, t_end in (("P5", p5_model, 1.0), ("P6", p6_model, 2.0)):
        runs = {}
        for b in variants:
            dynamic.STEP_BATCHED_MIN_ELEMENTS = b  # read when the loop is traced
            model, params, _ = mk(N)
            t0 = time.perf_counter()
            sim = jf.simulate(model, fresh(params), t_end, 1e-3, rho_inf=0.6, raise_on_failure=False)
            runs[b] = (model, params, time.perf_counter() - t0, sim)
        best = dict.fromkeys(variants, np.inf)
        for _ in range(rounds):
            for b in variants:
                model, params = runs[b][:2]
                t = time.process_time()
                sim = jf.simulate(model, fresh(params), t_end, 1e-3, rho_inf=0.6, raise_on_failure=False)
                best[b] = min(best[b], 1e3 * (time.process_time() - t) / int(sim.steps))
        ref = runs[variants[0]][3].position
        print(f"{name} N={N:3d}: " + ", ".join(
            f"from {b}: first call {runs[b][2]:.1f} s, {best[b]:.3f} ms/step, "
            f"dz {float(np.max(np.abs(runs[b][3].position - ref))):.1e}" for b in variants)
            + f"; ratio {best[1] / best[64]:.2f}", flush=True)
