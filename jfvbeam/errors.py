"""Exceptions and solver status codes."""

from __future__ import annotations

import enum

__all__ = ["ModelError", "SolverError", "Status"]


class ModelError(ValueError):
    """Invalid model input, raised when the model is built; the message names the item."""


class SolverError(RuntimeError):
    """A solver failed; the message states where (load step / time) and why."""


class Status(enum.IntEnum):
    """Result code carried out of jitted solvers."""

    SUCCESS = 0
    MAX_ITERATIONS = 1  # Newton did not converge in the allowed iterations
    NONFINITE = 2  # NaN/inf in residual or update (singular Jacobian, blow-up)
    STEP_TOO_SMALL = 3  # step cutting reached the minimum step
    DIVERGED = 4  # converged steps, but the solution blew up (huge strains, non-finite state)
    ROTATION_TOO_LARGE = 5  # a node rotation from the reference beyond the differentiable range
    ERROR_TOO_LARGE = 6  # the local error estimate stayed above ``error_tol`` at the minimum step

    def describe(self):
        return {
            0: "converged",
            1: "Newton did not converge within the iteration limit",
            2: "non-finite residual or Newton update (singular Jacobian or divergence)",
            3: "step size cut below the minimum without convergence",
            4: "the solution diverged (a section strain above 10, a curvature above 1000 / model size, "
               "or a non-finite state): a physical or numerical instability (try rho_inf < 1 or a smaller step)",
            5: "a node rotation from the reference exceeds 0.9 pi, beyond the range of the one-increment "
               "(total-Lagrangian) form used for derivatives",
            6: "the local error estimate (corrector minus predictor) stayed above error_tol at the "
               "smallest step allowed by max_cuts",
        }[int(self)]
