"""Run time of the windmill's time loop, compile apart (``python
benchmarks/probes/windmill_runs.py``): 2 s at dt = 0.005 s with ``simulate``'s defaults,
rigid and elastic blades, best and median of 5 runs after a first one, with the Newton
Jacobians and iterations (the same counts in two trees mean the same iteration path).
Compare trees side by side with ``PYTHONPATH=<tree> python ...``, alternating."""
import os
import time
os.environ.setdefault("JFVBEAM_TIERED", "0")  # the optimised loop at once
import numpy as np, jfvbeam as jf
from jfvbeam.examples import windmill as W
out = []
for blades in ("rigid", "elastic"):
    model, params, ids = W.build_windmill(blades, omega=30.0)
    jf.simulate(model, params, 2.0, 0.005, save_every=2)
    ts = []
    for i in range(5):
        t = time.perf_counter(); s = jf.simulate(model, params, 2.0, 0.005, save_every=2); ts.append(time.perf_counter() - t)
    out.append(f"{blades} best {min(ts):.3f} s median {np.median(ts):.3f} jac {s.jacobians} its {int(s.iterations.sum())}")
print(jf.__file__.split("/jfvbeam/")[0], "; ".join(out))
