"""Shared test set-up: float64, persistent compilation cache (via jfvbeam), plotting off-screen."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

# CI starts cold, so writing JAX's persistent compilation cache gains the test process
# nothing; and once (2026-12-17) a 2-core CI run died with a segfault inside JAX's cache
# writer (compilation_cache.put_executable_and_time).  Off under CI; on for developers.
if os.environ.get("CI"):
    os.environ.setdefault("JFVBEAM_NO_CACHE", "1")

import jfvbeam  # noqa: E402,F401  (enables float64 and the compilation cache)
