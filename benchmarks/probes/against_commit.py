"""CPU ms per step of ``simulate``'s defaults on benchmark problems, for comparing two trees
back to back: ``git worktree add /tmp/base <rev>``, then
``PYTHONPATH=/tmp/base python benchmarks/probes/against_commit.py old P3:4,P4:16`` and
``python benchmarks/probes/against_commit.py new P3:4,P4:16`` (problems of step_ab.py; the
benchmark helpers come from this checkout, jfvbeam from ``PYTHONPATH`` when set)."""
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import _bench_env  # noqa: E402,F401

os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
import numpy as np  # noqa: E402
from bench_dynamics import fresh, p3_model, p5_model, p6_model  # noqa: E402
from bench_peers import p4_model  # noqa: E402

import jfvbeam as jf  # noqa: E402

# the problems of step_ab.py too (it imports them: this file runs on older trees as well)
PROBLEMS = {"P5": (p5_model, 1.0, 1e-3, "ms"), "P6": (p6_model, 2.0, 1e-3, "ms"),
            "P6c": (lambda n: p6_model(n, inertia="consistent"), 2.0, 1e-3, "ms"),
            "P3": (lambda n: p3_model(n, "consistent"), 1.0, 2e-3, "galpha"),
            "P3l": (lambda n: p3_model(n, "lumped"), 1.0, 1e-3, "ms"),
            "P4": (p4_model, 2.5, 1e-3, "ms")}


def main(tag, specs):
    for spec in specs.split(","):
        prob, N = spec.split(":")
        N = int(N)
        mk, t_end, dt, kind = PROBLEMS[prob]
        m, p, _ = mk(N)

        def run():
            return jf.simulate(m, fresh(p), t_end, dt, integrator=kind, rho_inf=0.6)

        sim = run()
        best = 1e9
        for _ in range(3):
            t = time.process_time()
            sim = run()
            best = min(best, time.process_time() - t)
        print(f"{tag} {prob} N={N}: {1e3 * best / sim.steps:.3f} ms/step, its {np.sum(sim.iterations) / sim.steps:.2f}, Jacobians {sim.jacobians / sim.steps:.2f}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
