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


def _windmill(args):
    from .examples.windmill_report import write_report

    os.makedirs(args.out, exist_ok=True)
    lines = write_report(args.case, args.blades, args.out, dt=args.dt, rho_inf=args.rho_inf, t_end=args.t_end,
                         collective_deg=args.collective, progress=not args.quiet, vtk_every=args.vtk,
                         inflow=args.inflow)
    for line in lines:
        print(line)
    return 0


def main(argv=None):
    p = argparse.ArgumentParser(prog="jfvbeam", description="Finite-volume beams and multibody dynamics in JAX.")
    sub = p.add_subparsers(dest="case", required=True)
    c = sub.add_parser("cantilever", help="Timoshenko cantilever: linear, nonlinear and buckling analyses")
    c.add_argument("--elements", type=int, default=4, help="number of three-node beam elements (default 4)")
    c.add_argument("--out", default="results/cantilever", help="output folder for plots and data")
    c.set_defaults(func=_cantilever)
    w = sub.add_parser(
        "windmill",
        help="the paper's elastic windmill in ground resonance (in vacuo or in air)",
        description="The windmill of Ghiringhelli, Masarati & Mantegazza (2000): a 7.5 m tower, a 1 m fairing and a "
                    "three-blade articulated rotor.  Writes plots (PNG) and data (CSV, and NetCDF when xarray is "
                    "installed) of the tower internal forces at 0.792 m, the hub path in the rotor plane, the hub "
                    "speed and the blade flap and lag angles, and ends with the line 'growth rate: <value> 1/s' "
                    "(envelope of the hub's in-plane motion; > 0 unstable).",
    )
    w.add_argument("--case", default="vacuum-unstable", choices=["vacuum-stable", "vacuum-unstable", "gust", "recovery"],
                   help="vacuum-stable: 20 rad/s in vacuo; vacuum-unstable: 30 rad/s in vacuo (ground resonance); "
                        "gust: 20 rad/s in a 20 m/s stream raised to 25 m/s between 3 and 5 s (the rotor speeds up "
                        "into the unstable range); recovery: the same stream put back to 20 m/s at 5.2 s "
                        "(default: vacuum-unstable)")
    w.add_argument("--blades", default="rigid", choices=["rigid", "elastic"],
                   help="rigid blades (one body each) or elastic blades (two beams each, axial damping); default rigid")
    w.add_argument("--out", default="results/windmill", help="output folder (default results/windmill)")
    w.add_argument("--dt", type=float, default=0.005, help="time step, s (default 0.005, the paper's)")
    w.add_argument("--rho-inf", type=float, default=0.6, help="asymptotic spectral radius of the integrator (default 0.6)")
    w.add_argument("--t-end", type=float, default=None, help="simulated time, s (default: the case's own)")
    w.add_argument("--collective", type=float, default=2.0, help="collective pitch in air, degrees (default 2)")
    w.add_argument("--inflow", default="none", choices=["none", "momentum"],
                   help="in air: free stream only (default) or a uniform induced velocity from axial momentum "
                        "theory at the 20 m/s trim, held fixed")
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    w.add_argument("--vtk", type=int, default=0, metavar="EVERY",
                   help="also write a ParaView time series (OUT/vtk/*.pvd) of every EVERY-th output (default 0: none)")
    w.set_defaults(func=_windmill)
    args = p.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
