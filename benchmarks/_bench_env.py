"""Environment for timing runs, set on import (before numpy and jax are imported).

Single-threaded BLAS (a threaded OpenBLAS beside XLA's threads made small dense solves
10-100x slower on the 2-core machine), single-threaded Eigen inside XLA, and jfvbeam's
persistent compilation cache off, so that "compile" means a real compilation.  Values
already in the environment are respected.  Import it first: ``import _bench_env``.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
if "xla_cpu_multi_thread_eigen" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_cpu_multi_thread_eigen=false").strip()
