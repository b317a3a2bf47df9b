"""Whole ``simulate`` calls of P5 (consistent start included), 0.2 s at dt = 1e-3 s, per
step, second call (``python benchmarks/probes/p5_simulate.py [N ...]``, default 64 256);
public API only, so two trees compare side by side with ``PYTHONPATH=<tree>``."""
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
import _bench_env  # noqa: E402, F401

import jfvbeam as jf  # noqa: E402
from bench_dynamics import P5, p5_model  # noqa: E402

for n in map(int, sys.argv[1:] or ["64", "256"]):
    model, params, _ = p5_model(n)
    jf.simulate(model, params, 0.2, P5["dt"], save_every=10)
    t = time.perf_counter()
    s = jf.simulate(model, params, 0.2, P5["dt"], save_every=10)
    dt = time.perf_counter() - t
    print(f"{jf.__file__.split('/jfvbeam/')[0]} P5 N={n}: {1e3 * dt / s.steps:.3f} ms per step ({dt:.2f} s for "
          f"{s.steps} steps), {int(s.iterations.sum())} iterations, {s.jacobians} Jacobians, "
          f"tip z {s.position[-1, -1, 2]:.9e}", flush=True)
