"""Shared test set-up: float64, persistent compilation cache (via jfvbeam), plotting off-screen."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

import jfvbeam  # noqa: E402,F401  (enables float64 and the compilation cache)
