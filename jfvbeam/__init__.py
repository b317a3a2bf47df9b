"""jfvbeam: geometrically exact finite-volume beams and multibody dynamics in JAX.

The three-node finite-volume beam of Ghiringhelli, Masarati & Mantegazza (AIAA J. 38(1),
2000), the beam element of MBDyn.  Float64 throughout; SI units.
"""

import os as _os

# A threaded OpenBLAS makes the small dense LAPACK calls inside jitted Newton loops 10-100x
# slower on few-core machines; effective only if numpy was not imported yet.
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from . import _config  # noqa: E402,F401  (float64, compilation cache)
from . import beamdyn, export, mbdyn, plotting, rotations, section_data, timefunctions
from .analyses.dynamic import Simulation, simulate, trajectory
from .analyses.modal import ModalResult, eigen_structure, eigenvalues, linearize, natural_frequencies, solve_modes
from .analyses.buckling import BucklingResult, solve_buckling
from .analyses.static import Equilibrium, equilibrium, evaluate, solve_linear_static, solve_static
from .errors import ModelError, SolverError, Status
from .model import Model, ModelBuilder, Params, RotatingFrame, scale_loads, set_load, with_rotating_frame
from .newton import NewtonOptions
from .results import SectionForces, StaticSolution
from .sections import MassProperties, Section, stiffness_from_constants
from .state import State, initial_state
from .sweeps import stack, sweep, unstack

__all__ = [
    "rotations",
    "mbdyn",
    "beamdyn",
    "section_data",
    "export",
    "plotting",
    "timefunctions",
    "simulate",
    "trajectory",
    "equilibrium",
    "Equilibrium",
    "eigenvalues",
    "eigen_structure",
    "natural_frequencies",
    "stack",
    "unstack",
    "sweep",
    "solve_modes",
    "linearize",
    "ModalResult",
    "Simulation",
    "ModelBuilder",
    "Model",
    "Params",
    "Section",
    "MassProperties",
    "stiffness_from_constants",
    "solve_static",
    "solve_linear_static",
    "solve_buckling",
    "BucklingResult",
    "evaluate",
    "State",
    "initial_state",
    "StaticSolution",
    "SectionForces",
    "NewtonOptions",
    "ModelError",
    "SolverError",
    "Status",
    "set_load",
    "scale_loads",
    "RotatingFrame",
    "with_rotating_frame",
]

__version__ = "0.1.0"
