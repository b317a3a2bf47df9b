"""Timeline of the windmill's first ``simulate`` call, from JAX's own compile log
(``python benchmarks/probes/first_call_timeline.py elastic|rigid [air] [defaults]``): when
the stepping loop (``run``) and the consistent start (``<lambda>``) finished tracing,
lowering to StableHLO and XLA compilation, seconds since the process started, and each
phase's duration; the loop's XLA compilation runs in a background thread while the start
traces, compiles and runs.  ``air`` and ``defaults`` as in ``first_call_windmill.py``.
The log's own cost adds 0.1-0.3 s to the first call.  Compare two trees side by side with
``PYTHONPATH=<tree> python ...``."""
import logging
import os
import sys
import time

os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
T0 = time.perf_counter()


class _Phases(logging.Handler):
    def emit(self, record):
        m = record.getMessage()
        if m.startswith("Finished") and ("run" in m or "<lambda>" in m) and float(m.split(" in ")[-1].split()[0]) > 0.01:
            print(f"{time.perf_counter() - T0:6.2f} s  {m}", flush=True)


import jax  # noqa: E402

jax.config.update("jax_log_compiles", True)
_log = logging.getLogger("jax")
_log.setLevel(logging.DEBUG)
_log.addHandler(_Phases())
_log.propagate = False

import jfvbeam as jf  # noqa: E402
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_compile import _windmill  # noqa: E402

blades, air, defaults = sys.argv[1], "air" in sys.argv[2:], "defaults" in sys.argv[2:]
model, params, ids = _windmill(blades, air)  # as bench_compile.py builds them
opts = {} if defaults else dict(newton_options=jf.NewtonOptions(jacobian_reuse=2))
print(f"{time.perf_counter() - T0:6.2f} s  model built", flush=True)
t = time.perf_counter()
jf.simulate(model, params, 1.0, 0.005, save_every=2, **opts)
print(f"{time.perf_counter() - T0:6.2f} s  first call done: {time.perf_counter() - t:.2f} s", flush=True)
