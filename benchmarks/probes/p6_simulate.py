"""Whole ``simulate`` calls of P6 (the flexible pendulum, 2 s at dt = 1e-3 s, rho_inf = 0.6,
as ``bench_dynamics`` runs it), per step, best and median of 5 calls after a first one
(``python benchmarks/probes/p6_simulate.py [N ...]``, default 16 64); public API only, so
two trees compare side by side with ``PYTHONPATH=<tree>``."""
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
import _bench_env  # noqa: E402, F401

import jfvbeam as jf  # noqa: E402
from bench_dynamics import P6, p6_model  # noqa: E402

for n in map(int, sys.argv[1:] or ["16", "64"]):
    model, params, _ = p6_model(n)
    run = lambda: jf.simulate(model, params, P6["t_end"], P6["dt"], integrator="ms", rho_inf=P6["rho"],  # noqa: E731
                              save_every=2)
    run()
    ts = []
    for _ in range(5):
        t = time.perf_counter()
        s = run()
        ts.append(time.perf_counter() - t)
    print(f"{jf.__file__.split('/jfvbeam/')[0]} P6 N={n}: {1e3 * min(ts) / s.steps:.3f} ms per step best, "
          f"{1e3 * np.median(ts) / s.steps:.3f} median, {int(s.iterations.sum())} iterations, "
          f"tip z {s.position[-1, -1, 2]:.9e}", flush=True)
