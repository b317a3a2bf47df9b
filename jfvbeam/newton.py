"""Newton's method inside ``lax.while_loop`` with scaled convergence tests and a status code.

Convergence is tested per physical quantity: force residuals divided by a force scale,
moment residuals by force scale x length scale, displacement updates by the length scale,
rotation-parameter updates as they are.  The iteration stops when the scaled residual is
below ``rtol`` or the scaled update is below ``xtol``; a non-finite residual or update
(singular Jacobian, divergence) stops it with :attr:`Status.NONFINITE`.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .errors import Status


class NewtonOptions(NamedTuple):
    rtol: float = 1e-10
    xtol: float = 1e-10
    max_iter: int = 30


class NewtonResult(NamedTuple):
    q: jnp.ndarray
    iterations: jnp.ndarray
    status: jnp.ndarray
    residual_norm: jnp.ndarray  # scaled inf-norm of the last evaluated residual
    update_norm: jnp.ndarray


def dof_weights(n_nodes, force_scale, length_scale):
    """Scaling of residual rows and unknown columns, (6N,) each."""
    per = jnp.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    wr = per / force_scale + (1 - per) / (force_scale * length_scale)
    wq = per / length_scale + (1 - per)
    return jnp.tile(wr, n_nodes), jnp.tile(wq, n_nodes)


def newton(rj, q0, free: np.ndarray, wr, wq, opts: NewtonOptions):
    """Solve ``r(q) = 0`` on the ``free`` dofs. ``rj(q) -> (r (N,6), J (6N,6N))``."""
    shape = q0.shape
    wr, wq = wr[free], wq[free]

    def cond(c):
        q, it, done, status, rn, un = c
        return jnp.logical_not(done) & (it < opts.max_iter)

    def body(c):
        q, it, done, status, rn, un = c
        r, J = rj(q)
        rf = r.reshape(-1)[free]
        rn = jnp.max(jnp.abs(rf * wr), initial=0.0)
        res_ok = rn <= opts.rtol
        dq = jnp.linalg.solve(J[jnp.ix_(free, free)], -rf)
        dq = jnp.where(res_ok, 0.0, dq)
        un = jnp.max(jnp.abs(dq * wq), initial=0.0)
        finite = jnp.isfinite(rn) & jnp.isfinite(un)
        q_new = q.reshape(-1).at[free].add(jnp.where(finite, dq, 0.0)).reshape(shape)
        conv = finite & (res_ok | (un <= opts.xtol))
        status = jnp.where(finite, Status.SUCCESS, Status.NONFINITE).astype(jnp.int32)
        done = conv | ~finite
        return q_new, it + 1, done, status, rn, un

    init = (q0, jnp.int32(0), jnp.bool_(False), jnp.int32(Status.SUCCESS), jnp.inf, jnp.inf)
    q, it, done, status, rn, un = jax.lax.while_loop(cond, body, init)
    status = jnp.where(done, status, Status.MAX_ITERATIONS).astype(jnp.int32)
    return NewtonResult(q, it, status, rn, un)
