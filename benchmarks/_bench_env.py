"""Environment for timing runs, set on import (before numpy and jax are imported).

Single-threaded BLAS (a threaded OpenBLAS beside XLA's threads made small dense solves
10-100x slower on the 2-core machine), single-threaded Eigen inside XLA, and jfvbeam's
persistent compilation cache off, so that "compile" means a real compilation, and
time loops, static solves and linearisations compiled optimised at once (``JFVBEAM_TIERED=0``: no quick executable first).  Values
already in the environment are respected.  Import it first: ``import _bench_env``.

The process is also pinned to one core (``JFVBEAM_BENCH_ALL_CORES=1`` keeps them all):
XLA's CPU runtime runs a program's independent kernels on a pool of one thread per core,
and on small models the second thread mostly waits for work, so the process's CPU time
was 1.4-1.8x its wall time (P5, N = 4 and 16) while the peers (MBDyn) are timed on one
thread.  Pinned, CPU time equals wall time.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
os.environ.setdefault("JFVBEAM_TIERED", "0")  # time loops optimised at once (no quick executable first)
if "xla_cpu_multi_thread_eigen" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_cpu_multi_thread_eigen=false").strip()

if os.environ.get("JFVBEAM_BENCH_ALL_CORES") != "1" and hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
