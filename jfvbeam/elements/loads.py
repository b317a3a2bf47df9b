"""External loads: follower nodal loads and dead distributed loads on beams.

Dead nodal loads have no Jacobian and are added directly by the assembly.  A follower
nodal load ``(F~, M~)`` is given in the node frame and rotates with the node:
``F = R F~``, ``M = R M~``.  A distributed load ``tau = (force, couple)`` per unit initial
length (N/m, N m/m, global frame) is integrated over each finite volume of the beam with
three Gauss points, taking moments about the volume's node at the *current* positions
(paper Eq. 9's right-hand side), so its arm stiffness comes out of ``jax.jacfwd``.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from ..rotations import rotation_delta_from_g
from .beam3 import XI, element_scope, shape, shape_deriv

_scope = element_scope("jfvbeam.load")

_GX, _GW = np.polynomial.legendre.leggauss(3)
_VOLUMES = np.array([[-1.0, XI[0]], [XI[0], XI[1]], [XI[1], 1.0]])
QUAD_XI = 0.5 * (_VOLUMES[:, :1] + _VOLUMES[:, 1:]) + 0.5 * (_VOLUMES[:, 1:] - _VOLUMES[:, :1]) * _GX  # (3,3)
QUAD_W = 0.5 * (_VOLUMES[:, 1:] - _VOLUMES[:, :1]) * _GW  # (3,3) d xi weights
QUAD_N = shape(QUAD_XI)  # (3 volumes, 3 points, 3 nodes)
QUAD_DN = shape_deriv(QUAD_XI)


@_scope
def quad_weights(x0, R0, offset):
    """Arc-length weights (3 volumes, 3 points) from the initial geometry of one beam."""
    p0 = x0 + jnp.einsum("kij,kj->ki", R0, offset)
    dp = jnp.einsum("vqk,ki->vqi", QUAD_DN, p0)
    return QUAD_W * jnp.linalg.norm(dp, axis=-1)


class DistributedData(NamedTuple):
    x_ref: jnp.ndarray  # (3,3)
    R_ref: jnp.ndarray  # (3,3,3)
    offset: jnp.ndarray  # (3,3)
    weights: jnp.ndarray  # (3,3) from quad_weights
    tau: jnp.ndarray  # (6,) force and couple per unit length, global frame


@_scope
def distributed_residual(q, d: DistributedData):
    """Nodal forces and moments (3, 6) of a dead distributed load on one beam."""
    u, g = q[:, :3], q[:, 3:]
    f_ref = jnp.einsum("kij,kj->ki", d.R_ref, d.offset)
    f_cur = f_ref + jnp.einsum("kij,kj->ki", rotation_delta_from_g(g), f_ref)
    x = d.x_ref + u
    p = jnp.einsum("vqk,ki->vqi", QUAD_N, x + f_cur)  # (3,3,3)
    arms = p - x[:, None, :]  # volume v about node v
    tf, tc = d.tau[:3], d.tau[3:]
    w = d.weights[..., None]
    F = jnp.sum(w * tf, 1)
    M = jnp.sum(w * (tc + jnp.cross(arms, tf)), 1)
    return jnp.concatenate([F, M], -1)


class FollowerData(NamedTuple):
    R_ref: jnp.ndarray  # (3,3) node rotation at the last converged state
    load: jnp.ndarray  # (6,) force and couple in the node frame


@_scope
def follower_residual(q, d: FollowerData):
    """Follower force and couple (1, 6) on one node; ``q`` is (1, 6)."""
    R = d.R_ref + rotation_delta_from_g(q[0, 3:]) @ d.R_ref
    return jnp.concatenate([R @ d.load[:3], R @ d.load[3:]])[None, :]
