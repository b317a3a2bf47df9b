"""Rotation parameterisations: modified Gibbs-Rodriguez parameters and conversions.

Conventions (as in the paper and MBDyn):

* ``g = 2 tan(phi/2) n`` are the *modified* Gibbs-Rodriguez parameters of a rotation by
  ``phi`` about the unit axis ``n``; for small rotations ``g`` equals the rotation vector.
* ``R(g) = I + 4/(4 + g.g) (gx + 1/2 gx gx)`` rotates a vector actively: ``v1 = R v0``.
* ``G(g) = 4/(4 + g.g) (I + 1/2 gx)`` maps parameter rates to angular velocity,
  ``omega = G(g) g_dot`` (paper Eq. 8), and parameter gradients to curvature.
* ``H(g, a) dg = (dG) a``: the derivative of ``G(g) a`` for a fixed vector ``a``.
* Euler 1-2-3 angles ``(a1, a2, a3)`` mean ``R = Rx(a1) Ry(a2) Rz(a3)`` (MBDyn's
  ``euler123`` output), radians.

All functions act on the last axes and are jit-, vmap- and grad-friendly.  The parameters
are singular at ``phi = pi``: jfvbeam only ever uses them for *increments* relative to a
stored reference rotation (updated Lagrangian), never for total rotations.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from . import small

__all__ = [
    "skew",
    "axial",
    "rotation_from_g",
    "rotation_delta_from_g",
    "G_from_g",
    "H_from_g",
    "compose_g",
    "g_from_rotation",
    "g_from_rotvec",
    "rotvec_from_g",
    "rotation_from_rotvec",
    "rotvec_from_rotation",
    "euler123_from_rotation",
    "rotation_from_euler123",
]


# Levi-Civita symbol: skew and axial as one contraction each (a handful of XLA operations
# instead of a dozen slices and stacks per call; compile time scales with their number)
_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0


def skew(v):
    """Cross-product matrix ``[v]x`` such that ``skew(a) @ b == cross(a, b)``."""
    v = jnp.asarray(v)
    return jnp.einsum("ijk,...j->...ik", _EPS.astype(v.dtype), v)


def axial(m):
    """Axial vector of the skew-symmetric part of ``m`` (inverse of :func:`skew`)."""
    m = jnp.asarray(m)
    return jnp.einsum("ijk,...jk->...i", -0.5 * _EPS.astype(m.dtype), m)


def _c(g):
    return 4.0 / (4.0 + jnp.sum(g * g, -1))


def rotation_delta_from_g(g):
    """``R(g) - I``, computed without forming ``I`` so small rotations keep full precision."""
    gx = skew(g)
    return _c(g)[..., None, None] * (gx + 0.5 * gx @ gx)


def rotation_from_g(g):
    """Rotation matrix ``R(g)`` of modified Gibbs-Rodriguez parameters ``g``."""
    return jnp.eye(3) + rotation_delta_from_g(g)


def G_from_g(g):
    """``G(g) = 4/(4 + g.g) (I + 1/2 gx)`` (paper Eq. 8): ``omega = G g_dot``."""
    return _c(g)[..., None, None] * (jnp.eye(3) + 0.5 * skew(g))


def H_from_g(g, a):
    """Matrix ``H`` with ``H(g, a) dg = dG(g) a`` (the paper's ``Delta G g'``).

    ``H = -2/(4 + g.g) [(G a) outer g + ax]``.
    """
    Ga = jnp.einsum("...ij,...j->...i", G_from_g(g), a)
    k = 2.0 / (4.0 + jnp.sum(g * g, -1))
    return -k[..., None, None] * (Ga[..., :, None] * g[..., None, :] + skew(a))


def compose_g(ga, gb):
    """Parameters of the composed rotation ``R(ga) @ R(gb)``."""
    num = ga + gb + 0.5 * small.cross(ga, gb)
    den = 1.0 - 0.25 * jnp.sum(ga * gb, -1)
    return num / den[..., None]


def _quat_from_rotation(R):
    """Unit quaternion ``(w, x, y, z)`` with ``w >= 0`` (Shepperd's method, branch-free)."""
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    # four candidate (unnormalised) quaternions; pick the best conditioned one
    cands = jnp.stack(
        [
            jnp.stack([1 + tr, R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1),
            jnp.stack([R[..., 2, 1] - R[..., 1, 2], 1 + 2 * R[..., 0, 0] - tr, R[..., 0, 1] + R[..., 1, 0], R[..., 0, 2] + R[..., 2, 0]], -1),
            jnp.stack([R[..., 0, 2] - R[..., 2, 0], R[..., 0, 1] + R[..., 1, 0], 1 + 2 * R[..., 1, 1] - tr, R[..., 1, 2] + R[..., 2, 1]], -1),
            jnp.stack([R[..., 1, 0] - R[..., 0, 1], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1], 1 + 2 * R[..., 2, 2] - tr], -1),
        ],
        -2,
    )
    diag = jnp.stack([tr, R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]], -1)
    k = jnp.argmax(diag, -1)
    q = jnp.take_along_axis(cands, k[..., None, None], -2)[..., 0, :]
    q = q / jnp.linalg.norm(q, axis=-1, keepdims=True)
    return q * jnp.where(q[..., :1] < 0, -1.0, 1.0)


def g_from_rotation(R):
    """Modified Gibbs-Rodriguez parameters of ``R`` (``g = 2 q_v / q_w``; singular at pi)."""
    q = _quat_from_rotation(R)
    return 2.0 * q[..., 1:] / q[..., :1]


def _safe_norm(v):
    n2 = jnp.sum(v * v, -1)
    safe = jnp.where(n2 > 0, n2, 1.0)
    return jnp.where(n2 > 0, jnp.sqrt(safe), 0.0), n2 > 0


def g_from_rotvec(phi):
    """``g = 2 tan(|phi|/2) phi/|phi|``."""
    n, nz = _safe_norm(phi)
    scale = jnp.where(nz, 2.0 * jnp.tan(0.5 * n) / jnp.where(nz, n, 1.0), 1.0)
    return phi * scale[..., None]


def rotvec_from_g(g):
    """Rotation vector ``phi = 2 atan(|g|/2) g/|g|``."""
    n, nz = _safe_norm(g)
    scale = jnp.where(nz, 2.0 * jnp.arctan(0.5 * n) / jnp.where(nz, n, 1.0), 1.0)
    return g * scale[..., None]


def rotation_from_rotvec(phi):
    """Rotation matrix of the rotation vector ``phi`` (Rodrigues' formula), any angle."""
    n, nz = _safe_norm(phi)
    nn = jnp.where(nz, n, 1.0)
    small = n < 1e-4
    n2 = n * n
    a = jnp.where(small, 1.0 - n2 / 6.0 + n2 * n2 / 120.0, jnp.sin(nn) / nn)
    b = jnp.where(small, 0.5 - n2 / 24.0 + n2 * n2 / 720.0, (1.0 - jnp.cos(nn)) / (nn * nn))
    px = skew(phi)
    return jnp.eye(3) + a[..., None, None] * px + b[..., None, None] * (px @ px)


def rotvec_from_rotation(R):
    """Rotation vector of ``R`` with angle in ``[0, pi]`` (via the unit quaternion)."""
    q = _quat_from_rotation(R)
    v = q[..., 1:]
    s, nz = _safe_norm(v)
    ang = 2.0 * jnp.arctan2(s, q[..., 0])
    scale = jnp.where(nz, ang / jnp.where(nz, s, 1.0), 2.0)
    return v * scale[..., None]


def rotation_from_euler123(angles):
    """``R = Rx(a1) Ry(a2) Rz(a3)`` from Euler 1-2-3 angles in radians."""
    a = jnp.asarray(angles)
    c, s = jnp.cos(a), jnp.sin(a)
    o, z = jnp.ones_like(a[..., 0]), jnp.zeros_like(a[..., 0])

    def m(rows):
        return jnp.stack([jnp.stack(r, -1) for r in rows], -2)

    Rx = m([[o, z, z], [z, c[..., 0], -s[..., 0]], [z, s[..., 0], c[..., 0]]])
    Ry = m([[c[..., 1], z, s[..., 1]], [z, o, z], [-s[..., 1], z, c[..., 1]]])
    Rz = m([[c[..., 2], -s[..., 2], z], [s[..., 2], c[..., 2], z], [z, z, o]])
    return Rx @ Ry @ Rz


def euler123_from_rotation(R):
    """Euler 1-2-3 angles (radians) of ``R = Rx(a1) Ry(a2) Rz(a3)``; ``a2`` in [-pi/2, pi/2]."""
    a1 = jnp.arctan2(-R[..., 1, 2], R[..., 2, 2])
    c1, s1 = jnp.cos(a1), jnp.sin(a1)
    a2 = jnp.arctan2(R[..., 0, 2], c1 * R[..., 2, 2] - s1 * R[..., 1, 2])
    a3 = jnp.arctan2(c1 * R[..., 1, 0] + s1 * R[..., 2, 0], c1 * R[..., 1, 1] + s1 * R[..., 2, 1])
    return jnp.stack([a1, a2, a3], -1)
