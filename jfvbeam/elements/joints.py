"""Joints: algebraic constraints with Lagrange multipliers (index-3 DAE).

A joint connects node ``a`` to node ``b`` or to the ground.  Each side has an attachment
point (offset ``f`` in the node frame) and a joint frame (``Q``, columns = joint axes in
the node frame); on the ground side they are absolute.  Current values:
``P = x + R f``, ``F = R Q``.  A driven joint turns side b's frame by the imposed angle
``theta(t)`` about its axis ``k``: ``F_b' = F_b R_k(theta)``.

Equations (all in side b's frame):

* locked relative displacement components: ``F_b'^T (P_a - P_b)``;
* all rotations locked: the axial vector of ``F_b'^T F_a`` (``sin(angle) n``);
* free rotation about axis ``k`` only (revolute): ``e_k^a . e_i^b = 0``, ``e_k^a . e_j^b = 0``,
  exact for any hinge angle; with a drive also ``e_j^b' . e_i^a = sin(psi - theta) = 0``;
* rotation about axis ``k`` locked only (universal / Cardan joint, e.g. coincident flap and
  lag hinges with the pitch locked): axis ``i = k+1`` turns with side a, axis ``j = k+2``
  with side b, and they stay perpendicular: ``e_i^a . e_j^b = 0``.

Reactions follow from virtual work with spatial virtual rotations: ``B = dPhi/d(dx, dtheta)``
(by ``jax.jacfwd`` of the perturbed constraint), nodal forces ``B^T lambda``.  The joint's
physical reaction on node ``a`` is the first six entries of ``B^T lambda``.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .. import timefunctions
from ..rotations import axial, rotation_delta_from_g
from .beam3 import element_scope

_scope = element_scope("jfvbeam.joint")


class JointKind(NamedTuple):
    """Static signature of a group of joints (one vmapped term per kind)."""

    grounded: bool
    pos_lock: tuple  # 3 bools, components in side b's frame
    rot: str  # "none", "all", "axis" (revolute) or "universal" (one rotation locked)
    axis: int  # free (revolute) / driven axis, 0..2
    drive: str  # "" (none), "angle" or "velocity"
    drive_fn: str  # time-function kind of the drive

    @property
    def n_equations(self):
        n = sum(self.pos_lock)
        n += {"none": 0, "all": 3, "axis": 2, "universal": 1}[self.rot]
        if self.drive and self.rot == "axis":
            n += 1
        return n

    @property
    def n_nodes(self):
        return 1 if self.grounded else 2


class JointData(NamedTuple):
    f_a: jnp.ndarray  # (3,)
    Q_a: jnp.ndarray  # (3, 3)
    f_b: jnp.ndarray  # (3,) node-b offset, or ground point (global)
    Q_b: jnp.ndarray  # (3, 3) node-b frame, or ground frame (global)
    drive: jnp.ndarray  # (P,) time-function parameters (unused when no drive)


def _axis_rotation(k, th):
    c, s = jnp.cos(th), jnp.sin(th)
    i, j = (k + 1) % 3, (k + 2) % 3
    R = jnp.eye(3)
    R = R.at[i, i].set(c).at[j, j].set(c).at[j, i].set(s).at[i, j].set(-s)
    return R


@_scope
def drive_angle(kind: JointKind, params, t):
    if not kind.drive:
        return jnp.zeros(())
    if kind.drive == "angle":
        return timefunctions.evaluate(kind.drive_fn, params, t)
    return timefunctions.integral(kind.drive_fn, params, t)


@_scope
def constraint(kind: JointKind, xa, Ra, xb, Rb, d: JointData, t):
    """Constraint residual ``Phi`` (n_equations,) from the two sides' positions and frames."""
    Pa, Fa = xa + Ra @ d.f_a, Ra @ d.Q_a
    if kind.grounded:
        Pb, Fb = d.f_b, d.Q_b
    else:
        Pb, Fb = xb + Rb @ d.f_b, Rb @ d.Q_b
    if kind.drive:
        Fb = Fb @ _axis_rotation(kind.axis, drive_angle(kind, d.drive, t))
    # whole-array operations rather than scalar picks: the residual is differentiated twice
    # (virtual work, then the Jacobian), which multiplies every operation of the program
    parts = []
    lock = [c for c in range(3) if kind.pos_lock[c]]
    if lock:
        rel = Fb.T @ (Pa - Pb)
        parts.append(rel if len(lock) == 3 else rel[np.array(lock)])
    if kind.rot == "all":
        parts.append(axial(Fb.T @ Fa))
    elif kind.rot == "axis":
        k = kind.axis
        i, j = (k + 1) % 3, (k + 2) % 3
        parts.append(Fa[:, k] @ Fb[:, np.array([i, j])])
        if kind.drive:
            parts.append((Fb[:, j] @ Fa[:, i])[None])
    elif kind.rot == "universal":
        k = kind.axis
        parts.append((Fa[:, (k + 1) % 3] @ Fb[:, (k + 2) % 3])[None])
    return jnp.concatenate(parts)


def _split(kind, q):
    qa = q[:6]
    qb = q[6:12] if not kind.grounded else jnp.zeros(6)
    return qa, qb


def make_kernel(kind: JointKind, t):
    """Kernel ``(z_loc, (x_ref, R_ref, JointData)) -> r_loc`` for joints of ``kind`` at time ``t``.

    ``z_loc = [q_a, (q_b), lambda]``; ``x_ref`` (2, 3), ``R_ref`` (2, 3, 3) the sides' reference.
    """
    nn = kind.n_nodes

    def config(q, x_ref, R_ref):
        x = x_ref + q[:3]
        R = R_ref + rotation_delta_from_g(q[3:]) @ R_ref
        return x, R

    @_scope
    def kernel(z, data):
        x_ref, R_ref, d = data
        q, lam = z[: 6 * nn], z[6 * nn :]
        qa, qb = _split(kind, q)
        xa, Ra = config(qa, x_ref[0], R_ref[0])
        xb, Rb = config(qb, x_ref[1], R_ref[1])
        phi = constraint(kind, xa, Ra, xb, Rb, d, t)

        def perturbed(dz):  # spatial virtual displacements and rotations
            dxa, dRa = xa + dz[:3], Ra + rotation_delta_from_g(dz[3:6]) @ Ra
            if kind.grounded:
                return constraint(kind, dxa, dRa, xb, Rb, d, t)
            dxb, dRb = xb + dz[6:9], Rb + rotation_delta_from_g(dz[9:12]) @ Rb
            return constraint(kind, dxa, dRa, dxb, dRb, d, t)

        B = jax.jacfwd(perturbed)(jnp.zeros(6 * nn))
        return jnp.concatenate([B.T @ lam, phi]), None

    return kernel


def reference_jacobian_rows(kind: JointKind, xa, Ra, xb, Rb, d, theta0=0.0):
    """Constraint Jacobian rows (n_equations, 12) at a configuration, numpy, spatial virtual
    motions ``(dx_a, dth_a, dx_b, dth_b)``; used by the builder to find redundant constraints."""
    Pa, Fa = xa + Ra @ d[0], Ra @ d[1]
    Pb, Fb = (d[2], d[3]) if kind.grounded else (xb + Rb @ d[2], Rb @ d[3])
    if kind.drive:
        Fb = Fb @ np.asarray(_axis_rotation(kind.axis, theta0))
    ra, rb, dist = Pa - xa, Pb - (xb if not kind.grounded else Pb), Pa - Pb
    rows = []
    for c in range(3):
        if kind.pos_lock[c]:
            n = Fb[:, c]
            rows.append(np.concatenate([n, np.cross(ra, n), -n, -np.cross(rb, n) + np.cross(n, dist)]))
    if kind.rot == "all":
        cols = []
        for m in range(3):
            e = np.zeros(3)
            e[m] = 1.0
            S = Fb.T @ np.cross(e, Fa.T).T  # Fb^T [e]x Fa
            cols.append(0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]]))
        A = np.stack(cols, 1)  # d axial / d (dth_a - dth_b)
        for r in A:
            rows.append(np.concatenate([np.zeros(3), r, np.zeros(3), -r]))
    elif kind.rot == "axis":
        k = kind.axis
        i, j = (k + 1) % 3, (k + 2) % 3
        pairs = [(Fa[:, k], Fb[:, i]), (Fa[:, k], Fb[:, j])] + ([(Fa[:, i], Fb[:, j])] if kind.drive else [])
    elif kind.rot == "universal":
        k = kind.axis
        pairs = [(Fa[:, (k + 1) % 3], Fb[:, (k + 2) % 3])]
    if kind.rot in ("axis", "universal"):
        for u, w in pairs:  # phi = u . w, u turns with a, w with b
            rows.append(np.concatenate([np.zeros(3), np.cross(u, w), np.zeros(3), np.cross(w, u)]))
    B = np.array(rows).reshape(-1, 12)
    return B[:, :6] if kind.grounded else B
