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
factorisation is refreshed only every k iterations (modified Newton), and at once after an
iteration whose scaled residual or update fell by less than half (:data:`CONTRACTION`).  A caller that
solves a sequence of nearby systems (the time loop) may pass the factorisation of the last
one (``start``) and get the final one back (:attr:`NewtonResult.factorization`), so that the
k iterations are counted across the calls.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from . import banded, dense, gather
from .errors import Status


class NewtonOptions(NamedTuple):
    rtol: float = 1e-10
    xtol: float = 1e-10
    max_iter: int = 30
    jacobian_reuse: int = 1
    linear_solver: str = "auto"  # "dense", "banded" (block tridiagonal, jfvbeam.banded) or "auto"
    keep_across_steps: bool = False  # time loop: carry the factorisation from step to step


# Modified Newton (reused factors).  The error left after an update ``dq`` is estimated as
# theta / (1 - theta) |dq|, theta the ratio of the last two updates: the larger of two such
# ratios in a row, or at least MIN_CONTRACTION for the first one, which (measured right
# after a fresh factorisation or from the predictor's update) understates the contraction
# (benchmarks/README.md, "the Jacobian kept across steps").  Factors are refreshed after an iteration whose residual or update shrank
# by less than CONTRACTION, and handed to the next call (``start``) only if no iteration with
# them contracted by less than KEEP_CONTRACTION.
MIN_CONTRACTION = 0.3
CONTRACTION = 0.5
KEEP_CONTRACTION = 0.05


class NewtonResult(NamedTuple):
    q: jnp.ndarray
    iterations: jnp.ndarray
    status: jnp.ndarray
    residual_norm: jnp.ndarray  # scaled inf-norm of the last evaluated residual
    update_norm: jnp.ndarray
    factorization: object = None  # (factors, age, fit for the next call): only with a ``start``
    jacobians: jnp.ndarray = None  # Jacobians evaluated (and factorised)
    report: object = None  # with ``report``: what the evaluations report, at ``q``


def placeholder_factorization(n_free: int, plan=None, node_frames=None):
    """Factors of the identity, of the structure :func:`newton` uses for ``n_free`` unknowns
    (dense) or ``plan`` (banded), paired with ``node_frames`` when given: the ``start`` of a
    sequence with no factorisation yet."""
    if plan is not None:
        fac = banded.identity_factors(plan)
    else:
        fac = dense.identity_factors(n_free), jnp.ones(n_free), jnp.ones(n_free)
    return fac if node_frames is None else (fac, node_frames)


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


def newton(rj, q0, free: np.ndarray, wr, wq, opts: NewtonOptions, r_only=None, plan=None, start=None, wm=None,
           node_frames=None, report=False):
    """Solve ``r(q) = 0`` on the ``free`` unknowns. ``rj(q) -> (r, J)`` (flat or (N, 6) ``q``);
    ``J`` dense (n, n), or the bands of a :class:`~jfvbeam.banded.BandedPlan` ``plan``.
    ``start = (factors, age, valid)``: a factorisation from an earlier solve (of the
    :func:`placeholder_factorization` structure), the iterations already made with it, and
    whether it may be used (else the first iteration refreshes it).  ``wm``: the unknowns'
    weights in the error estimate of iterations with reused factors (default ``wq``).  A
    full Newton step settles the multipliers with the configuration; a reused factorisation
    does not, and their error feeds back into the next steps: the time loop weights them
    by the inverse force scale.

    ``node_frames`` (N, 3, 3): reference rotations of the N nodes whose ``(u, g)`` lead the
    unknowns.  The factors then carry the frames they were computed in (``(factors,
    frames)``), and a reused factorisation is applied co-rotated: with ``Q_i`` each node's
    rotation since, ``J ~ T J_0 T^T``, ``T = diag(Q_i, Q_i)`` (multipliers unrotated), so the
    update is ``T J_0^-1 T^T (-r)``.  Stiffness, inertia and gyroscopic terms written in the
    global frame turn with their nodes: a spinning rotor keeps its factors.

    ``report``: ``rj`` returns ``(r, J, rep)`` and ``r_only`` ``(r, rep)``, ``rep`` a pytree
    of the same structure (e.g. section forces); :attr:`NewtonResult.report` is the one of
    the returned ``q``.  An iteration that converges by its update (so ``q`` moved after its
    last evaluation) is followed by one residual-only evaluation at the new ``q``, which
    changes nothing else (iterations, norms, factors): the caller needs no evaluation of
    its own after the solve."""
    shape = q0.shape
    wm = wq[free] if wm is None else wm[free]
    wr, wq = wr[free], wq[free]
    n = len(free)
    reuse = int(opts.jacobian_reuse)

    shape_flat = int(np.prod(shape))

    def factor_plain(J):
        if plan is not None:
            return banded.factor(J)
        A = J[jnp.ix_(free, free)]
        dr, dc = equilibrate(A)
        return dense.lu_factor(A * dr[:, None] * dc[None, :]), dr, dc

    def solve_plain(fac, b):
        if plan is not None:
            return banded.solve_free(plan, fac, b)
        lu, dr, dc = fac
        return dc * dense.lu_solve(lu, dr * b)

    if node_frames is None:
        factor, solve = factor_plain, solve_plain
    else:
        n_nodes = node_frames.shape[0]

        def factor(J):
            return factor_plain(J), node_frames

        def turn(Q, b, transpose):  # T b or T^T b on the free unknowns
            full = gather.put(shape_flat, free, b)
            v = full[: 6 * n_nodes].reshape(n_nodes, 2, 3)
            v = jnp.einsum("nji,nkj->nki" if transpose else "nij,nkj->nki", Q, v)
            return jnp.concatenate([v.reshape(-1), full[6 * n_nodes:]])[free]

        def solve(fac, b):
            inner, frames = fac
            Q = jnp.einsum("nij,nkj->nik", node_frames, frames)  # rotation since the factorisation
            return turn(Q, solve_plain(inner, turn(Q, b, True)), False)

    staged = reuse > 1 or report  # a Jacobian branch and a residual-only one

    def cond(c):
        return (jnp.logical_not(c[2]) & (c[1] < opts.max_iter)) | c[12]

    def body(c):
        q, it, done, status, rn_prev, um_prev, fac, age, stale, theta_max, n_jac, theta_prev, final, rep = c
        refresh = jnp.bool_(True)
        if staged:
            def fresh(q):
                r, J, *rep = rj(q)
                return r, factor(J), *rep

            def old(q):
                r, *rep = r_only(q) if report else (r_only(q),)
                return r, fac, *rep

            refresh = ((stale | (age >= reuse)) if reuse > 1 else refresh) & ~final
            r, fac, *rep = jax.lax.cond(refresh, fresh, old, q)
            rep = rep[0] if report else ()
            age = jnp.where(refresh, 1, age + 1)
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
        if reuse > 1:
            # with reused factors the iteration contracts linearly, by theta = um / um_prev
            # (unknown in a call's first iteration): xtol bounds the estimated error left
            # after this update.  A poor contraction of the residual or of the update
            # condemns the factors; an update larger than the last one (divergence) is not
            # even taken, and the next iteration refreshes at q.
            um = jnp.max(jnp.abs(dq * wm), initial=0.0)
            known = ~refresh & (it > 0)  # theta measures the reused factors
            theta = jnp.where(known, um / jnp.where(um_prev > 0, um_prev, jnp.inf), 0.0)
            # two ratios in a row with the same factors: their larger one; else the floor
            th = jnp.maximum(theta, jnp.where(known & (theta_prev >= 0), theta_prev, MIN_CONTRACTION))
            err = jnp.where(refresh, un, jnp.where(known & (th < 1), th / (1 - th), jnp.inf) * um)
            conv = finite & (res_ok | (err <= opts.xtol))
            judged = known & ~conv
            stale = judged & ((rn > CONTRACTION * rn_prev) | (theta > CONTRACTION))
            dq = jnp.where(judged & (theta > 1), 0.0, dq)
            theta_max = jnp.maximum(theta_max, jnp.where(res_ok, 0.0, theta))
            theta_prev = jnp.where(known & ~(judged & (theta > 1)), theta, -1.0)  # -1: none
        else:
            conv = finite & (res_ok | (un <= opts.xtol))
        q_new = (q.reshape(-1) + gather.put(shape_flat, free, jnp.where(finite, dq, 0.0))).reshape(shape)
        status = jnp.where(finite, Status.SUCCESS, Status.NONFINITE).astype(jnp.int32)
        out = (q_new, it + 1, conv | ~finite, status, rn, um if reuse > 1 else un, fac, age, stale, theta_max,
               n_jac + refresh.astype(jnp.int32), theta_prev)
        if not report:
            return out + (final, rep)
        # converged by the update: evaluate once more at q_new (the next, final, iteration
        # keeps everything but the report: the factors are not refreshed in it)
        moved = conv & finite & ~res_ok & ~final
        out = jax.tree_util.tree_map(lambda a, b: jnp.where(final, a, b), c[:6] + c[7:12],
                                     out[:6] + out[7:])
        out = out[:6] + (fac,) + out[6:]
        return out[:2] + ((out[2] & ~moved) | final,) + out[3:] + (moved, rep)

    if start is None:
        fac0, age0, valid0 = placeholder_factorization(n, plan, node_frames), 0, False
    else:
        fac0, age0, valid0 = start
    rep0 = jax.tree_util.tree_map(lambda a: jnp.zeros(a.shape, a.dtype), jax.eval_shape(r_only, q0)[1]) if report else ()
    init = (q0, jnp.int32(0), jnp.bool_(False), jnp.int32(Status.SUCCESS), jnp.inf, jnp.inf, fac0,
            jnp.asarray(age0, jnp.int32), ~jnp.asarray(valid0), jnp.zeros(()), jnp.int32(0), -1.0, jnp.bool_(False),
            rep0)
    q, it, done, status, rn, un, fac, age, _, theta_max, n_jac, _, _, rep = jax.lax.while_loop(cond, body, init)
    status = jnp.where(done, status, Status.MAX_ITERATIONS).astype(jnp.int32)
    # the factors serve the next call while their contraction stayed fast
    keep = (status == Status.SUCCESS) & (theta_max <= KEEP_CONTRACTION)
    return NewtonResult(q, it, status, rn, un, None if start is None else (fac, age, keep), n_jac,
                        rep if report else None)
