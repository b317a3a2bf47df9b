"""First calls of the windmill's static solve and modal analysis in a new process, then a
design loop of static solves (``python benchmarks/probes/first_call_static.py elastic
[1000]``): the first ``solve_static`` (its solve and section-evaluation programs traced,
compiled, run), a second one, the first and a second ``solve_modes``, and then ``n``
static solves in a row, in all and the median of the last ten.  The persistent compilation
cache is off.  Compare two trees side by side with ``PYTHONPATH=<tree> python ...``."""
import os
import sys
import time

os.environ["JFVBEAM_NO_CACHE"] = "1"
import numpy as np  # noqa: E402

import jfvbeam as jf  # noqa: E402
from jfvbeam.examples import windmill as W  # noqa: E402

blades, n = (sys.argv[1] if len(sys.argv) > 1 else "elastic"), int(sys.argv[2]) if len(sys.argv) > 2 else 1000
model, params, ids = W.build_windmill(blades, omega=30.0)


def timed(f):
    t = time.perf_counter()
    out = f()
    return out, time.perf_counter() - t


_, s1 = timed(lambda: jf.solve_static(model, params))
_, s2 = timed(lambda: jf.solve_static(model, params))
_, m1 = timed(lambda: jf.solve_modes(model, params))
_, m2 = timed(lambda: jf.solve_modes(model, params))
ts = [timed(lambda: jf.solve_static(model, params))[1] for _ in range(n)]
print(f"{jf.__file__.split('/jfvbeam/')[0]} {blades}: static first {s1:.2f} s, again {1e3 * s2:.1f} ms; modes first "
      f"{m1:.2f} s, again {1e3 * m2:.1f} ms; {n} more static solves {sum(ts):.2f} s, last ten median "
      f"{1e3 * np.median(ts[-10:]):.1f} ms", flush=True)
