"""jfvbeam.export: MBDyn-named datasets, NetCDF / CSV / numpy round trips, ParaView files.

Models (small, one compilation each): a two-element flexible pendulum on a revolute hinge
carrying a tip mass and, through a spherical hinge, a second body on a node in no beam
(20 steps of 1 ms: nodes, beams, two joints, a vertex cell); a clamped two-element
cantilever under a tip force (static solution and modes).
"""

from __future__ import annotations

import csv
import json
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import jfvbeam as jf
from jfvbeam import export
from jfvbeam.rotations import rotation_from_rotvec

SEC = jf.Section.from_constants(1e7, 1e7, 1e7, 1e3, 1e3, 1e3,
                                mass=jf.MassProperties(1.0, inertia=np.diag([1e-4, 5e-5, 5e-5])))
HINGE_FRAME = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # joint axes (hinge: e2 = y), != node axes


@pytest.fixture(scope="module")
def pendulum():
    b = jf.ModelBuilder()
    ids = b.add_beam_line("arm", (0, 0, 0), (1, 0, 0), 2, SEC)
    b.add_node("bob", (1.2, 0, 0))
    b.add_joint("pivot", ids[0], None, frame=HINGE_FRAME, rotation_lock=(True, False, True))
    b.add_spherical_hinge("link", ids[-1], "bob")
    b.add_body(ids[-1], 0.5)
    b.add_body("bob", 0.2, inertia=np.diag([1e-3, 1e-3, 1e-3]))
    b.set_gravity((0, 0, -9.81))
    model, params = b.build()
    sim = jf.simulate(model, params, 0.02, 1e-3)
    assert np.abs(sim.position[-1] - sim.position[0]).max() > 1e-4  # it swings: the histories are not constant
    return model, params, sim


@pytest.fixture(scope="module")
def cantilever():
    b = jf.ModelBuilder()
    ids = b.add_beam_line("c", (0, 0, 0), (1, 0, 0), 2, SEC)
    b.add_clamp(ids[0])
    b.add_force(ids[-1], force=(0, 0, 50.0))
    model, params = b.build()
    return model, params, jf.solve_static(model, params), jf.solve_modes(model, params, n_modes=4)


def test_labels():
    assert export.label(("blade", 3)) == "blade_3"
    assert export.label(("b", "beam", 0)) == "b_beam_0"
    assert export.label("a.b/c d") == "a_b_c_d"  # no separators inside a label
    assert export.labels([("a", "b"), "a_b", "a_b"]) == ["a_b", "a_b__2", "a_b__3"]


def test_dataset_names_units_and_values(pendulum):
    model, params, sim = pendulum
    ds = export.to_xarray(sim, params=params)
    nl = export.labels(model.node_ids)
    assert json.loads(ds.attrs["node_labels"]) == {lab: repr(n) for lab, n in zip(nl, model.node_ids)}
    assert ds.attrs["jfvbeam_version"] == jf.__version__ and ds.attrs["source"] == "Simulation"
    np.testing.assert_array_equal(ds["time"].values, sim.time)
    for i, lab in enumerate(nl):
        p = f"node.struct.{lab}."
        for q, dims, unit in (("X", ("time", "component"), "m"), ("R", ("time", "component", "axis"), "1"),
                              ("Phi", ("time", "component"), "rad"), ("E", ("time", "component"), "deg"),
                              ("V", ("time", "component"), "m/s"), ("Omega", ("time", "component"), "rad/s")):
            assert ds[p + q].dims == dims and ds[p + q].attrs["units"] == unit
        np.testing.assert_array_equal(ds[p + "X"].values, sim.position[:, i])
        np.testing.assert_array_equal(ds[p + "R"].values, sim.rotation[:, i])
        np.testing.assert_array_equal(ds[p + "V"].values, sim.velocity[:, i])
        np.testing.assert_array_equal(ds[p + "Omega"].values, sim.angular_velocity[:, i])
        np.testing.assert_allclose(np.asarray(rotation_from_rotvec(ds[p + "Phi"].values)), sim.rotation[:, i],
                                   atol=1e-13)
        np.testing.assert_allclose(ds[p + "E"].values, np.rad2deg(sim.node_euler123(model.node_ids[i])),
                                   rtol=0, atol=1e-12)
    for e, lab in enumerate(export.labels(model.beam_ids)):
        p = f"elem.beam.{lab}."
        assert ds[p + "F"].dims == ("time", "point", "local_component")
        assert ds[p + "F"].attrs["frame"].startswith("section frame")
        assert ds[p + "M_global"].attrs["frame"] == "global"
        np.testing.assert_array_equal(ds[p + "F"].values, sim.section_force_local[:, e])
        np.testing.assert_array_equal(ds[p + "M"].sel(point="II").values, sim.section_moment_local[:, e, 1])
        np.testing.assert_array_equal(ds[p + "F_global"].values, sim.section_force[:, e])
        np.testing.assert_array_equal(ds[p + "M_global"].values, sim.section_moment[:, e])
        assert ds[p + "F"].attrs["nodes"] == " ".join(nl[k] for k in model.beam_nodes[e])
    F = ds["elem.joint.pivot.F"].values
    np.testing.assert_array_equal(F, sim.reaction("pivot")[:, :3])
    np.testing.assert_array_equal(ds["elem.joint.link.M"].values, sim.reaction("link")[:, 3:])
    # local reactions in the joint frame R_a Q_a (Q_a = R_a0^T frame)
    axes = np.einsum("tij,jk->tik", sim.rotation[:, model.node(("arm", 0))], HINGE_FRAME)
    np.testing.assert_allclose(ds["elem.joint.pivot.f"].values, np.einsum("tji,tj->ti", axes, F), atol=1e-12)
    assert ds["elem.joint.pivot.f"].attrs["frame"].startswith("joint frame")
    assert export.to_xarray(sim)["elem.joint.pivot.f"].attrs["frame"].startswith("node a frame")
    np.testing.assert_array_equal(ds["energy.total"].values, sim.total_energy)
    np.testing.assert_array_equal(ds["run.iterations"].values, sim.iterations)
    assert set(export.to_numpy(sim)) == set(ds.variables)


def test_netcdf_round_trip(pendulum, tmp_path):
    import xarray as xr

    model, params, sim = pendulum
    path = export.to_netcdf(sim, tmp_path / "pendulum.nc", params=params)
    ref = export.to_numpy(sim, params=params)
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        for name, a in ref.items():
            b = ds[name].values
            assert b.shape == a.shape and b.dtype == a.dtype, name
            np.testing.assert_array_equal(b, a, err_msg=name)  # bit for bit
        tip = export.label(("arm", 4))
        np.testing.assert_array_equal(ds[f"node.struct.{tip}.X"].values, sim.position[:, model.node(("arm", 4))])
        assert ds["elem.beam.arm_beam_1.M"].attrs["units"] == "N m"
        assert json.loads(ds.attrs["joint_labels"]) == {"pivot": "'pivot'", "link": "'link'"}


def test_csv_round_trip(pendulum, tmp_path):
    model, params, sim = pendulum
    paths = export.to_csv(sim, tmp_path / "csv")
    assert sorted(os.path.basename(p) for p in paths) == ["beams.csv", "global.csv", "joints.csv", "metadata.json",
                                                           "nodes.csv"]
    ref = export.to_numpy(sim)
    back = export.read_csv(tmp_path / "csv")
    assert set(back) == set(ref)
    for name, a in ref.items():
        if a.dtype.kind == "f":
            np.testing.assert_allclose(back[name], a, rtol=1e-15, atol=0, err_msg=name)
        else:
            np.testing.assert_array_equal(back[name], a, err_msg=name)
    # the files themselves, read without jfvbeam
    with open(tmp_path / "csv" / "nodes.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    head, data = rows[0], np.array(rows[1:], dtype=float)
    assert head[0] == "time" and data.shape[0] == sim.time.size
    i = model.node(("arm", 4))
    np.testing.assert_allclose(data[:, 0], sim.time, rtol=1e-15)
    np.testing.assert_allclose(data[:, head.index("node.struct.arm_4.X[z]")], sim.position[:, i, 2], rtol=1e-15)
    np.testing.assert_allclose(data[:, head.index("node.struct.arm_4.R[x,e2]")], sim.rotation[:, i, 0, 1],
                               rtol=1e-15)
    with open(tmp_path / "csv" / "beams.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    col = rows[0].index("elem.beam.arm_beam_0.F[II,3]")
    np.testing.assert_allclose([float(r[col]) for r in rows[1:]], sim.section_force_local[:, 0, 1, 2], rtol=1e-15)
    meta = json.load(open(tmp_path / "csv" / "metadata.json"))
    assert meta["variables"]["node.struct.arm_4.Omega"]["attrs"]["units"] == "rad/s"


def _pvd(path):
    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def _lines(mesh):
    return next(c.data for c in mesh.cells if c.type == "line"), [c.type for c in mesh.cells].index("line")


def test_vtk_time_series(pendulum, tmp_path):
    import meshio

    model, params, sim = pendulum
    pvd = export.to_vtk(sim, tmp_path / "vtk", every=4)
    entries = _pvd(pvd)
    steps = np.arange(0, sim.time.size, 4)
    np.testing.assert_array_equal([t for t, _ in entries], sim.time[steps])
    E = model.n_beams
    for k, (_, f) in zip(steps, entries):
        m = meshio.read(os.path.join(os.path.dirname(pvd), f))
        np.testing.assert_array_equal(m.points, sim.position[k])
        R = np.stack([m.point_data[a] for a in ("e1", "e2", "e3")], -1)  # columns = node axes
        np.testing.assert_allclose(np.einsum("nki,nkj->nij", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
        np.testing.assert_array_equal(R, sim.rotation[k])
        np.testing.assert_array_equal(m.point_data["velocity"], sim.velocity[k])
        np.testing.assert_array_equal(m.point_data["displacement"], sim.position[k] - sim.position[0])
        conn, b = _lines(m)
        c = model.beam_nodes
        np.testing.assert_array_equal(conn.reshape(E, 2, 2), np.stack([c[:, [0, 1]], c[:, [1, 2]]], 1))
        for field, ref in (("force_local", sim.section_force_local), ("moment_local", sim.section_moment_local),
                           ("force", sim.section_force), ("moment", sim.section_moment)):
            np.testing.assert_array_equal(m.cell_data[field][b].reshape(E, 2, 3), ref[k])
        vert = [c.type for c in m.cells].index("vertex")
        assert m.cells[vert].data.ravel().tolist() == [model.node("bob")]
        assert np.all(np.isnan(m.cell_data["force"][vert]))


def test_static_exports(cantilever, tmp_path):
    import meshio

    model, params, st, _ = cantilever
    ds = export.to_xarray(st, model=model)
    assert ds.attrs["source"] == "StaticSolution" and "time" not in ds.dims
    np.testing.assert_array_equal(ds["node.struct.c_4.X"].values, st.node_position(("c", 4)))
    np.testing.assert_array_equal(ds["node.struct.c_4.U"].values, st.node_displacement(("c", 4)))
    np.testing.assert_array_equal(ds["elem.beam.c_beam_1.F"].values, st.sections.force_local[1])
    np.testing.assert_array_equal(ds["elem.beam.c_beam_0.k"].values, st.sections.strain[0, :, 3:])
    np.testing.assert_array_equal(ds["elem.joint.clamp_c_0.F"].values, st.reactions[("c", 0)][:3])
    assert "elem.beam.0.F" in export.to_xarray(st)  # without the model: beams by index
    back = export.read_csv(os.path.dirname(export.to_csv(st, tmp_path / "csv", model=model)[0]))
    np.testing.assert_array_equal(back["elem.joint.clamp_c_0.M"], st.reactions[("c", 0)][3:])
    with pytest.raises(ValueError, match="model="):
        export.to_vtk(st, tmp_path)
    path = export.to_vtk(st, tmp_path / "vtk", model=model)
    m = meshio.read(path)
    np.testing.assert_array_equal(m.points, st.position)
    conn, b = _lines(m)
    np.testing.assert_array_equal(m.cell_data["moment_local"][b].reshape(-1, 2, 3), st.sections.moment_local)
    np.testing.assert_array_equal(m.cell_data["arclength"][b].reshape(-1, 2), model.beam_arclength)
    np.testing.assert_array_equal(m.point_data["displacement"], st.displacement)


def test_modal_exports(cantilever, tmp_path):
    import meshio

    model, params, _, modes = cantilever
    ds = export.to_xarray(modes)
    np.testing.assert_array_equal(ds["mode.frequency"].values, modes.frequencies)
    np.testing.assert_array_equal(ds["node.struct.c_4.X"].values, modes.shapes[:, 4, :3])
    k = 2
    pvd = export.to_vtk(modes, tmp_path / "modes", model=model, mode=k, reference=params, n_phases=8)
    entries = _pvd(pvd)
    assert [t for t, _ in entries] == [j / 8 for j in range(8)]
    x0 = np.asarray(params.nodes.position)
    u = modes.shapes[k, :, :3]
    a = export.mode_scale(model, modes.shapes[k])
    assert np.isclose(a * np.linalg.norm(u, axis=1).max(), 0.1 * model.length_scale)  # 10 % of the extent
    for t, f in entries:
        m = meshio.read(os.path.join(os.path.dirname(pvd), f))
        np.testing.assert_allclose(m.points, x0 + a * np.sin(2 * np.pi * t) * u, rtol=0, atol=1e-15)
        R = np.stack([m.point_data[q] for q in ("e1", "e2", "e3")], -1)
        np.testing.assert_allclose(np.einsum("nki,nkj->nij", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
        np.testing.assert_array_equal(m.point_data["mode_displacement"], u)
    with pytest.raises(ValueError, match="reference="):
        export.to_vtk(modes, tmp_path, model=model, mode=0)


def test_errors(pendulum, tmp_path, monkeypatch):
    model, params, sim = pendulum
    with pytest.raises(TypeError, match="Simulation, StaticSolution or ModalResult"):
        export.to_numpy(params)
    monkeypatch.setitem(sys.modules, "meshio", None)  # as if not installed
    with pytest.raises(ImportError, match=r'pip install "jfvbeam\[io\]"'):
        export.to_vtk(sim, tmp_path)
    monkeypatch.setitem(sys.modules, "xarray", None)
    with pytest.raises(ImportError, match=r"jfvbeam\[io\]"):
        export.to_xarray(sim)
    export.to_csv(sim, tmp_path / "csv")  # no optional dependency
