"""Phases of the windmill's first ``simulate`` call, thread by thread (``python
benchmarks/probes/first_call_phases.py elastic|rigid [air]``, the library's defaults): every
XLA compilation, compilation-cache read and write, disk-program export, read and write, with
its start and end (seconds since the process started) and its thread, and a summary line:
the call's start to the loop's quick compilation, that compilation, and its end to the end
of the run.  It wraps JAX's private compiler functions (``jax._src.compiler``,
``jax._src.compilation_cache``).  The caches are off unless ``JFVBEAM_CACHE_DIR`` is set
(a new folder: a user's very first process); compare two trees with ``PYTHONPATH=<tree>``."""
import functools
import os
import sys
import threading
import time

T0 = time.perf_counter()
if not os.environ.get("JFVBEAM_CACHE_DIR"):
    os.environ["JFVBEAM_NO_CACHE"] = "1"
EVENTS = []


def wrap(owner, name, label):
    f = getattr(owner, name)

    @functools.wraps(f)
    def timed(*a, **k):
        t = time.perf_counter()
        try:
            return f(*a, **k)
        finally:
            EVENTS.append((t - T0, time.perf_counter() - T0, threading.current_thread().name[:16], label))

    setattr(owner, name, timed)


from jax import export  # noqa: E402
from jax._src import compilation_cache, compiler  # noqa: E402

wrap(compiler, "backend_compile_and_load", "XLA compile")
wrap(compilation_cache, "get_executable_and_time", "cache read")
wrap(compilation_cache, "put_executable_and_time", "cache write")
wrap(export, "deserialize", "program deserialize")

import jfvbeam as jf  # noqa: E402
from jfvbeam import programs  # noqa: E402
from jfvbeam.analyses import dynamic  # noqa: E402

wrap(programs, "_write", "program write")
wrap(programs, "_read", "program read")
wrap(programs, "_exported", "program (read or export)")
wrap(dynamic, "_run_loop", "run (wait + segments)")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_compile import _windmill  # noqa: E402

blades, air = sys.argv[1], "air" in sys.argv[2:]
model, params, _ = _windmill(blades, air)
t_call = time.perf_counter() - T0
del EVENTS[:]
jf.simulate(model, params, 1.0, 0.005, save_every=2)
t_done = time.perf_counter() - T0
for a, b, thread, label in sorted(EVENTS):
    if b - a >= 0.005:
        print(f"{a:6.2f} {b:6.2f} {b - a:5.2f} s  {thread:16s} {label}")
loop = [(a, b) for a, b, th, n in EVENTS if n == "XLA compile" and th.startswith("jfvbeam-compile")]
run_end = max(b for a, b, th, n in EVENTS if n.startswith("run"))
mode = "caches off" if os.environ.get("JFVBEAM_NO_CACHE") else "cache " + os.environ["JFVBEAM_CACHE_DIR"]
if loop:
    a, b = max(loop, key=lambda x: x[1] - x[0])
    print(f"{jf.__file__.split('/jfvbeam/')[0]} {blades}{' in air' if air else ''} ({mode}): first call "
          f"{t_done - t_call:.2f} s; call start to the loop's quick compile {a - t_call:.2f} s, that compile "
          f"{b - a:.2f} s, its end to the run's end {run_end - b:.2f} s")
else:
    print(f"{jf.__file__.split('/jfvbeam/')[0]} {blades}{' in air' if air else ''} ({mode}): first call "
          f"{t_done - t_call:.2f} s (no loop compiled: read from the cache)")
