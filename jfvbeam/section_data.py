"""Spanwise section tables, 6x6 mass matrices and axis transformations of section laws.

Conventions (jfvbeam, section frame).  The beam axis is ``e1``; ``e2``, ``e3`` span the
section plane.  Strains and internal forces are ordered

    psi   = (eps1, eps2, eps3, kappa1, kappa2, kappa3)   (axial, shear 2, shear 3, torsion, bending 2, bending 3)
    theta = (T1, T2, T3, M1, M2, M3)                      theta = D psi   (N, N m)

all measured at the *reference line* of the beam (the line through the points
``p = x + R f`` of the nodes and their offsets).

6x6 mass matrix (the BeamDyn/VABS convention, here in jfvbeam's order).  With ``v`` the
velocity of the reference point, ``w`` the angular velocity of the section (both in
section-frame components) the kinetic energy per unit length is
``1/2 [v; w]^T M6 [v; w]`` with

    M6 = [[ m I,    -m c~ ],          c = (0, y_cm, z_cm): centre of mass from the reference point (m)
          [ m c~,    J_ref ]]         J_ref = J_cm - m c~ c~: inertia per length about the reference point (kg m)

(``c~`` the skew matrix of ``c``; ``m`` kg/m).  :func:`mass_matrix` and
:func:`mass_properties` convert exactly between ``M6`` and :class:`~jfvbeam.MassProperties`
(``mass``, ``centre = (y, z)``, ``inertia`` = ``J_cm``), the form jfvbeam's inertia uses.

Transfer matrix.  A reference line moved by ``r = (0, y, z)`` (section frame, from the old
line to the new one) is rigidly attached to the same section, ``p_new = p_old + R r``, so
its strains are ``eps_new = eps_old + kappa x r`` and its curvatures are unchanged:

    psi_new = T(r) psi_old,    T(r) = [[I, -r~], [0, I]].

The internal force is the same, the moment about the new point is ``M - r x T``, i.e.
``theta_new = T(r)^-T theta_old`` (so ``theta . psi`` is invariant), whence

    D_new = T(r)^-T D_old T(r)^-1 = T(-r)^T D_old T(-r)           (:func:`shift_law`).

The velocities transform with the same ``T`` (``v_new = v_old + w x r``), so the mass matrix
shifts by the same congruence (:func:`shift_mass`).  ``stiffness_from_constants`` of
:mod:`jfvbeam.sections` is ``shift_law(diag, -r_centre)`` for coincident centres.

Rotation.  Section axes turned to ``e'_j = Q_ij e_i`` (the columns of ``Q`` are the new
axes in old components) give components ``v' = Q^T v`` for every vector, so with
``Q6 = diag(Q, Q)``: ``psi' = Q6^T psi``, ``theta' = Q6^T theta`` and

    D' = Q6^T D Q6,   M6' = Q6^T M6 Q6                            (:func:`rotate_law`).

A rotation about ``e1`` by ``angle`` (:func:`axis_rotation`) is a structural twist; a
general ``Q`` is a change of the section axes (e.g. BeamDyn's frame, :mod:`jfvbeam.beamdyn`);
for a beam law ``Q`` should keep ``e1`` (``Q e1 = e1``) unless the result is re-permuted.

Interpolation.  :class:`SectionTable` interpolates every entry of the 6x6 stiffness and
mass matrices linearly in the station coordinate, as BeamDyn does between its stations.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import ModelError
from .sections import MassProperties, Section, check_law

__all__ = ["skew", "transfer_matrix", "shift_law", "shift_mass", "axis_rotation", "rotate_law", "rotate_mass",
           "mass_matrix", "mass_properties", "tension_centre", "shear_centre", "SectionTable", "sections_at",
           "beam_line_from_table"]


def skew(v):
    """3x3 matrix ``v~`` with ``v~ a = v x a``."""
    x, y, z = np.asarray(v, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _offset3(offset):
    r = np.asarray(offset, dtype=float).reshape(-1)
    if r.shape == (2,):
        r = np.array([0.0, r[0], r[1]])
    if r.shape != (3,) or not np.all(np.isfinite(r)):
        raise ModelError(f"offset must be (y, z) or (x, y, z) finite numbers, got {offset!r}")
    return r


def transfer_matrix(offset):
    """``T(r) = [[I, -r~], [0, I]]``: strains (or velocities) of the reference point moved by ``r``.

    ``offset``: ``(y, z)`` or ``(x, y, z)`` in the section frame (m), from the old reference
    point to the new one.  ``psi_new = T psi_old``, ``[v; w]_new = T [v; w]_old``.
    """
    T = np.eye(6)
    T[:3, 3:] = -skew(_offset3(offset))
    return T


def shift_law(D, offset):
    """Section law (stiffness or damping, 6x6) about a reference line moved by ``offset``.

    ``D_new = T(-r)^T D T(-r)`` (see the module docstring); ``offset`` = ``(y, z)`` (m, section
    frame) of the new reference line relative to the old.  Exactly invertible:
    ``shift_law(shift_law(D, r), -r) == D`` up to rounding.
    """
    T = transfer_matrix(-_offset3(offset))
    return T.T @ np.asarray(D, dtype=float) @ T


def shift_mass(M, offset):
    """6x6 mass matrix about a reference point moved by ``offset`` (m, section frame).

    Same congruence as :func:`shift_law`: the centre of mass seen from the new point is
    ``c - r`` and ``J_ref`` follows the parallel-axis theorem.
    """
    return shift_law(M, offset)


def axis_rotation(angle):
    """Rotation by ``angle`` (rad) about ``e1``: columns = the turned axes ``e1, e2', e3'``."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rotation6(rotation):
    Q = np.asarray(rotation, dtype=float)
    if Q.ndim == 0:
        Q = axis_rotation(float(Q))
    if Q.shape != (3, 3) or np.max(np.abs(Q.T @ Q - np.eye(3))) > 1e-12 or np.linalg.det(Q) < 0:
        raise ModelError("rotation must be an angle (rad, about e1) or a proper orthonormal 3x3 matrix")
    Q6 = np.zeros((6, 6))
    Q6[:3, :3] = Q
    Q6[3:, 3:] = Q
    return Q6


def rotate_law(D, rotation):
    """Components of a 6x6 law in turned section axes: ``D' = Q6^T D Q6``.

    ``rotation``: an angle (rad) about ``e1`` (:func:`axis_rotation`) or a 3x3 matrix whose
    columns are the new axes in the old frame.  A law given in axes turned by ``+a`` about
    ``e1`` (e.g. principal axes at a structural twist ``a``) reads ``rotate_law(D, -a)`` in the
    untwisted axes.
    """
    Q6 = _rotation6(rotation)
    return Q6.T @ np.asarray(D, dtype=float) @ Q6


def rotate_mass(M, rotation):
    """6x6 mass matrix in turned section axes (same congruence as :func:`rotate_law`)."""
    return rotate_law(M, rotation)


def mass_matrix(props: MassProperties):
    """6x6 mass matrix ``[[m I, -m c~], [m c~, J_ref]]`` of :class:`~jfvbeam.MassProperties`."""
    return props.matrix()


def mass_properties(M, rtol=1e-9, what="6x6 mass matrix"):
    """:class:`~jfvbeam.MassProperties` (``m``, centre ``(y, z)``, ``J_cm``) of a 6x6 mass matrix.

    Inverse of :func:`mass_matrix`: ``m = M[0, 0]``, ``c`` from ``M[3:, :3] = m c~``,
    ``J_cm = J_ref + m c~ c~``.  Raises :class:`~jfvbeam.ModelError` if ``M`` is not of that
    form to ``rtol`` (not symmetric, unequal translational masses, a centre of mass off the
    section plane, i.e. ``c1 != 0``).
    """
    M = np.asarray(M, dtype=float)
    if M.shape != (6, 6) or not np.all(np.isfinite(M)):
        raise ModelError(f"{what}: expected a finite 6x6 matrix, got shape {M.shape}")
    scale = max(np.max(np.abs(M)), 1e-300)
    m = M[0, 0]
    if np.max(np.abs(M - M.T)) > rtol * scale:
        raise ModelError(f"{what}: is not symmetric")
    if np.max(np.abs(M[:3, :3] - m * np.eye(3))) > rtol * scale:
        raise ModelError(f"{what}: translational block is not m I")
    S = M[3:, :3]  # m c~
    if np.max(np.abs(S + S.T)) > rtol * scale:
        raise ModelError(f"{what}: static-moment block is not skew (m c~)")
    if m == 0.0:
        if np.max(np.abs(S)) > rtol * scale:
            raise ModelError(f"{what}: static moment without mass")
        return MassProperties(0.0, (0.0, 0.0), M[3:, 3:].copy())
    c = np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]]) / (2.0 * m)
    if abs(c[0]) * m > rtol * scale:
        raise ModelError(f"{what}: centre of mass has an axial component {c[0]:.3e} m (must be in the section plane)")
    c[0] = 0.0
    cx = skew(c)
    J = M[3:, 3:] + m * cx @ cx
    J = 0.5 * (J + J.T)
    return MassProperties(float(m), (float(c[1]), float(c[2])), J)


def tension_centre(D):
    """``(y, z)`` (m) of the point about which the axial row decouples from bending.

    ``shift_law(D, tension_centre(D))[0, 4:6] == 0``: ``y = -D[0, 5] / D[0, 0]``,
    ``z = D[0, 4] / D[0, 0]`` (the elastic or tension centre).
    """
    D = np.asarray(D, dtype=float)
    return (-D[0, 5] / D[0, 0], D[0, 4] / D[0, 0])


def shear_centre(D):
    """``(y, z)`` (m) of the point about which the shear rows decouple from torsion.

    Solves ``shift_law(D, (y, z))[1:3, 3] == 0``: ``D[1:3, 1] z - D[1:3, 2] y = -D[1:3, 3]``.
    """
    D = np.asarray(D, dtype=float)
    A = np.column_stack([-D[1:3, 2], D[1:3, 1]])
    y, z = np.linalg.solve(A, -D[1:3, 3])
    return (float(y), float(z))


@dataclass(frozen=True)
class SectionTable:
    """Section laws at spanwise stations, interpolated linearly in between.

    ``stations`` (n,): increasing positions, ``unit`` "eta" (fraction of the span, 0..1) or
    "m" (arclength from the root).  ``stiffness`` (n, 6, 6) N, N m, N m^2 and ``mass``
    (n, 6, 6) (module convention, kg/m, kg, kg m) about the reference line, jfvbeam section
    frame and order.  ``mu`` (6,): optional stiffness-proportional damping coefficients (s),
    damping law ``E = diag(mu) D`` (BeamDyn's).  ``meta``: free-form (e.g. a file header).
    """

    stations: np.ndarray
    stiffness: np.ndarray
    mass: np.ndarray | None = None
    mu: np.ndarray | None = None
    unit: str = "eta"
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        s = np.asarray(self.stations, dtype=float).reshape(-1)
        K = np.asarray(self.stiffness, dtype=float)
        if self.unit not in ("eta", "m"):
            raise ModelError(f"section table: unit must be 'eta' or 'm', got {self.unit!r}")
        if s.size < 1 or K.shape != (s.size, 6, 6):
            raise ModelError(f"section table: stiffness must be ({s.size}, 6, 6), got {K.shape}")
        if np.any(np.diff(s) <= 0) or not np.all(np.isfinite(s)):
            raise ModelError("section table: stations must be finite and strictly increasing")
        object.__setattr__(self, "stations", s)
        object.__setattr__(self, "stiffness", K)
        if self.mass is not None:
            M = np.asarray(self.mass, dtype=float)
            if M.shape != K.shape:
                raise ModelError(f"section table: mass must be {K.shape}, got {M.shape}")
            object.__setattr__(self, "mass", M)
        if self.mu is not None:
            mu = np.asarray(self.mu, dtype=float).reshape(-1)
            if mu.shape != (6,):
                raise ModelError("section table: mu must have 6 entries")
            object.__setattr__(self, "mu", mu)

    def __len__(self):
        return self.stations.size

    def _interp(self, A, positions):
        x = np.atleast_1d(np.asarray(positions, dtype=float))
        s = self.stations
        tol = 1e-12 * max(1.0, abs(s[-1]))
        if np.any(x < s[0] - tol) or np.any(x > s[-1] + tol):
            raise ModelError(f"section table: positions outside the stations [{s[0]}, {s[-1]}] {self.unit}")
        x = np.clip(x, s[0], s[-1])
        if s.size == 1:
            return np.repeat(A, x.size, axis=0)
        k = np.clip(np.searchsorted(s, x, side="right") - 1, 0, s.size - 2)
        t = ((x - s[k]) / (s[k + 1] - s[k]))[:, None, None]
        return A[k] * (1.0 - t) + A[k + 1] * t

    def stiffness_at(self, positions):
        """(k, 6, 6) stiffness at ``positions`` (table unit), entrywise linear."""
        return self._interp(self.stiffness, positions)

    def mass_at(self, positions):
        """(k, 6, 6) mass matrices at ``positions`` (table unit), entrywise linear."""
        if self.mass is None:
            raise ModelError("section table has no mass")
        return self._interp(self.mass, positions)

    def transformed(self, offset=None, rotation=None):
        """The table about another reference line and/or in turned axes (every station).

        ``offset`` (y, z) m: :func:`shift_law` / :func:`shift_mass`, applied first;
        ``rotation``: :func:`rotate_law`.  ``mu`` is kept (exact only for rotations that
        permute equal coefficients or for offsets that keep the coupled rows' ``mu`` equal).
        """
        K, M = self.stiffness, self.mass
        if offset is not None:
            K = np.stack([shift_law(k, offset) for k in K])
            M = None if M is None else np.stack([shift_mass(m, offset) for m in M])
        if rotation is not None:
            K = np.stack([rotate_law(k, rotation) for k in K])
            M = None if M is None else np.stack([rotate_mass(m, rotation) for m in M])
        return SectionTable(self.stations, K, M, self.mu, self.unit, dict(self.meta))


def sections_at(table: SectionTable, positions, damping=False, rotation=None):
    """:class:`~jfvbeam.Section` laws at ``positions`` (table unit).

    Stiffness and (if the table has it) mass are interpolated entrywise, then the mass matrix
    is converted to :class:`~jfvbeam.MassProperties`.  ``damping=True`` adds ``E = diag(mu) D``
    (needs ``table.mu``; symmetric only where coupled rows share ``mu``).  ``rotation``: one
    angle (rad about ``e1``) or 3x3 matrix per position, or a single one, applied with
    :func:`rotate_law` to the interpolated laws (e.g. ``-twist`` to express principal-axis
    laws in untwisted section frames).
    """
    K = table.stiffness_at(positions)
    M = table.mass_at(positions) if table.mass is not None else None
    n = K.shape[0]
    rots = [None] * n
    if rotation is not None:
        r = np.asarray(rotation, dtype=float)
        if r.ndim == 0 or r.shape == (3, 3):
            rots = [r] * n
        elif r.shape[0] == n:
            rots = list(r)
        else:
            raise ModelError(f"sections_at: rotation must be one or {n} angles/matrices")
    if damping and table.mu is None:
        raise ModelError("sections_at: damping requested but the table has no mu")
    out = []
    for i in range(n):
        D = K[i] if rots[i] is None else rotate_law(K[i], rots[i])
        Mi = None
        if M is not None:
            Mi = M[i] if rots[i] is None else rotate_mass(M[i], rots[i])
            Mi = mass_properties(Mi, what=f"mass at position {np.atleast_1d(positions)[i]}")
        E = np.diag(table.mu) @ D if damping else None
        out.append(Section(check_law(D, f"stiffness at position {np.atleast_1d(positions)[i]}"), E, Mi))
    return out


def beam_line_from_table(builder, prefix, start, end, n_elements, table: SectionTable, first_node=None,
                         orientation=None, damping=False, twist=None):
    """Straight line of ``n_elements`` equal three-node beams with laws from ``table``.

    Like :meth:`~jfvbeam.ModelBuilder.add_beam_line` (nodes ``(prefix, k)``, k = 0..2n,
    beams ``(prefix, "beam", j)``, node frames ``orientation``, default global axes; the
    section frames follow the nodes with ``e1`` along the line), but each evaluation point
    (``xi = -+1/sqrt(3)`` of each beam) gets the table's law at its own span position: ``eta =
    s / L`` or ``s`` (m), ``s`` the distance from ``start``.  ``twist``: optional callable
    ``twist(position) -> angle`` (rad, table unit argument): the table's axes are turned by
    ``+twist`` about ``e1`` relative to the section frames, and the laws are rotated with
    ``rotate_law(D, -twist)``.  Returns the node ids.
    """
    start = np.asarray(start, dtype=float)
    end = np.asarray(end, dtype=float)
    L = float(np.linalg.norm(end - start))
    if L <= 0:
        raise ModelError(f"beam line {prefix!r}: start and end coincide")
    n_el = int(n_elements)
    if n_el < 1:
        raise ModelError(f"beam line {prefix!r}: n_elements must be >= 1")
    n = 2 * n_el
    ids = []
    for k in range(n + 1):
        if k == 0 and first_node is not None:
            ids.append(first_node)
            continue
        ids.append(builder.add_node((prefix, k), start + (end - start) * k / n, orientation))
    Le = L / n_el
    s = ((np.arange(n_el)[:, None] + 0.5) + np.array([-0.5, 0.5]) / np.sqrt(3.0)) * Le  # (E, 2) m
    pos = (s / L if table.unit == "eta" else s).reshape(-1)
    rot = None if twist is None else -np.array([float(twist(p)) for p in pos])
    secs = sections_at(table, pos, damping=damping, rotation=rot)
    for j in range(n_el):
        builder.add_beam((prefix, "beam", j), ids[2 * j: 2 * j + 3], secs[2 * j], section_II=secs[2 * j + 1])
    return ids
