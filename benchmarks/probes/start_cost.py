"""Cost of the time loop's consistent start (initial accelerations and multipliers) on
P5 / P6 chains of N elements (``python benchmarks/probes/start_cost.py [N ...]``, default
64 256 1000): the start program alone (best of 3, compile apart), by the banded LU that
``simulate`` takes from ``dynamic.START_BANDED_MIN`` free unknowns and by the dense
least squares (an SVD; skipped above 3 100 free unknowns), with the largest difference of
the two starts' accelerations."""
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
import _bench_env  # noqa: E402, F401
import jax  # noqa: E402
import numpy as np  # noqa: E402

import bench_dynamics as B  # noqa: E402
from jfvbeam.analyses import dynamic as D  # noqa: E402
from jfvbeam.state import initial_state  # noqa: E402


def timed(model, params, dense):
    def start(p):
        saved = D._start_plan
        if dense:
            D._start_plan = lambda m, k, *solver: None
        try:
            return D._initial(model, "ms", p, initial_state(p))[1].a
        finally:
            D._start_plan = saved
    f = jax.jit(start)
    t = time.perf_counter()
    a = f(params).block_until_ready()
    first = time.perf_counter() - t
    best = min((lambda t0: (f(params).block_until_ready(), time.perf_counter() - t0)[1])(time.perf_counter())
               for _ in range(3))
    return np.asarray(a), first - best, best


for n in map(int, sys.argv[1:] or ["64", "256", "1000"]):
    for name, make in (("P5", B.p5_model), ("P6", B.p6_model)):
        model, params, _ = make(n)
        nf = len(model.free_dofs)
        a_b, c_b, t_b = timed(model, params, False)
        line = f"{name} N={n} ({nf} free unknowns): banded start {1e3 * t_b:.2f} ms (compile {c_b:.1f} s)"
        if nf <= 3100:
            a_d, c_d, t_d = timed(model, params, True)
            line += (f", dense least squares {1e3 * t_d:.1f} ms (compile {c_d:.1f} s), ratio {t_b / t_d:.4f}; "
                     f"largest difference {np.abs(a_b - a_d).max():.2e} of {np.abs(a_d).max():.2e} m/s^2")
        print(line, flush=True)
