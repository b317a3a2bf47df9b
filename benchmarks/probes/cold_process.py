"""What a new process waits for before the windmill's first results (``python
benchmarks/probes/cold_process.py elastic|rigid [air] [defaults]``, windmills as
``bench_compile.py`` builds them, ``air`` and ``defaults`` as in ``first_call_windmill.py``):
seconds to import the library, to build the model (in air: two builds and the rotor's
aerodynamic torque, which sets the generator's), and of the first ``simulate`` call (1 s at
dt = 0.005 s), each with its CPU seconds, and the XLA programs compiled while building.
The caches are off (``JFVBEAM_NO_CACHE=1``) unless ``JFVBEAM_CACHE_DIR`` is set: run twice
with a new directory for a user's first process (empty caches) and the next one.  Compare
two trees side by side with ``PYTHONPATH=<tree> python ...``.  ``NEWTON='<json>'`` changes
``simulate``'s default Newton options (e.g. ``{"linear_solver": "dense"}``)."""
import inspect
import json
import logging
import os
import sys
import time

if not os.environ.get("JFVBEAM_CACHE_DIR"):
    os.environ["JFVBEAM_NO_CACHE"] = "1"
t0, c0 = time.perf_counter(), time.process_time()
import jax  # noqa: E402

_compiles = []


class _Count(logging.Handler):
    def emit(self, record):
        if record.getMessage().startswith("Finished XLA compilation"):
            _compiles.append(record.getMessage())


jax.config.update("jax_log_compiles", True)
_log = logging.getLogger("jax")
_log.setLevel(logging.DEBUG)
_log.addHandler(_Count())
_log.propagate = False
import jfvbeam as jf  # noqa: E402

t1, c1 = time.perf_counter(), time.process_time()
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_compile import _windmill  # noqa: E402

blades, air, defaults = sys.argv[1], "air" in sys.argv[2:], "defaults" in sys.argv[2:]
model, params, ids = _windmill(blades, air)
t2, c2 = time.perf_counter(), time.process_time()
built = len(_compiles)
jax.config.update("jax_log_compiles", False)
opts = {} if defaults else dict(newton_options=jf.NewtonOptions(jacobian_reuse=2))
if os.environ.get("NEWTON"):  # e.g. NEWTON='{"linear_solver": "dense"}': simulate's default Newton options, changed
    default = inspect.signature(jf.simulate).parameters["newton_options"].default
    opts = dict(newton_options=default._replace(**json.loads(os.environ["NEWTON"])))
s = jf.simulate(model, params, 1.0, 0.005, save_every=2, **opts)
t3, c3 = time.perf_counter(), time.process_time()
print(f"{jf.__file__.split('/jfvbeam/')[0]} {blades}{' in air' if air else ''}{' (defaults)' if defaults else ''}: "
      f"import {t1 - t0:.2f} s (CPU {c1 - c0:.2f}), build {t2 - t1:.2f} s (CPU {c2 - c1:.2f}, {built} XLA programs), "
      f"first call {t3 - t2:.2f} s (CPU {c3 - c2:.2f}); in all {t3 - t0:.2f} s; "
      f"sum of the last positions {s.position[-1].sum():.12g} m")
