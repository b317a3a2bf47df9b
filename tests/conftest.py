"""Shared test set-up: float64, persistent compilation cache (via jfvbeam), plotting off-screen."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import jfvbeam  # noqa: E402,F401  (enables float64 and the compilation cache)
