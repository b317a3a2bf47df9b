"""Newton's method inside ``lax.while_loop`` with scaled tests, equilibrated solves, a status.

Convergence is tested per physical quantity: force residuals divided by a force scale,
moment residuals by force scale x length scale, constraint residuals by the length scale;
displacement updates by the length scale, rotation-parameter updates as they are
(multiplier updates are not tested: multipliers follow from the configuration).  The
iteration stops when the scaled residual is below ``rtol`` or the scaled update below
``xtol``; a non-finite residual or update (singular Jacobian, divergence) stops it with
:attr:`Status.NONFINITE`.

Each linear solve is equilibrated: rows, then columns, of the Jacobian are scaled by their
largest entry before the LU factorisation.  This is what keeps stiffness ratios of 1e5
(shear against bending) and index-3 constraint blocks at small time steps (mass / h^2
against O(1) constraint gradients) well conditioned.  With ``jacobian_reuse = k > 1`` the
factorisation is refreshed only every k iterations (modified Newton).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import numpy as np

from . import banded
from .errors import Status


class NewtonOptions(NamedTuple):
    rtol: float = 1e-10
    xtol: float = 1e-10
    max_iter: int = 30
    jacobian_reuse: int = 1
    linear_solver: str = "auto"  # "dense", "banded" (block tridiagonal, jfvbeam.banded) or "auto"


class NewtonResult(NamedTuple):
    q: jnp.ndarray
    iterations: jnp.ndarray
    status: jnp.ndarray
    residual_norm: jnp.ndarray  # scaled inf-norm of the last evaluated residual
    update_norm: jnp.ndarray


def dof_weights(n_nodes, force_scale, length_scale, n_multipliers=0):
    """Scaling of residual rows and unknown columns over the unknown vector."""
    per = jnp.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    wr = per / force_scale + (1 - per) / (force_scale * length_scale)
    wq = per / length_scale + (1 - per)
    wr = jnp.concatenate([jnp.tile(wr, n_nodes), jnp.full(n_multipliers, 1.0 / length_scale)])
    wq = jnp.concatenate([jnp.tile(wq, n_nodes), jnp.zeros(n_multipliers)])
    return wr, wq


def equilibrate(A):
    """Row and column scalings ``dr``, ``dc`` such that ``dr[:, None] * A * dc`` is balanced
    (rows by their largest entry, then columns; ``banded._equilibrate`` is the band twin)."""
    m = jnp.max(jnp.abs(A), axis=1)
    dr = jnp.where(m > 0, 1.0 / jnp.where(m > 0, m, 1.0), 1.0)
    m = jnp.max(jnp.abs(A * dr[:, None]), axis=0)
    dc = jnp.where(m > 0, 1.0 / jnp.where(m > 0, m, 1.0), 1.0)
    return dr, dc


def solve_equilibrated(A, b):
    dr, dc = equilibrate(A)
    return dc * jnp.linalg.solve(A * dr[:, None] * dc[None, :], dr * b)


def newton(rj, q0, free: np.ndarray, wr, wq, opts: NewtonOptions, r_only=None, plan=None):
    """Solve ``r(q) = 0`` on the ``free`` unknowns. ``rj(q) -> (r, J)`` (flat or (N, 6) ``q``);
    ``J`` dense (n, n), or the bands of a :class:`~jfvbeam.banded.BandedPlan` ``plan``."""
    shape = q0.shape
    wr, wq = wr[free], wq[free]
    n = len(free)
    reuse = int(opts.jacobian_reuse)

    def factor(J):
        if plan is not None:
            return banded.factor(J)
        A = J[jnp.ix_(free, free)]
        dr, dc = equilibrate(A)
        lu = jsl.lu_factor(A * dr[:, None] * dc[None, :])
        return lu, dr, dc

    def solve(fac, b):
        if plan is not None:
            return banded.solve_free(plan, fac, b)
        lu, dr, dc = fac
        return dc * jsl.lu_solve(lu, dr * b)

    def cond(c):
        return jnp.logical_not(c[2]) & (c[1] < opts.max_iter)

    def body(c):
        q, it, done, status, rn, un, fac = c
        if reuse > 1:
            def fresh(q):
                r, J = rj(q)
                return r, factor(J)

            def old(q):
                return r_only(q), fac

            r, fac = jax.lax.cond(it % reuse == 0, fresh, old, q)
        else:
            r, J = rj(q)
            fac = factor(J)
        rf = r.reshape(-1)[free]
        rn = jnp.max(jnp.abs(rf * wr), initial=0.0)
        res_ok = rn <= opts.rtol
        dq = solve(fac, -rf)
        dq = jnp.where(res_ok, 0.0, dq)
        un = jnp.max(jnp.abs(dq * wq), initial=0.0)
        finite = jnp.isfinite(rn) & jnp.isfinite(un)
        q_new = q.reshape(-1).at[free].add(jnp.where(finite, dq, 0.0)).reshape(shape)
        conv = finite & (res_ok | (un <= opts.xtol))
        status = jnp.where(finite, Status.SUCCESS, Status.NONFINITE).astype(jnp.int32)
        return q_new, it + 1, conv | ~finite, status, rn, un, fac

    fac0 = banded.factor(banded.identity(plan)) if plan is not None else (jsl.lu_factor(jnp.eye(n)), jnp.ones(n),
                                                                           jnp.ones(n))
    init = (q0, jnp.int32(0), jnp.bool_(False), jnp.int32(Status.SUCCESS), jnp.inf, jnp.inf, fac0)
    q, it, done, status, rn, un, _ = jax.lax.while_loop(cond, body, init)
    status = jnp.where(done, status, Status.MAX_ITERATIONS).astype(jnp.int32)
    return NewtonResult(q, it, status, rn, un)
