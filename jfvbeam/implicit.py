"""Implicit differentiation of converged Newton solutions (implicit function theorem).

A solver finds ``z*(theta)`` with ``r(theta, z*) = 0`` on the free unknowns.  Its derivative
is never obtained by differentiating the Newton iterations; instead

    J dz = - (dr/dtheta) dtheta,    J = dr/dz at z*,

one linear solve with the Jacobian the solver already knows how to build.  The rule is
written as a ``jax.custom_jvp``: forward mode uses it directly, reverse mode transposes it
(the linear solve is transposable), ``vmap`` batches it.  The primal solve may contain
``while_loop`` s and status flags: they are evaluated, never differentiated.
"""

from __future__ import annotations

from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from . import banded, gather
from .newton import solve_equilibrated

__all__ = ["implicit_root"]


def _zero_tangent(x):
    x = jnp.asarray(x)
    if jnp.issubdtype(x.dtype, jnp.inexact):
        return jnp.zeros_like(x)
    return np.zeros(x.shape, dtype=jax.dtypes.float0)


def implicit_root(residual: Callable, jacobian: Callable, solver: Callable, free: np.ndarray, plan=None):
    """Wrap ``solver`` so that its root is differentiable in ``theta`` by the IFT.

    ``residual(theta, z) -> r`` (like ``z``), ``jacobian(theta, z) -> J`` (n, n) dense,
    ``solver(theta, z0) -> (z, info)`` the primal solve (``info``: any pytree, e.g. status
    and iteration counts, given zero tangents).  ``free``: indices of the unknowns that are
    solved for (the others stay fixed, with zero derivative).  All traced inputs must be
    passed through ``theta`` (a pytree); the callables must not close over tracers.
    With a :class:`~jfvbeam.banded.BandedPlan` ``plan``, ``jacobian`` returns its bands
    and the solve is the block-tridiagonal one.  Returns ``root(theta, z0) -> (z, info)``.
    """
    free = np.asarray(free)

    @jax.custom_jvp
    def root(theta, z0):
        return solver(theta, z0)

    @root.defjvp
    def root_jvp(primals, tangents):
        theta, z0 = primals
        dtheta, _ = tangents
        z, info = root(theta, z0)
        J = jacobian(theta, z)
        _, dr = jax.jvp(lambda th: residual(th, z), (theta,), (dtheta,))
        if plan is None:
            dzf = solve_equilibrated(J[jnp.ix_(free, free)], -dr[free])
        else:
            dzf = banded.solve_free(plan, banded.factor(J), -dr[free])
        dz = gather.put(z.shape[0], free, dzf)
        return (z, info), (dz, jax.tree_util.tree_map(_zero_tangent, info))

    return root


@jax.custom_jvp
def least_squares(A, b):
    """Minimum-norm least-squares solution of ``A x = b`` (singular values below 1e-12 of
    the largest dropped), differentiable even where ``A`` has repeated or zero singular
    values: ``dx = A^+ (db - dA x)`` (the derivative within the range of ``A^T``)."""
    return jnp.linalg.pinv(A, rtol=1e-12) @ b


@least_squares.defjvp
def _least_squares_jvp(primals, tangents):
    A, b = primals
    dA, db = tangents
    P = jnp.linalg.pinv(A, rtol=1e-12)
    x = P @ b
    return x, P @ (db - dA @ x)
