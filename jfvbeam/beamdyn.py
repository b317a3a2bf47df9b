"""OpenFAST BeamDyn blade property files (``*_BeamDyn_Blade.dat``): reader, writer, frames.

File format (BeamDyn user guide, "Blade Input File"): two header lines; ``station_total``;
``damp_type``; a section header, two lines of names/units and the six stiffness-proportional
damping coefficients ``mu1..mu6``; optionally (newer files) a "Modal Damping" section
(``n_modes`` and a line of ``zeta``); the "Distributed Properties" header; then per station
the span parameter ``eta`` (0 at the root, 1 at the tip, along the reference axis), a 6x6
stiffness and a 6x6 mass matrix.

BeamDyn's section frame has the beam axis as local ``x3`` (``Z_l``, the tangent of the
reference axis), ``x1`` flapwise and ``x2`` edgewise (chordwise), and orders the components
``(F1, F2, F3, M1, M2, M3)``: shear flap, shear edge, axial, bending about ``x1`` (edgewise
bending, ``EI_Edg``), bending about ``x2`` (``EI_Flp``), torsion.  Its mass matrix is
``[[m I, -m c~], [m c~, J]]`` with ``c = (X_cm, Y_cm, 0)`` and ``J`` about the reference
point (``i_Edg``, ``i_Flp``, ``i_plr``).

jfvbeam's section frame has the axis as ``e1``; here ``e1 = x3``, ``e2 = x1`` (flap
direction), ``e3 = x2`` (edge direction), a proper (cyclic) change of axes ``Q`` with
columns ``(0, 0, 1), (1, 0, 0), (0, 1, 0)`` in BeamDyn components.  Hence

    D_jfv = Q6^T D_bd Q6 = D_bd[P][:, P],   P = (2, 0, 1, 5, 3, 4)      (:func:`from_beamdyn_frame`)

(same for the mass matrix and ``mu``): jfvbeam's ``EI2`` (about ``e2``) is ``EI_Edg``, ``EI3``
is ``EI_Flp``; flapwise deflection is along ``e2``, edgewise along ``e3``.  The mass-matrix
form is preserved (``c_jfv = (0, X_cm, Y_cm)``).

The structural twist is not in the blade file but in the primary input file's key points
(``initial_twist``, degrees, about ``-Z_l``); :func:`read_beamdyn_key_points` reads them and
:func:`cantilever` applies it with :func:`~jfvbeam.section_data.rotate_law`.
"""

from __future__ import annotations

import os

import numpy as np

from .errors import ModelError
from .section_data import SectionTable, beam_line_from_table

__all__ = ["BD_TO_JFV", "BD_AXES", "from_beamdyn_frame", "to_beamdyn_frame", "read_beamdyn_blade",
           "write_beamdyn_blade", "read_beamdyn_key_points", "cantilever"]

#: jfvbeam component i is BeamDyn component ``BD_TO_JFV[i]`` (0-based).
BD_TO_JFV = (2, 0, 1, 5, 3, 4)
#: columns: jfvbeam's e1, e2, e3 in BeamDyn section components.
BD_AXES = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
_JFV_TO_BD = tuple(int(i) for i in np.argsort(BD_TO_JFV))


def from_beamdyn_frame(A):
    """A BeamDyn-ordered 6x6 matrix (or (..., 6, 6) stack, or a 6-vector) in jfvbeam order."""
    A = np.asarray(A, dtype=float)
    P = list(BD_TO_JFV)
    return A[..., P] if A.ndim == 1 else A[..., P, :][..., :, P]


def to_beamdyn_frame(A):
    """Inverse of :func:`from_beamdyn_frame`."""
    A = np.asarray(A, dtype=float)
    P = list(_JFV_TO_BD)
    return A[..., P] if A.ndim == 1 else A[..., P, :][..., :, P]


def _lines(path):
    with open(path, encoding="utf-8", errors="replace") as fh:
        return fh.read().splitlines()


def _first_float(line, what, path):
    try:
        return float(line.split()[0])
    except (IndexError, ValueError):
        raise ModelError(f"{path}: cannot read {what} from line {line!r}") from None


def read_beamdyn_blade(path) -> SectionTable:
    """Read a BeamDyn blade property file into a :class:`~jfvbeam.section_data.SectionTable`.

    Stations in ``eta`` (unit "eta"); stiffness and mass converted to jfvbeam order
    (:func:`from_beamdyn_frame`); ``mu`` permuted likewise.  ``meta`` keeps ``title`` (the
    two header lines), ``damp_type``, ``n_modes``/``zeta`` (modal damping, if present) and
    ``path``.  ``mu`` is set only when ``damp_type == 1``.
    """
    path = os.fspath(path)
    lines = _lines(path)
    if len(lines) < 10:
        raise ModelError(f"{path}: too short for a BeamDyn blade file")
    title = lines[:2]
    n = int(_first_float(lines[3], "station_total", path))
    damp_type = int(_first_float(lines[4], "damp_type", path))
    i = 5
    while i < len(lines) and "damping" not in lines[i].lower():
        i += 1
    try:
        mu_bd = np.array([float(t) for t in lines[i + 3].split()[:6]])
    except (IndexError, ValueError):
        raise ModelError(f"{path}: cannot read the six damping coefficients mu") from None
    i += 4
    meta = dict(title=title, damp_type=damp_type, path=path)
    if i < len(lines) and "modal" in lines[i].lower():
        n_modes = int(_first_float(lines[i + 1], "n_modes", path))
        meta["n_modes"] = n_modes
        meta["zeta"] = [float(t) for t in lines[i + 2].split()[:n_modes]]
        i += 3
    if i >= len(lines) or "distributed" not in lines[i].lower():
        raise ModelError(f"{path}: expected the 'Distributed Properties' header at line {i + 1}")
    try:
        vals = np.array([float(t) for ln in lines[i + 1:] for t in ln.split()])
    except ValueError as e:
        raise ModelError(f"{path}: non-numeric entry in the distributed properties ({e})") from None
    if vals.size != 73 * n:
        raise ModelError(f"{path}: expected {n} stations of 1 + 36 + 36 numbers, got {vals.size} numbers")
    vals = vals.reshape(n, 73)
    eta = vals[:, 0]
    K = from_beamdyn_frame(vals[:, 1:37].reshape(n, 6, 6))
    M = from_beamdyn_frame(vals[:, 37:].reshape(n, 6, 6))
    if abs(eta[0]) > 1e-12 or abs(eta[-1] - 1.0) > 1e-12:
        raise ModelError(f"{path}: the first and last stations must be eta = 0 and 1, got {eta[0]}, {eta[-1]}")
    meta["mu_beamdyn"] = mu_bd
    mu = from_beamdyn_frame(mu_bd) if damp_type == 1 else None
    return SectionTable(eta, K, M, mu, "eta", meta)


def _row(r):
    return "".join(f"{v:24.16E}" for v in r)


def write_beamdyn_blade(path, table: SectionTable, title=("BeamDyn blade written by jfvbeam", ""), damp_type=None,
                        mu=None, modal=None):
    """Write ``table`` (unit "eta", with mass) as a BeamDyn blade file; ``read`` gives it back exactly.

    Numbers are written with 17 significant digits (exact float64 round trip).  ``mu``
    (BeamDyn order, default the table's, or ``meta["mu_beamdyn"]``, or zeros), ``damp_type``
    (default 1 if the table has ``mu`` else ``meta`` or 0), ``modal = (n_modes, zeta)``
    (default ``meta``'s, if any) for the modal-damping section.
    """
    if table.unit != "eta" or table.mass is None:
        raise ModelError("write_beamdyn_blade: needs a table in eta with mass matrices")
    meta = table.meta or {}
    if mu is None:
        mu = to_beamdyn_frame(table.mu) if table.mu is not None else meta.get("mu_beamdyn", np.zeros(6))
    if damp_type is None:
        damp_type = 1 if table.mu is not None else int(meta.get("damp_type", 0))
    if modal is None and "n_modes" in meta:
        modal = (meta["n_modes"], meta["zeta"])
    title = list(title) + [""] * 2
    out = [title[0], title[1],
           "------ Blade Parameters --------------------------------------------------------",
           f"{len(table):<24d}station_total    - Number of blade input stations (-)",
           f"{int(damp_type):<24d}damp_type        - Damping type: 0: no damping; 1: damped",
           "------ Stiffness-Proportional Damping [used only if damp_type=1] ---------------",
           "   mu1        mu2        mu3        mu4        mu5        mu6",
           "   (-)        (-)        (-)        (-)        (-)        (-)",
           _row(np.asarray(mu, dtype=float))]
    if modal is not None:
        n_modes, zeta = modal
        out += ["------ Modal Damping [used only if damp_type=2] --------------------------------",
                f"{int(n_modes):<25d}n_modes    - Number of modal damping coefficients (-)",
                " ".join(repr(float(z)) for z in zeta) + "      zeta       - Damping coefficients for mode 1 through n_modes"]
    out.append("------ Distributed Properties --------------------------------------------------")
    K = to_beamdyn_frame(table.stiffness)
    M = to_beamdyn_frame(table.mass)
    for e, k, m in zip(table.stations, K, M):
        out.append(f"{e:24.16E}")
        out += [_row(r) for r in k] + [""] + [_row(r) for r in m] + [""]
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("\n".join(out) + "\n")
    return path


def read_beamdyn_key_points(path):
    """Key points of a BeamDyn primary input file: (k, 4) array ``x_r, y_r, z_r`` (m), twist (deg).

    Members are concatenated in file order (shared end points repeated).  ``initial_twist``
    is BeamDyn's structural twist, about ``-Z_l`` (IEC convention).
    """
    path = os.fspath(path)
    lines = _lines(path)
    i = next((k for k, ln in enumerate(lines) if "member_total" in ln), None)
    if i is None:
        raise ModelError(f"{path}: no 'member_total' line (not a BeamDyn primary input file?)")
    n_members = int(_first_float(lines[i], "member_total", path))
    i += 2
    counts = []
    for _ in range(n_members):
        counts.append(int(lines[i].split()[1]))
        i += 1
    i += 2  # names, units
    rows = []
    for c in counts:
        for _ in range(c):
            rows.append([float(t) for t in lines[i].split()[:4]])
            i += 1
    return np.array(rows)


def cantilever(table: SectionTable, key_points=None, length=None, n_elements=20, twist=True,
               beam_inertia="lumped", damping=False):
    """A clamped straight blade in jfvbeam: ``(model, params)``.

    The blade runs along global ``x`` from the clamped root node ``("blade", 0)`` to the tip
    ``("blade", 2 n)``; node and section frames are the global axes, so ``e1 = x`` (BeamDyn
    ``x3``), ``e2 = y`` (flap, BeamDyn ``x1``), ``e3 = z`` (edge, BeamDyn ``x2``).  ``length``
    (m) defaults to the key points' polyline length.  ``twist=True`` rotates the laws by the
    key points' ``initial_twist`` (linear in ``z_r``; BeamDyn fits a spline), which is about
    ``-Z_l``, i.e. ``-twist`` about ``e1``.  Pre-bend or sweep (key points off the ``z_r``
    axis) is refused.
    """
    from .model import ModelBuilder

    kp = None if key_points is None else np.asarray(key_points, dtype=float)
    if kp is not None:
        if np.max(np.abs(kp[:, :2])) > 1e-9 * max(1.0, np.max(np.abs(kp[:, 2]))):
            raise ModelError("cantilever: key points with pre-bend or sweep are not supported (straight blades only)")
        if length is None:
            length = float(np.sum(np.linalg.norm(np.diff(kp[:, :3], axis=0), axis=1)))
    if length is None:
        raise ModelError("cantilever: give the blade length or the key points")
    tw = None
    if twist and kp is not None:
        z = (kp[:, 2] - kp[0, 2]) / (kp[-1, 2] - kp[0, 2])
        ang = -np.deg2rad(kp[:, 3])  # about +e1

        def tw(eta):
            return np.interp(eta, z, ang)

    b = ModelBuilder()
    ids = beam_line_from_table(b, "blade", (0.0, 0.0, 0.0), (length, 0.0, 0.0), n_elements, table, twist=tw,
                               damping=damping)
    b.add_clamp(ids[0])
    return b.build(beam_inertia=beam_inertia)
