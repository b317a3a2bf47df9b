"""Beam cross-section laws: 6x6 stiffness (and damping) and mass properties per unit length.

Frames and ordering.  Everything here is in the *material (section) frame* of an
evaluation point: ``e1`` is normal to the section (along the beam), ``e2`` and ``e3`` lie
in the section plane.  Generalised strains and internal forces are ordered

    psi   = (eps1, eps2, eps3, kappa1, kappa2, kappa3)      (axial, shear 2, shear 3,
    theta = (T1,   T2,   T3,   M1,     M2,     M3)           torsion, bending 2, bending 3)

with ``theta = D psi`` (+ ``E psi_dot`` for viscoelastic laws).  Units: N for the force
rows / strain columns, N m and N m^2 for the couplings and the bending/torsion block.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ModelError

__all__ = ["Section", "MassProperties", "stiffness_from_constants", "check_law", "shift_matrix"]


def _skew(v):
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def shift_matrix(elastic_centre=(0.0, 0.0), shear_centre=None):
    """Map ``T`` from strains at the reference line to strains at the section centres.

    A reference line shifted by ``r = (0, y, z)`` (section frame) sees the strains
    ``eps_r = eps - r x kappa``.  The axial row uses the elastic (tension) centre, the two
    shear rows use the shear centre, so that a law diagonal about those centres becomes
    ``D_ref = T^T D_centre T`` about the reference line.
    """
    ye, ze = elastic_centre
    ys, zs = shear_centre if shear_centre is not None else elastic_centre
    T = np.eye(6)
    T[0, 3:] = -_skew((0.0, ye, ze))[0]
    T[1:3, 3:] = -_skew((0.0, ys, zs))[1:3]
    return T


def stiffness_from_constants(EA, GA2, GA3, GJ, EI2, EI3, elastic_centre=(0.0, 0.0), shear_centre=None):
    """6x6 stiffness about the reference line from engineering constants.

    ``EI2``/``EI3`` are the bending stiffnesses about ``e2``/``e3`` (N m^2), ``GA2``/``GA3``
    the shear stiffnesses along ``e2``/``e3`` (N), ``GJ`` torsion (N m^2), ``EA`` axial (N).
    Offsets ``(y, z)`` (m, section frame) locate the elastic centre (axial-bending
    coupling) and the shear centre (shear-torsion coupling) relative to the reference line.
    """
    diag = np.diag(np.array([EA, GA2, GA3, GJ, EI2, EI3], dtype=float))
    T = shift_matrix(elastic_centre, shear_centre)
    return T.T @ diag @ T


def check_law(D, what="section stiffness", allow_semidefinite=False):
    """Validate a 6x6 law: finite, symmetric, positive (semi-)definite. Returns a float array."""
    D = np.asarray(D, dtype=float)
    if D.shape != (6, 6):
        raise ModelError(f"{what}: expected a 6x6 matrix, got shape {D.shape}")
    if not np.all(np.isfinite(D)):
        raise ModelError(f"{what}: contains non-finite entries")
    scale = np.max(np.abs(D))
    if scale == 0.0 and not allow_semidefinite:
        raise ModelError(f"{what}: is zero")
    if np.max(np.abs(D - D.T)) > 1e-12 * max(scale, 1e-300):
        raise ModelError(f"{what}: is not symmetric (a conservative strain energy needs D = D^T)")
    w = np.linalg.eigvalsh(0.5 * (D + D.T))
    if allow_semidefinite:
        if w.min() < -1e-12 * max(scale, 1e-300):
            raise ModelError(f"{what}: is not positive semi-definite (smallest eigenvalue {w.min():.3e})")
    elif w.min() <= 1e-14 * scale:
        raise ModelError(f"{what}: is not positive definite (smallest eigenvalue {w.min():.3e})")
    return D


@dataclass(frozen=True)
class MassProperties:
    """Mass per unit length of a section, in the section frame.

    ``mass`` (kg/m); ``centre`` = ``(y, z)`` offset of the centre of mass from the
    reference line (m); ``inertia`` = 3x3 inertia per unit length about the centre of
    mass (kg m), section frame (``J11`` polar, ``J22``, ``J33`` bending).
    """

    mass: float
    centre: tuple = (0.0, 0.0)
    inertia: tuple = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    def matrix(self):
        """6x6 section mass matrix about the reference line: [[m I, -m cx], [m cx, J_ref]]."""
        m = float(self.mass)
        c = np.array([0.0, *self.centre], dtype=float)
        J = np.asarray(self.inertia, dtype=float)
        cx = _skew(c)
        M = np.zeros((6, 6))
        M[:3, :3] = m * np.eye(3)
        M[:3, 3:] = -m * cx
        M[3:, :3] = m * cx
        M[3:, 3:] = J - m * cx @ cx
        return M

    def validated(self, what="section mass"):
        if not np.isfinite(self.mass) or self.mass < 0:
            raise ModelError(f"{what}: mass per unit length must be finite and >= 0, got {self.mass}")
        J = np.asarray(self.inertia, dtype=float)
        if J.shape != (3, 3) or not np.all(np.isfinite(J)) or not np.all(np.isfinite(self.centre)):
            raise ModelError(f"{what}: inertia must be a finite 3x3 matrix and centre finite")
        if np.max(np.abs(J - J.T)) > 1e-12 * max(np.max(np.abs(J)), 1e-300):
            raise ModelError(f"{what}: inertia tensor is not symmetric")
        if np.linalg.eigvalsh(J).min() < -1e-14 * max(np.max(np.abs(J)), 1e-300):
            raise ModelError(f"{what}: inertia tensor is not positive semi-definite")
        return self


@dataclass(frozen=True)
class Section:
    """A section law: 6x6 stiffness ``D``, optional 6x6 damping ``E``, optional mass.

    Build one with :meth:`from_constants` or directly from a full 6x6 matrix
    (``Section(D)``), e.g. a bending-torsion coupled composite section.
    """

    stiffness: np.ndarray
    damping: np.ndarray | None = None
    mass: MassProperties | None = None

    @classmethod
    def from_constants(cls, EA, GA2, GA3, GJ, EI2, EI3, elastic_centre=(0.0, 0.0), shear_centre=None,
                       damping=None, mass=None):
        D = stiffness_from_constants(EA, GA2, GA3, GJ, EI2, EI3, elastic_centre, shear_centre)
        return cls(D, damping, mass)

    def validated(self, what="section"):
        """Return a copy with checked float arrays; raises :class:`ModelError` naming ``what``."""
        D = check_law(self.stiffness, f"{what}: stiffness")
        E = None
        if self.damping is not None:
            E = np.asarray(self.damping, dtype=float)
            if np.ndim(E) == 0:  # stiffness-proportional damping E = c D
                c = float(E)
                if not np.isfinite(c) or c < 0:
                    raise ModelError(f"{what}: damping coefficient must be finite and >= 0, got {c}")
                E = c * D
            E = check_law(E, f"{what}: damping", allow_semidefinite=True)
        mass = self.mass.validated(f"{what}: mass") if self.mass is not None else None
        return Section(D, E, mass)
