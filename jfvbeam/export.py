"""Export of results to data files: xarray / NetCDF, CSV, numpy dictionaries and ParaView.

Variable names follow MBDyn's NetCDF output, so that post-processing written for MBDyn
reads jfvbeam results with few changes (``<label>`` is a node, beam or joint id turned
into a string by :func:`label`):

* ``node.struct.<label>.X`` (time, component): position, m, global;
* ``node.struct.<label>.R`` (time, component, axis): rotation matrix (node axes as columns);
* ``node.struct.<label>.Phi`` (time, component): rotation vector of ``R``, rad;
* ``node.struct.<label>.E`` (time, component): Euler 1-2-3 angles of ``R``, **deg**;
* ``node.struct.<label>.V`` / ``.Omega`` (time, component): velocity m/s, angular velocity
  rad/s, global;
* ``elem.beam.<label>.F`` / ``.M`` (time, point, local_component): internal force N /
  moment N m at the evaluation points, section frame; ``.F_global`` / ``.M_global``
  (time, point, component): the same in the global frame;
* ``elem.joint.<label>.F`` / ``.M`` (time, component): reaction force N / moment N m,
  global; ``.f`` / ``.m`` (time, local_component): the same in the joint's frame;
* ``energy.kinetic``, ``.strain``, ``.potential``, ``.total`` (time): J;
  ``run.violation`` (largest constraint residual, m or rad), ``run.iterations`` (time).

Conventions (also written into each variable's ``attrs``: ``units``, ``frame``,
``description``):

* ``R[:, i, j]`` is component ``i`` (global x, y, z) of node axis ``e_{j+1}``;
  ``Phi`` is the rotation vector of the absolute orientation (angle in [0, pi]) and ``E``
  the Euler 1-2-3 angles ``R = Rx(E1) Ry(E2) Rz(E3)`` **in degrees**, as MBDyn writes them
  (:meth:`Simulation.node_euler123 <jfvbeam.Simulation.node_euler123>` returns radians).
* Beam internal forces are given at the two evaluation points ``point = I, II``
  (``xi = -+1/sqrt(3)``); ``F``, ``M`` are in the section frame (components 1 axial / 2, 3
  shear; 1 torsion / 2, 3 bending) like MBDyn's ``.act`` output and NetCDF ``F_I``,
  ``M_I``, ``F_II``, ``M_II`` (``F.sel(point="I")`` is MBDyn's ``F_I``); ``F_global`` and
  ``M_global`` are the same in the global frame.
* Joint reactions are the force and moment the joint exerts on its node a (jfvbeam's
  convention; for a grounded joint the only node).  ``F``, ``M``: global frame; ``f``,
  ``m``: in the joint frame ``R_a Q_a`` when ``params`` are given (the frame the joint was
  defined in, carried by node a, like MBDyn's local reactions), otherwise in node a's
  frame (``attrs["frame"]`` says which).
* Coordinates: ``time`` (s), ``component`` = x, y, z (global), ``local_component`` = 1,
  2, 3 (section, node or joint frame), ``axis`` = e1, e2, e3, ``point`` = I, II.
* Dataset ``attrs``: ``jfvbeam_version``, ``source`` (the result type), and
  ``node_labels``, ``beam_labels``, ``joint_labels``: JSON objects mapping each label to
  the ``repr`` of its id (e.g. ``{"blade_3": "('blade', 3)"}``).

A :class:`~jfvbeam.StaticSolution` gives the same names without the ``time`` dimension
(plus the node displacements ``node.struct.<label>.U``, the beams' evaluation point
positions ``X``, initial arc lengths ``s``, strains ``nu`` and curvatures ``k``, and the
clamps' reactions as joints ``clamp_<node label>``); a :class:`~jfvbeam.ModalResult`
gives ``mode.frequency`` (Hz), ``mode.damping_ratio``, ``mode.eigenvalue_real`` /
``_imag`` (1/s) and per node ``node.struct.<label>.X`` / ``.Phi`` mode shapes over the
dimension ``mode``.

Files: :func:`to_netcdf` (xarray + h5netcdf), :func:`to_csv` (one wide CSV per group,
read back by :func:`read_csv`), :func:`to_numpy` (a dict of arrays), :func:`to_vtk`
(ParaView ``.pvd`` time series of ``.vtu`` files, through meshio).  xarray, h5netcdf (with
h5py) and meshio are optional: ``pip install "jfvbeam[io]"``.
"""

from __future__ import annotations

import json
import os
import re
from typing import NamedTuple

import numpy as np

__all__ = ["label", "labels", "to_numpy", "to_xarray", "to_netcdf", "to_csv", "read_csv", "to_vtk"]

_IO_HINT = 'pip install "jfvbeam[io]"'
COMPONENT = ("x", "y", "z")
LOCAL = ("1", "2", "3")
AXIS = ("e1", "e2", "e3")
POINT = ("I", "II")


def _require(name):
    import importlib

    try:
        return importlib.import_module(name)
    except ImportError as e:
        raise ImportError(f"jfvbeam.export needs the optional package {name!r}: {_IO_HINT}") from e


def _version():
    from . import __version__

    return __version__


# ----------------------------------------------------------------------------------------
# labels
# ----------------------------------------------------------------------------------------
def label(item_id) -> str:
    """A file- and name-safe string for a node/beam/joint id: tuple parts joined by ``_``
    (``("blade", 3)`` -> ``"blade_3"``), characters other than letters, digits, ``_``,
    ``-`` and ``+`` replaced by ``_``."""
    if isinstance(item_id, (tuple, list)):
        s = "_".join(label(p) for p in item_id)
    else:
        s = str(item_id)
    s = re.sub(r"[^A-Za-z0-9_+\-]", "_", s)
    return s if s else "_"


def labels(ids) -> list:
    """:func:`label` of each id, made unique in order: a repeat gets ``__2``, ``__3``, ..."""
    out, seen = [], set()
    for i in ids:
        s = base = label(i)
        k = 1
        while s in seen:
            k += 1
            s = f"{base}__{k}"
        seen.add(s)
        out.append(s)
    return out


def _mapping(ids, labs):
    return json.dumps({lab: repr(i) for lab, i in zip(labs, ids)})


# ----------------------------------------------------------------------------------------
# collection: result object -> variables (no optional dependency)
# ----------------------------------------------------------------------------------------
class _Var(NamedTuple):
    dims: tuple
    data: np.ndarray
    attrs: dict


class _Collected(NamedTuple):
    variables: dict  # name -> _Var (insertion order = file order)
    coords: dict  # name -> (dims, values, attrs)
    attrs: dict


def _rotvec(R):
    from .results import _rotvec as f

    return np.asarray(f(np.asarray(R)))


def _euler(R):
    from .results import _euler as f

    return np.asarray(f(np.asarray(R)))


def _node_vars(out, lab, node_id, X, R, Phi, E, V=None, W=None, lead=()):
    p = f"node.struct.{lab}."
    nid = repr(node_id)
    c, m = lead + ("component",), lead + ("component", "axis")
    out[p + "X"] = _Var(c, X, dict(units="m", frame="global", description="node position", id=nid))
    out[p + "R"] = _Var(m, R, dict(units="1", frame="global",
                                   description="node rotation matrix: column j = node axis e_{j+1} (global "
                                               "components)", id=nid))
    out[p + "Phi"] = _Var(c, Phi, dict(units="rad", frame="global",
                                             description="rotation vector of the node rotation matrix (angle in "
                                                         "[0, pi])", id=nid))
    out[p + "E"] = _Var(c, E, dict(units="deg", frame="global",
                                                       description="Euler 1-2-3 angles of the node frame, "
                                                                   "R = Rx(E1) Ry(E2) Rz(E3), degrees (as MBDyn)",
                                                       id=nid))
    if V is not None:
        out[p + "V"] = _Var(c, V, dict(units="m/s", frame="global", description="node velocity", id=nid))
        out[p + "Omega"] = _Var(c, W, dict(units="rad/s", frame="global", description="node angular velocity",
                                           id=nid))


def _beam_vars(out, lab, beam_id, node_labels, Fl, Ml, Fg, Mg, lead=()):
    p = f"elem.beam.{lab}."
    loc, glo = lead + ("point", "local_component"), lead + ("point", "component")
    base = dict(id=repr(beam_id), nodes=" ".join(node_labels))
    sec = "section frame (1 axial, 2 and 3 shear / 1 torsion, 2 and 3 bending)"
    out[p + "F"] = _Var(loc, Fl, dict(base, units="N", frame=sec,
                                      description="internal force at the evaluation points I, II (as MBDyn's F_I, "
                                                  "F_II)"))
    out[p + "M"] = _Var(loc, Ml, dict(base, units="N m", frame=sec,
                                      description="internal moment at the evaluation points I, II (as MBDyn's M_I, "
                                                  "M_II)"))
    out[p + "F_global"] = _Var(glo, Fg, dict(base, units="N", frame="global",
                                             description="internal force at the evaluation points I, II"))
    out[p + "M_global"] = _Var(glo, Mg, dict(base, units="N m", frame="global",
                                             description="internal moment at the evaluation points I, II"))


def _joint_vars(out, lab, joint_id, node_label, FM, frames, frame_name, lead=()):
    """``FM`` (..., 6) global force and moment on node a; ``frames`` (..., 3, 3) local axes."""
    p = f"elem.joint.{lab}."
    c, lc = lead + ("component",), lead + ("local_component",)
    base = dict(id=repr(joint_id), node=node_label)
    desc = "the joint exerts on its node a ({})".format(node_label)
    out[p + "F"] = _Var(c, FM[..., :3], dict(base, units="N", frame="global", description="reaction force " + desc))
    out[p + "M"] = _Var(c, FM[..., 3:], dict(base, units="N m", frame="global",
                                             description="reaction moment " + desc))
    out[p + "f"] = _Var(lc, np.einsum("...ji,...j->...i", frames, FM[..., :3]),
                        dict(base, units="N", frame=frame_name, description="reaction force " + desc))
    out[p + "m"] = _Var(lc, np.einsum("...ji,...j->...i", frames, FM[..., 3:]),
                        dict(base, units="N m", frame=frame_name, description="reaction moment " + desc))


def _joint_table(model):
    """(joint ids, node-a index per joint, group index, row in group) in reaction order."""
    ids, na, gr, row = [], [], [], []
    for g, (_, nodes, jids) in enumerate(model.joint_groups):
        for r, j in enumerate(jids):
            ids.append(j)
            na.append(int(nodes[r, 0]))
            gr.append(g)
            row.append(r)
    return ids, na, gr, row


def _joint_frames(model, params, R_a, g, r):
    """Local axes of one joint: ``R_a Q_a`` with params, else node a's axes ``R_a``."""
    if params is None:
        return R_a, "node a frame (the joint's node a axes)"
    Q = np.asarray(params.joints[g].Q_a)[r]
    return R_a @ Q, "joint frame (R_a Q_a: the joint axes carried by node a)"


_CC = {"component": ("component", np.array(COMPONENT), {"description": "global frame x, y, z"}),
       "local_component": ("local_component", np.array(LOCAL),
                           {"description": "components in a local (section, node or joint) frame"}),
       "axis": ("axis", np.array(AXIS), {"description": "node axes (columns of R)"}),
       "point": ("point", np.array(POINT), {"description": "beam evaluation points xi = -1/sqrt(3), +1/sqrt(3)"})}


def _coords(variables, extra=None):
    used = {d for v in variables.values() for d in v.dims}
    c = {k: _CC[k] for k in _CC if k in used}
    c.update(extra or {})
    return c


def _collect_simulation(sim, params=None) -> _Collected:
    model = sim.model
    T = sim.time.shape[0]
    nl = labels(model.node_ids)
    bl = labels(model.beam_ids)
    out = {}
    lead = ("time",)
    Phi, Eul = _rotvec(sim.rotation), np.rad2deg(_euler(sim.rotation))
    for i, (nid, lab) in enumerate(zip(model.node_ids, nl)):
        _node_vars(out, lab, nid, sim.position[:, i], sim.rotation[:, i], Phi[:, i], Eul[:, i], sim.velocity[:, i],
                   sim.angular_velocity[:, i], lead)
    for e, (bid, lab) in enumerate(zip(model.beam_ids, bl)):
        _beam_vars(out, lab, bid, [nl[k] for k in model.beam_nodes[e]], sim.section_force_local[:, e],
                   sim.section_moment_local[:, e], sim.section_force[:, e], sim.section_moment[:, e], lead)
    jids, na, gr, row = _joint_table(model)
    jl = labels(jids)
    for k, (jid, lab) in enumerate(zip(jids, jl)):
        frames, fname = _joint_frames(model, params, sim.rotation[:, na[k]], gr[k], row[k])
        _joint_vars(out, lab, jid, nl[na[k]], sim.reactions[:, k], frames, fname, lead)
    for name, arr in (("kinetic", sim.kinetic_energy), ("strain", sim.strain_energy),
                      ("potential", sim.potential_energy), ("total", sim.total_energy)):
        out["energy." + name] = _Var(lead, np.asarray(arr), dict(units="J", description=f"{name} energy"))
    out["run.violation"] = _Var(lead, np.asarray(sim.violation),
                                dict(units="m or rad", description="largest constraint residual"))
    out["run.iterations"] = _Var(lead, np.asarray(sim.iterations),
                                 dict(units="1", description="Newton iterations in the output interval"))
    coords = _coords(out, {"time": ("time", np.asarray(sim.time), {"units": "s", "description": "time"})})
    attrs = dict(source="Simulation", jfvbeam_version=_version(), status=str(sim.status.name), steps=int(sim.steps),
                 cuts=int(sim.cuts), n_times=int(T), node_labels=_mapping(model.node_ids, nl),
                 beam_labels=_mapping(model.beam_ids, bl), joint_labels=_mapping(jids, jl),
                 conventions=_CONVENTIONS)
    return _Collected(out, coords, attrs)


def _collect_static(sol, model=None, params=None) -> _Collected:
    nl = labels(sol.node_ids)
    out = {}
    Phi, Eul = _rotvec(sol.rotation), np.rad2deg(_euler(sol.rotation))
    for i, (nid, lab) in enumerate(zip(sol.node_ids, nl)):
        _node_vars(out, lab, nid, sol.position[i], sol.rotation[i], Phi[i], Eul[i])
        out[f"node.struct.{lab}.U"] = _Var(("component",), sol.displacement[i],
                                           dict(units="m", frame="global", description="displacement from the "
                                                                                         "initial position",
                                                id=repr(nid)))
    s = sol.sections
    bids = ()
    if s is not None:
        E = s.force.shape[0]
        bids = model.beam_ids if model is not None else tuple(range(E))
        bl = labels(bids)
        for e, (bid, lab) in enumerate(zip(bids, bl)):
            nodes = [nl[k] for k in model.beam_nodes[e]] if model is not None else []
            _beam_vars(out, lab, bid, nodes, s.force_local[e], s.moment_local[e], s.force[e], s.moment[e])
            p = f"elem.beam.{lab}."
            out[p + "X"] = _Var(("point", "component"), s.position[e],
                                dict(units="m", frame="global", description="evaluation point position"))
            out[p + "nu"] = _Var(("point", "local_component"), s.strain[e, :, :3],
                                 dict(units="1", frame="section frame", description="strains (axial, shear 2, 3)"))
            out[p + "k"] = _Var(("point", "local_component"), s.strain[e, :, 3:],
                                dict(units="1/m", frame="section frame", description="curvatures (torsion, "
                                                                                     "bending 2, 3)"))
            out[p + "s"] = _Var(("point",), s.arclength[e], dict(units="m", description="initial arc length along "
                                                                                         "the line of beams"))
    else:
        bl = []
    # joints: clamps (as MBDyn clamp joints, labelled clamp_<node>) then the model's joints
    items = [(("clamp", n), "clamp", n) for n in sol.reactions] + [(j, "joint", j) for j in sol.joint_reactions]
    jids = [it[0] for it in items]
    jl = labels(jids)
    index = {nid: i for i, nid in enumerate(sol.node_ids)}
    table = {}
    if model is not None:
        ids, na, gr, row = _joint_table(model)
        table = {j: (na[k], gr[k], row[k]) for k, j in enumerate(ids)}
    for (jid, kind, key), lab in zip(items, jl):
        if kind == "clamp":
            ia = index[key]
            FM = np.asarray(sol.reactions[key])
            frames, fname = sol.rotation[ia], "node a frame (the clamped node's axes)"
        else:
            FM = np.asarray(sol.joint_reactions[key])
            if key not in table:  # no model: node a unknown, local = global
                _joint_vars(out, lab, jid, "", FM, np.eye(3), "global (node a unknown without the model)")
                continue
            ia, g, r = table[key]
            frames, fname = _joint_frames(model, params, sol.rotation[ia], g, r)
        _joint_vars(out, lab, jid, nl[ia], FM, frames, fname)
    attrs = dict(source="StaticSolution", jfvbeam_version=_version(), status=str(sol.status.name),
                 load_steps=int(sol.load_steps), iterations=int(sol.iterations),
                 node_labels=_mapping(sol.node_ids, nl), beam_labels=_mapping(bids, bl),
                 joint_labels=_mapping(jids, jl), conventions=_CONVENTIONS)
    return _Collected(out, _coords(out), attrs)


def _collect_modal(res) -> _Collected:
    nl = labels(res.node_ids)
    k = res.frequencies.shape[0]
    out = {"mode.frequency": _Var(("mode",), np.asarray(res.frequencies),
                                  dict(units="Hz", description="undamped natural frequency |lambda| / 2 pi")),
           "mode.damping_ratio": _Var(("mode",), np.asarray(res.damping_ratios), dict(units="1")),
           "mode.eigenvalue_real": _Var(("mode",), np.asarray(res.eigenvalues).real, dict(units="1/s")),
           "mode.eigenvalue_imag": _Var(("mode",), np.asarray(res.eigenvalues).imag, dict(units="1/s"))}
    for i, (nid, lab) in enumerate(zip(res.node_ids, nl)):
        p = f"node.struct.{lab}."
        out[p + "X"] = _Var(("mode", "component"), res.shapes[:, i, :3],
                            dict(units="1 (shape)", frame="global", description="mode shape: displacement",
                                 id=repr(nid)))
        out[p + "Phi"] = _Var(("mode", "component"), res.shapes[:, i, 3:],
                              dict(units="1 (shape)", frame="global",
                                   description="mode shape: small rotation (rad per unit shape)", id=repr(nid)))
    coords = _coords(out, {"mode": ("mode", np.arange(k), {"description": "mode index, by frequency"})})
    attrs = dict(source="ModalResult", jfvbeam_version=_version(), mode_labels=json.dumps(list(res.labels)),
                 node_labels=_mapping(res.node_ids, nl), conventions=_CONVENTIONS)
    return _Collected(out, coords, attrs)


_CONVENTIONS = ("SI units. Node R: column j = node axis e_{j+1} in global components; Phi: rotation vector of R; "
                "E: Euler 1-2-3 angles in degrees (MBDyn). Beam F, M: internal force and moment at the evaluation "
                "points I, II in the section frame (MBDyn .act); F_global, M_global: global frame. Joint F, M: "
                "force and moment the joint exerts on its node a, global; f, m: the same in the frame named by "
                "the variable's 'frame' attribute.")


def _collect(obj, model=None, params=None) -> _Collected:
    from .analyses.dynamic import Simulation
    from .analyses.modal import ModalResult
    from .results import StaticSolution

    if isinstance(obj, Simulation):
        return _collect_simulation(obj, params)
    if isinstance(obj, StaticSolution):
        return _collect_static(obj, model, params)
    if isinstance(obj, ModalResult):
        return _collect_modal(obj)
    raise TypeError(f"cannot export a {type(obj).__name__}: expected a Simulation, StaticSolution or ModalResult")


# ----------------------------------------------------------------------------------------
# numpy / xarray / NetCDF
# ----------------------------------------------------------------------------------------
def to_numpy(obj, *, model=None, params=None) -> dict:
    """Dict ``name -> numpy array`` of the variables of the module table, plus the
    coordinates (``time``, ``component``, ...).  ``obj``: a
    :class:`~jfvbeam.Simulation`, :class:`~jfvbeam.StaticSolution` (``model`` names its
    beams and joints; otherwise beams are labelled by index) or
    :class:`~jfvbeam.ModalResult`; ``params``: joint frames for ``f``, ``m``."""
    c = _collect(obj, model, params)
    d = {k: np.asarray(v[1]) for k, v in c.coords.items()}
    d.update({k: np.asarray(v.data) for k, v in c.variables.items()})
    return d


def to_xarray(obj, *, model=None, params=None):
    """:class:`xarray.Dataset` of a result with MBDyn-style names (see the module table);
    units, frames and descriptions in each variable's ``attrs``; labels, version and
    conventions in the dataset's ``attrs``.  Arguments as :func:`to_numpy`."""
    xr = _require("xarray")
    c = _collect(obj, model, params)
    coords = {k: xr.Variable(dims, vals, attrs) for k, (dims, vals, attrs) in c.coords.items()}
    data = {k: xr.Variable(v.dims, np.asarray(v.data), v.attrs) for k, v in c.variables.items()}
    return xr.Dataset(data, coords=coords, attrs=c.attrs)


def to_netcdf(obj, path, *, model=None, params=None):
    """Write :func:`to_xarray` of ``obj`` to the NetCDF-4 file ``path`` (h5netcdf engine);
    returns ``path``.  Read back with ``xarray.open_dataset(path, engine="h5netcdf")``."""
    _require("h5netcdf")
    _require("h5py")  # h5netcdf >= 1.7 no longer pulls in its HDF5 writer
    ds = to_xarray(obj, model=model, params=params)
    ds.to_netcdf(path, engine="h5netcdf")
    return path


# ----------------------------------------------------------------------------------------
# CSV
# ----------------------------------------------------------------------------------------
_GROUPS = (("node.", "nodes"), ("elem.beam.", "beams"), ("elem.joint.", "joints"))


def _group(name):
    for prefix, file in _GROUPS:
        if name.startswith(prefix):
            return file
    return "global"


def to_csv(obj, folder, *, model=None, params=None) -> list:
    """Write wide CSV tables into ``folder`` (created if needed); returns the paths.

    One file per group, ``nodes.csv``, ``beams.csv``, ``joints.csv`` and ``global.csv``
    (energies, run data, modal frequencies), with one row per output time (per mode for a
    :class:`~jfvbeam.ModalResult`, a single row for a static solution) and a first column
    ``time`` (``mode``).  Each variable of the module table is flattened into columns
    named ``<variable>[<coordinates>]``, e.g. ``node.struct.tip.X[z]``,
    ``node.struct.tip.R[x,e2]``, ``elem.beam.b_beam_0.F[II,3]``.  Values are written with
    17 significant digits (exact float64 round trip).  ``metadata.json`` holds the
    dataset attributes and, per variable, its file, dims, shape and attributes (units,
    frame); :func:`read_csv` rebuilds the arrays from it.  No optional dependency.
    """
    import csv

    c = _collect(obj, model, params)
    os.makedirs(folder, exist_ok=True)
    lead = next((d for d in ("time", "mode") if d in c.coords), None)
    n_rows = len(c.coords[lead][1]) if lead else 1
    tables = {}
    meta = {"attrs": c.attrs, "lead": lead, "variables": {}}
    for name, v in c.variables.items():
        data = np.asarray(v.data)
        has_lead = bool(v.dims) and v.dims[0] == lead
        inner_dims = v.dims[1:] if has_lead else v.dims
        inner = data.shape[1:] if has_lead else data.shape
        flat = data.reshape(n_rows, -1)
        names = []
        for idx in np.ndindex(*inner):
            keys = ",".join(str(c.coords[d][1][i]) for d, i in zip(inner_dims, idx))
            names.append(f"{name}[{keys}]" if keys else name)
        file = _group(name)
        tables.setdefault(file, ([], []))
        tables[file][0].extend(names)
        tables[file][1].append(flat)
        meta["variables"][name] = dict(file=file + ".csv", dims=list(v.dims), shape=list(data.shape),
                                       dtype=str(data.dtype), columns=[names[0], names[-1]],
                                       attrs={k: (str(x) if not isinstance(x, (int, float)) else x)
                                              for k, x in v.attrs.items()})
    meta["coords"] = {k: dict(dims=list(d), values=np.asarray(val).tolist(), attrs=a)
                      for k, (d, val, a) in c.coords.items()}
    paths = []
    for file, (names, blocks) in tables.items():
        path = os.path.join(folder, file + ".csv")
        cols = np.concatenate(blocks, axis=1)
        head = [lead] if lead else []
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(head + names)
            for r in range(n_rows):
                row = ([repr(float(c.coords[lead][1][r])) if lead == "time" else str(int(c.coords[lead][1][r]))]
                       if lead else [])
                w.writerow(row + [repr(float(x)) if np.issubdtype(cols.dtype, np.floating) else str(x)
                                  for x in cols[r]])
        paths.append(path)
    mpath = os.path.join(folder, "metadata.json")
    with open(mpath, "w") as fh:
        json.dump(meta, fh, indent=1)
    paths.append(mpath)
    return paths


def read_csv(folder) -> dict:
    """Arrays written by :func:`to_csv` (a dict like :func:`to_numpy`'s), shapes and dtypes
    restored from ``metadata.json``."""
    import csv

    with open(os.path.join(folder, "metadata.json")) as fh:
        meta = json.load(fh)
    tables = {}
    out = {k: np.asarray(v["values"]) for k, v in meta["coords"].items()}
    for name, v in meta["variables"].items():
        if v["file"] not in tables:
            with open(os.path.join(folder, v["file"]), newline="") as fh:
                rows = list(csv.reader(fh))
            head = rows[0]
            tables[v["file"]] = ({h: i for i, h in enumerate(head)}, rows[1:])
        col, rows = tables[v["file"]]
        i0, i1 = col[v["columns"][0]], col[v["columns"][1]]
        vals = np.array([[float(x) for x in r[i0: i1 + 1]] for r in rows])
        out[name] = vals.astype(v["dtype"]).reshape(v["shape"])
    return out


# ----------------------------------------------------------------------------------------
# VTK (ParaView)
# ----------------------------------------------------------------------------------------
def _mesh_cells(model):
    """Line cells (two per beam: node 0-1 carries point I, node 1-2 point II) and vertex
    cells for the nodes in no beam."""
    c = np.asarray(model.beam_nodes)
    lines = np.stack([c[:, [0, 1]], c[:, [1, 2]]], 1).reshape(-1, 2)
    in_beam = np.zeros(model.n_nodes, bool)
    in_beam[c.ravel()] = True
    verts = np.flatnonzero(~in_beam).reshape(-1, 1)
    blocks = []
    if len(lines):
        blocks.append(("line", lines.astype(np.int64)))
    if len(verts):
        blocks.append(("vertex", verts.astype(np.int64)))
    return blocks, len(lines), len(verts)


def _cell_fields(model, n_lines, n_verts, fields):
    """meshio cell_data: ``fields`` name -> (E, 2, ...) beam values, NaN (or -1) on vertices."""
    cd = {}
    E = model.n_beams
    for name, val in fields.items():
        val = np.asarray(val)
        per = [val.reshape((2 * E,) + val.shape[2:])] if n_lines else []
        if n_verts:
            fill = -1 if np.issubdtype(val.dtype, np.integer) else np.nan
            per.append(np.full((n_verts,) + val.shape[2:], fill, dtype=val.dtype))
        cd[name] = per
    return cd


def _beam_index_fields(model):
    E = model.n_beams
    return {"beam": np.repeat(np.arange(E), 2).reshape(E, 2).astype(np.int64),
            "point": np.tile(np.arange(2), (E, 1)).astype(np.int64),
            "arclength": np.asarray(model.beam_arclength, dtype=float).reshape(E, 2)}


def _point_fields(R, **extra):
    d = {"e1": R[:, :, 0], "e2": R[:, :, 1], "e3": R[:, :, 2], "node": np.arange(R.shape[0], dtype=np.int64)}
    d.update({k: np.asarray(v) for k, v in extra.items() if v is not None})
    return d


def _write_vtu(meshio, path, points, blocks, point_data, cell_data):
    mesh = meshio.Mesh(np.asarray(points, dtype=float), blocks, point_data=point_data, cell_data=cell_data)
    meshio.write(path, mesh, file_format="vtu")


def _write_pvd(path, entries):
    """ParaView collection: ``entries`` = [(time, file name relative to the .pvd)]."""
    with open(path, "w") as fh:
        fh.write('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
                 '  <Collection>\n')
        for t, f in entries:
            fh.write(f'    <DataSet timestep="{t!r}" group="" part="0" file="{f}"/>\n')
        fh.write("  </Collection>\n</VTKFile>\n")


def _configuration(reference):
    """(positions (N, 3), rotations (N, 3, 3)) of Params, a StaticSolution or a State."""
    from .model import Params
    from .results import StaticSolution
    from .state import State

    if isinstance(reference, Params):
        return np.asarray(reference.nodes.position), np.asarray(reference.nodes.orientation)
    if isinstance(reference, StaticSolution):
        return np.asarray(reference.position), np.asarray(reference.rotation)
    if isinstance(reference, State):
        return np.asarray(reference.x), np.asarray(reference.R)
    raise TypeError(f"reference must be Params, a StaticSolution or a State, got {type(reference).__name__}")


def mode_scale(model, shape, scale=None):
    """Amplitude of a mode shape (N, 6) for display: ``scale`` if given, else largest
    displacement 10 % of the model extent (or largest rotation 0.5 rad for a pure
    rotation mode)."""
    if scale is not None:
        return float(scale)
    u = np.max(np.linalg.norm(shape[:, :3], axis=1))
    if u > 1e-12 * np.max(np.abs(shape)):
        return 0.1 * model.length_scale / u
    r = np.max(np.linalg.norm(shape[:, 3:], axis=1))
    return 0.5 / r if r > 0 else 1.0


def mode_configuration(x0, R0, shape, amplitude):
    """Positions and rotations of a mode shape (N, 6) at ``amplitude``: ``x0 + a u``,
    ``exp(a phi) R0`` (global small-rotation components)."""
    from .rotations import rotation_from_rotvec

    x = x0 + amplitude * shape[:, :3]
    R = np.asarray(rotation_from_rotvec(amplitude * np.asarray(shape[:, 3:]))) @ R0
    return x, R


def to_vtk(obj, folder, *, model=None, every=1, name=None, mode=None, reference=None, n_phases=16, scale=None):
    """Write ParaView files of a result into ``folder``; returns the path of the main file.

    The mesh is the beam reference lines: points are the nodes (``model.node_ids`` order),
    cells two ``line`` segments per beam (nodes 0-1 carrying the evaluation point I's
    values, nodes 1-2 point II's: no averaging), plus a ``vertex`` cell for each node in no
    beam (bodies, joints; NaN cell values).  Point data: ``displacement`` (m, from the
    initial configuration), the node axes ``e1``, ``e2``, ``e3`` (unit vectors, global),
    ``node`` (index); for a simulation also ``velocity`` (m/s), ``angular_velocity``
    (rad/s).  Cell data: ``force``, ``moment`` (global, N, N m), ``force_local``,
    ``moment_local`` (section frame), ``beam`` (index), ``point`` (0 = I, 1 = II),
    ``arclength`` (m, of the evaluation point).

    * :class:`~jfvbeam.Simulation`: ``<name>.pvd`` (default ``name`` "simulation")
      referencing ``<name>_<k>.vtu`` for every ``every``-th output time (timestep = time, s).
    * :class:`~jfvbeam.StaticSolution` (``model`` required): ``<name>.vtu`` ("static").
    * :class:`~jfvbeam.ModalResult` (``model``, ``mode`` index and ``reference`` required:
      the Params, StaticSolution or State the modes are about): ``<name>.pvd`` ("mode<k>")
      of ``n_phases`` files over one period, positions ``x0 + scale sin(2 pi t) u``
      (timestep ``t`` = fraction of the period; ``scale`` by :func:`mode_scale`); point data
      also ``mode_displacement``, ``mode_rotation`` (the unscaled shape).
    """
    meshio = _require("meshio")
    from .analyses.dynamic import Simulation
    from .analyses.modal import ModalResult
    from .results import StaticSolution

    os.makedirs(folder, exist_ok=True)
    if isinstance(obj, Simulation):
        model = obj.model
        blocks, nl, nv = _mesh_cells(model)
        name = name or "simulation"
        idx = _beam_index_fields(model)
        entries = []
        x0 = obj.position[0]
        steps = range(0, obj.time.shape[0], max(1, int(every)))
        width = max(6, len(str(obj.time.shape[0])))
        for k in steps:
            R = obj.rotation[k]
            pd = _point_fields(R, displacement=obj.position[k] - x0, velocity=obj.velocity[k],
                               angular_velocity=obj.angular_velocity[k])
            cd = _cell_fields(model, nl, nv, dict(idx, force=obj.section_force[k], moment=obj.section_moment[k],
                                                  force_local=obj.section_force_local[k],
                                                  moment_local=obj.section_moment_local[k]))
            f = f"{name}_{k:0{width}d}.vtu"
            _write_vtu(meshio, os.path.join(folder, f), obj.position[k], blocks, pd, cd)
            entries.append((float(obj.time[k]), f))
        path = os.path.join(folder, name + ".pvd")
        _write_pvd(path, entries)
        return path
    if model is None:
        raise ValueError(f"to_vtk of a {type(obj).__name__} needs model= (the beam connectivity)")
    blocks, nl, nv = _mesh_cells(model)
    idx = _beam_index_fields(model)
    if isinstance(obj, StaticSolution):
        name = name or "static"
        pd = _point_fields(obj.rotation, displacement=obj.displacement)
        s = obj.sections
        fields = dict(idx)
        if s is not None:
            fields.update(force=s.force, moment=s.moment, force_local=s.force_local, moment_local=s.moment_local)
        path = os.path.join(folder, name + ".vtu")
        _write_vtu(meshio, path, obj.position, blocks, pd, _cell_fields(model, nl, nv, fields))
        return path
    if isinstance(obj, ModalResult):
        if mode is None or reference is None:
            raise ValueError("to_vtk of a ModalResult needs mode= (index) and reference= (Params, StaticSolution "
                             "or State the modes are about)")
        k = int(mode)
        shape = np.asarray(obj.shapes[k])
        x0, R0 = _configuration(reference)
        a = mode_scale(model, shape, scale)
        name = name or f"mode{k}"
        entries = []
        for j in range(int(n_phases)):
            t = j / int(n_phases)
            x, R = mode_configuration(x0, R0, shape, a * np.sin(2 * np.pi * t))
            pd = _point_fields(R, displacement=x - x0, mode_displacement=shape[:, :3], mode_rotation=shape[:, 3:])
            f = f"{name}_{j:03d}.vtu"
            _write_vtu(meshio, os.path.join(folder, f), x, blocks, pd, _cell_fields(model, nl, nv, idx))
            entries.append((t, f))
        path = os.path.join(folder, name + ".pvd")
        _write_pvd(path, entries)
        return path
    raise TypeError(f"cannot export a {type(obj).__name__} to VTK: expected a Simulation, StaticSolution or "
                    f"ModalResult")
