"""The beam's residual and closed-form Jacobian for many elements at once, element axis last.

The same mathematics as :func:`jfvbeam.elements.beam3.residual_jacobian` (see its
docstring for the variations), laid out as a structure of arrays: every vector is
``(..., 3, E)`` and every matrix ``(..., 3, 3, E)`` with the E elements on the innermost
axis, and every 3x3 product is one broadcast multiply and a sum (below
:data:`REDUCE_BELOW` elements) or three broadcast multiply-adds.  XLA then
compiles the kernel into loop fusions that run along the elements with vector
instructions, instead of many small batched matrix products.  At 10^4 elements it costs
0.57x the per-element kernel, whose intermediates leave the cache; from 64 elements the
whole assembly costs 0.6-0.8x (``benchmarks/probes/element_cost.py``), at the price of a
longer compile.  :mod:`jfvbeam.assembly` takes this path from
:data:`jfvbeam.assembly.BATCHED_MIN_ELEMENTS` beams in one-off solves and at every size in
the time loop (few fused kernels instead of many small products per step), in chunks that
stay in cache.  Strains come from the increments of the reference points, never from a
difference of totals, so residuals at tiny increments are exact to their own round-off.

The derivative blocks are grouped by what they multiply: with ``N_jk``, ``N'_jk`` the
shape functions and their arc-length derivatives at evaluation point j for node k, the
section's global-frame force and moment ``theta_j`` vary with node k's ``(du, dg)`` as

    d theta_j / d u_k = N'_jk Z_u,j
    d theta_j / d g_k = N_jk Z_N,j + N'_jk (Z_u,j P_k + Z_K,j)

where ``P_k = -[R_k f_k]x G(g_k)`` moves the reference point, ``Z_u = [R D_ee R^T;
R D_ke R^T]`` and ``Z_N``, ``Z_K`` collect the rotation terms (built below); the arm
matrices of :func:`beam3.nodal_forces` then carry them to the nodes.
"""

from __future__ import annotations

import jax.numpy as jnp

from .. import small, traced
from .beam3 import N_EVAL, BeamData, BeamSections, beam_scope

# products as one broadcast multiply and a sum below REDUCE_BELOW elements per call, else
# unrolled multiply-adds (jfvbeam.small.REDUCE; 0 unrolls always).  Side by side
# (benchmarks/probes/step_ab.py beam_reduce, session 15): at N = 4 and 16, P4 / P5 / P6
# steps take 0.79-0.96x the time and compile 0-4.7 s faster; at N = 64, P6 took 1.26-1.29x
REDUCE_BELOW = 64


def _mm(A, B):
    """Matrix product of ``(..., a, m, E)`` and ``(..., m, b, E)``, element by element."""
    if A.shape[-1] < REDUCE_BELOW:
        return jnp.sum(A[..., :, :, None, :] * B[..., None, :, :, :], -3)
    return sum(A[..., :, k, None, :] * B[..., None, k, :, :] for k in range(A.shape[-2]))


def _mv(A, v):
    """``(..., a, m, E)`` times ``(..., m, E)``."""
    if A.shape[-1] < REDUCE_BELOW:
        return jnp.sum(A * v[..., None, :, :], -2)
    return sum(A[..., :, k, :] * v[..., None, k, :] for k in range(A.shape[-2]))


def _t(A):
    return jnp.swapaxes(A, -3, -2)


def _skew(v):
    return small.skew(v, -2)


def _cross(a, b):
    return small.cross(a, b, -2)


def _c(g):
    """``4 / (4 + g.g)`` (..., E)."""
    return small._c(g, -2)


def _delta_R(g, c):
    gx = _skew(g)
    return c[..., None, None, :] * (gx + 0.5 * _mm(gx, gx))


def _G(g, c):
    return c[..., None, None, :] * (jnp.eye(3)[:, :, None] + 0.5 * _skew(g))


def _at_points(W, v):
    """Interpolate nodal ``v`` (3 nodes, ..., E) to the 2 evaluation points with weights
    ``W``: numpy (2, 3) or per element (2, 3, E)."""
    if v.shape[-1] < REDUCE_BELOW:  # one broadcast multiply and a sum
        Wb = W.reshape(W.shape[:2] + (1,) * (v.ndim - 1)) if jnp.ndim(W) == 2 else \
            W.reshape(W.shape[:2] + (1,) * (v.ndim - 2) + W.shape[-1:])
        return jnp.sum(Wb * v[None], 1)

    def w(j, k):
        x = W[j, k]
        return x if jnp.ndim(x) == 0 else x.reshape((1,) * (v.ndim - 2) + x.shape)
    return jnp.stack([w(j, 0) * v[0] + w(j, 1) * v[1] + w(j, 2) * v[2] for j in range(2)])


@traced.once(static_argnames=("jacobian",))
@beam_scope
def residual_jacobian(q, d: BeamData, jacobian: bool = True):
    """Residual, Jacobian and section report of E elements: ``q`` (E, 3, 6), ``d`` with
    leading axis E -> ``(J (3, 6, 3, 6, E), r (3, 6, E), BeamSections)``, element axis last,
    ``J[i, :, k, :, e] = d r_i / d q_k`` of element e (forces in N, moments in N m, about
    the nodes, global frame); the report's fields as :class:`beam3.BeamSections`'s, each
    with the element axis last.  ``jacobian=False``: ``J`` is ``None`` and its operations
    are not even traced (unused outputs would cost nothing at run time, XLA drops them,
    but they would be traced and lowered)."""
    last = lambda a: jnp.moveaxis(a, 0, -1)
    q = last(q)
    u, g = q[:, :3], q[:, 3:]
    x_ref, R_ref, offset = last(d.x_ref), last(d.R_ref), last(d.offset)
    sec_R, dN, D = last(d.sec_R_ref), last(d.dN), last(d.D)
    # configuration (as beam3.strains / sections / nodal_forces)
    f_ref = _mv(R_ref, offset)
    c_n = _c(g)
    df = _mv(_delta_R(g, c_n), f_ref)  # (R - R_r) f
    a = f_ref + df  # current offsets R f
    dp_nodes = u + df  # increments of the reference points
    p_nodes = x_ref + f_ref + dp_nodes
    p_ref_s = _at_points(dN, x_ref + f_ref)
    dp_s = _at_points(dN, dp_nodes)  # the increment of p' from the increments, not a
    p_s = p_ref_s + dp_s  # difference of totals: exact to round-off of the increment
    g_s, g_p = _at_points(N_EVAL, g), _at_points(dN, g)
    c_s = _c(g_s)
    dR_s = _delta_R(g_s, c_s)
    R = sec_R + _mm(dR_s, sec_R)
    Rt = _t(R)
    inner = _mv(_t(dR_s), p_ref_s) + dp_s + _mv(_t(dR_s), dp_s)
    eps = last(d.sec_eps_ref) + _mv(_t(sec_R), inner)
    G_s = _G(g_s, c_s)
    v = _mv(G_s, g_p)  # G g'
    kap = last(d.sec_kap_ref) + _mv(Rt, v)
    th = _mv(D, jnp.concatenate([eps, kap], -2)) + last(d.prestress)
    t, m = _mv(R, th[:, :3]), _mv(R, th[:, 3:])
    pos = _at_points(N_EVAL, p_nodes)
    x = x_ref + u
    F = jnp.stack([t[0], t[1] - t[0], -t[1]])
    M = jnp.stack([m[0] + _cross(pos[0] - x[0], t[0]),
                   m[1] - m[0] + _cross(pos[1] - x[1], t[1]) - _cross(pos[0] - x[1], t[0]),
                   -m[1] - _cross(pos[1] - x[2], t[1])])
    r = jnp.concatenate([F, M], 1)
    psi = jnp.concatenate([eps, kap], 1)
    sections = BeamSections(R, psi, th, jnp.concatenate([t, m], 1), pos)
    if not jacobian:
        return None, r, sections
    # variations
    P = -_mm(_skew(a), _G(g, c_n))  # (3 nodes, 3, 3, E)
    H = -0.5 * c_s[:, None, None, :] * (v[:, :, None, :] * g_s[:, None, :, :] + _skew(g_p))  # H(g_s, g')
    E1 = _mm(Rt, _mm(_skew(p_s), G_s))
    K1 = _mm(Rt, _mm(_skew(v), G_s) + H)
    K2 = _mm(Rt, G_s)
    RDe, RDk = _mm(R, D[:, :3, :3]), _mm(R, D[:, 3:, :3])
    Z_u = jnp.concatenate([_mm(RDe, Rt), _mm(RDk, Rt)], 1)  # (2, 6, 3, E)
    Z_N = jnp.concatenate([_mm(RDe, E1) + _mm(R, _mm(D[:, :3, 3:], K1)) - _mm(_skew(t), G_s),
                           _mm(RDk, E1) + _mm(R, _mm(D[:, 3:, 3:], K1)) - _mm(_skew(m), G_s)], 1)
    Z_K = jnp.concatenate([_mm(R, _mm(D[:, :3, 3:], K2)), _mm(R, _mm(D[:, 3:, 3:], K2))], 1)
    dtheta = [[jnp.concatenate([dN[j, k] * Z_u[j], N_EVAL[j, k] * Z_N[j] + dN[j, k] * (_mm(Z_u[j], P[k]) + Z_K[j])], 1)
               for k in range(3)] for j in range(2)]  # (6, 6, E): d theta_j / d q_k
    t_x = _skew(t)

    def reaching(i, j):
        """d (force, moment about node i) of evaluation point j's section, (6, 3, 6, E)."""
        arm = _skew(pos[j] - x[i])
        cols = []
        for k in range(3):
            dt, dm = dtheta[j][k][:3], dtheta[j][k][3:]
            d_arm_u = (N_EVAL[j, k] - (1.0 if i == k else 0.0)) * t_x[j]  # [t]x d(p_j - x_i) / du_k
            d_arm_g = N_EVAL[j, k] * _mm(t_x[j], P[k])
            cols.append(jnp.concatenate([dt, dm + _mm(arm, dt) - jnp.concatenate([d_arm_u, d_arm_g], 1)], 0))
        return jnp.stack(cols, 1)

    J = jnp.stack([reaching(0, 0), reaching(1, 1) - reaching(1, 0), -reaching(2, 1)])
    return J, r, sections
