"""Command line: ``jfvbeam <case> [options]``."""

from __future__ import annotations

import argparse
import os
import sys


def _cantilever(args):
    import numpy as np

    from .examples.cantilever import run_cantilever

    os.makedirs(args.out, exist_ok=True)
    report = run_cantilever(n_elements=args.elements, out=args.out)
    for line in report:
        print(line)
    return 0


def main(argv=None):
    p = argparse.ArgumentParser(prog="jfvbeam", description="Finite-volume beams and multibody dynamics in JAX.")
    sub = p.add_subparsers(dest="case", required=True)
    c = sub.add_parser("cantilever", help="Timoshenko cantilever: linear, nonlinear and buckling analyses")
    c.add_argument("--elements", type=int, default=4, help="number of three-node beam elements (default 4)")
    c.add_argument("--out", default="results/cantilever", help="output folder for plots and data")
    c.set_defaults(func=_cantilever)
    args = p.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
