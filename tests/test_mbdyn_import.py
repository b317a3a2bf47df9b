"""MBDyn input import (jfvbeam.mbdyn): the MBDyn decks of tests/data reproduce MBDyn's own
results, hand-written decks give the same model as ModelBuilder, unsupported statements are
refused with their line number.

Golden decks (tests/data/README.md): the static Timoshenko cantilevers, the P5 dynamic
cantilever, the P6 flexible pendulum and the P5 eigenanalysis.  Their tolerances are those
of the hand-built tests of the same problems (tests/test_cantilever.py,
tests/test_dynamics_mbdyn.py, tests/test_modal.py); the dynamic ones follow from MBDyn's
absolute residual tolerance, read here from the deck itself.
"""

from __future__ import annotations

import csv
import os
import re

import jax
import numpy as np
import pytest

import jfvbeam as jf
from jfvbeam import mbdyn, timefunctions as tfn
from jfvbeam.analyses.dynamic import node_bodies
from test_dynamics_integrators import ms_coefficients

DATA = os.path.join(os.path.dirname(__file__), "data")
HAND = os.path.join(DATA, "mbdyn_import")


def deck(name):
    return os.path.join(DATA, name + ".mbd")


def golden(name):
    with open(os.path.join(DATA, name)) as f:
        header = f.readline().strip().split(",")
    d = np.loadtxt(os.path.join(DATA, name), delimiter=",", skiprows=1)
    return {k: d[:, i] for i, k in enumerate(header)}


def theta_y(R):
    return np.arctan2(R[..., 0, 2], R[..., 0, 0])


def wrap(a):
    return np.angle(np.exp(1j * a))


def Rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def Rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


# ----------------------------------------------------------------------------------------
# golden MBDyn decks
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("N", [1, 4])
def test_static_deck_matches_mbdyn(N):
    """static_timo_N{1,4}.mbd (model: static, dead tip load 1 N by a ramp reaching 1 at the
    final time): tip deflection, rotation and axial displacement against MBDyn's values."""
    m = mbdyn.load(deck(f"static_timo_N{N}"))
    assert m.problem == "static" and m.n_steps == 1 and m.max_iterations == 50
    assert m.tolerance == (0.0, 1e-10)
    tip = 2 * N + 1
    np.testing.assert_allclose(np.asarray(m.params.loads.dead), [[0, 0, 1.0, 0, 0, 0]])
    sol = m.run()
    row = {int(r["N_elem"]): r for r in csv.DictReader(open(os.path.join(DATA, "static_timoshenko_tipload.csv")))}[N]
    w, th = sol.node_displacement(tip)[2], -sol.node_rotation_vector(tip)[1]
    u = sol.node_displacement(tip)[0]
    w_mb, th_mb, u_mb = (float(row[k]) for k in ("w_tip_mbdyn", "theta_tip_mbdyn", "u_tip_mbdyn"))
    w_ex, th_ex = float(row["w_reissner_exact"]), float(row["theta_reissner_exact"])
    print(f"\nstatic N={N}: w {w:.15e} (MBDyn {w_mb:.15e}, rel {w / w_mb - 1:+.2e}; vs exact {w / w_ex - 1:+.2e}, "
          f"MBDyn vs exact {w_mb / w_ex - 1:+.2e}); theta rel {th / th_mb - 1:+.2e}; u rel {u / u_mb - 1:+.2e}")
    # MBDyn's deflection is 2e-10 off the exact nonlinear value (its solution tolerance);
    # jfvbeam's is within 1e-10 of it (the hand-built test's bound), so within 5e-10 of MBDyn
    assert abs(w / w_ex - 1) < 1e-10
    assert abs(w / w_mb - 1) < abs(w_mb / w_ex - 1) + 1e-10
    assert abs(th / th_mb - 1) < 1e-12  # the rotation agrees to round-off (MBDyn prints 16 digits)
    assert abs(u / u_mb - 1) < 1e-6  # MBDyn's u column has 7 significant digits


def test_eigen_deck_matches_mbdyn():
    m = mbdyn.load(deck("eig_cantilever_N4"))
    assert m.problem == "eigenanalysis" and m.eigen == {"lower": 1.0, "upper": 2000.0}
    r = m.run(n_modes=16)
    assert np.all((r.frequencies >= 1.0) & (r.frequencies <= 2000.0))
    d = np.genfromtxt(os.path.join(DATA, "eig_cantilever_frequencies.csv"), delimiter=",", names=True)
    ref = d["freq_Hz_mbdyn_eig"][d["N_elem"] == 4]
    bend = r.frequencies[[lb.startswith("bending") for lb in r.labels]]
    ours = bend[::2][:4]
    print(f"\neigenanalysis N=4: jfvbeam {ours} MBDyn {ref}: rel {ours / ref - 1}")
    np.testing.assert_allclose(ours, ref, rtol=6e-6)  # MBDyn prints 6 digits (test_modal's bound)
    np.testing.assert_allclose(bend[1::2][:4], ours, rtol=1e-9)  # isotropic section: pairs


@pytest.mark.parametrize("name", ["dyn_cantilever_N4", "dyn_cantilever_N16", "pendulum_N4", "pendulum_N16"])
def test_golden_bodies_are_the_lumped_beam_inertia(name):
    """The decks' bodies are MBDyn's manual recipe for lumped beam inertia: the same as
    jfvbeam's lumped inertia of a section with m = 1, J = diag(1e-4, 5e-5, 5e-5), so the
    imported model is the hand-built one of tests/test_dynamics_mbdyn.py."""
    m = mbdyn.load(deck(name))
    N = m.model.n_beams
    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(1, 1, 1, 1, 1, 1, mass=jf.MassProperties(1.0, (0, 0), np.diag([1e-4, 5e-5, 5e-5])))
    b.add_beam_line("b", (0, 0, 0), (1, 0, 0), N, sec)
    b.add_clamp(("b", 0))
    model, params = b.build(beam_inertia="lumped")
    _, ref = node_bodies(model, params)
    nodes, got = node_bodies(m.model, m.params)
    lines = [i for i, nid in enumerate(m.model.node_ids) if nid != 1000]  # the pendulum's ground node
    assert list(nodes) == (lines if name.startswith("pendulum") else lines[1:])
    sel = slice(None) if name.startswith("pendulum") else slice(1, None)
    for f in ("mass", "S", "J"):
        a, r = np.asarray(getattr(got, f)), np.asarray(getattr(ref, f))[sel]
        np.testing.assert_allclose(a, r, rtol=0, atol=1e-12 * np.abs(r).max())
    np.testing.assert_allclose(np.asarray(m.params.nodes.position)[lines], np.asarray(params.nodes.position),
                               rtol=0, atol=1e-15)


def _p5_check(name):
    m = mbdyn.load(deck(name))
    assert (m.problem, m.method, m.rho_inf, m.time_step, m.final_time) == ("dynamic", "ms", 0.6, 1e-3, 1.0)
    ref = golden(f"{name}_tip.csv")
    tip = max(m.nodes)
    sim = m.run()
    assert sim.status == jf.Status.SUCCESS
    np.testing.assert_allclose(sim.time, ref["t"], rtol=0, atol=1e-12)
    x, R = sim.node(tip)
    # as tests/test_dynamics_mbdyn.py: MBDyn's residual tolerance (from the deck) over the
    # dynamic stiffness of the first bending mode, accumulated like a random walk
    b0 = ms_coefficients(m.rho_inf)[2]
    delta = m.tolerance[0] * (b0 * m.time_step) ** 2 / 0.25
    tol_z = np.sqrt(len(ref["t"]) - 1) * delta
    tol_ry = tol_z * np.max(np.abs(ref["ry_tip"])) / np.max(np.abs(ref["z_tip"]))
    tol_x = 1e-10
    ez = np.max(np.abs(x[:, 2] - ref["z_tip"]))
    ex = np.max(np.abs(x[:, 0] - ref["x_tip"]))
    er = np.max(np.abs(theta_y(R) - ref["ry_tip"]))
    print(f"\n{name}: max |dz| {ez:.3e} m (tol {tol_z:.2e}), |dx| {ex:.3e} m (tol {tol_x:.1e}), "
          f"|d theta_y| {er:.3e} rad (tol {tol_ry:.2e}); Newton iterations/step {sim.iterations[1:].mean():.2f}")
    assert ez < tol_z and ex < tol_x and er < tol_ry
    assert np.max(np.abs(x[:, 1])) < 1e-12


def test_dyn_cantilever_N4_matches_mbdyn():
    _p5_check("dyn_cantilever_N4")


@pytest.mark.slow
def test_dyn_cantilever_N16_matches_mbdyn():
    _p5_check("dyn_cantilever_N16")


@pytest.mark.slow
@pytest.mark.parametrize("N", [4, 16])
def test_pendulum_deck_matches_mbdyn(N):
    m = mbdyn.load(deck(f"pendulum_N{N}"))
    assert m.problem == "dynamic" and m.final_time == 2.0 and m.model.has_gravity
    # the hinge to the clamped ground node 1000 became a grounded hinge about global y
    (kind, nodes, ids), = m.model.joint_groups
    assert kind.grounded and kind.rot == "axis" and ids == (("joint", 1),) and m.model.node_ids[nodes[0, 0]] == 1
    np.testing.assert_allclose(np.asarray(m.params.joints[0].Q_b)[0][:, 2], [0, 1, 0], atol=1e-15)
    ref = golden(f"pendulum_N{N}_tip.csv")
    sim = m.run(save_every=2)  # the golden file has every second step
    assert sim.status == jf.Status.SUCCESS
    np.testing.assert_allclose(sim.time, ref["t"], rtol=0, atol=1e-12)
    tip, mid = 2 * N + 1, N + 1
    xt, Rt = sim.node(tip)
    xm, _ = sim.node(mid)
    b0 = ms_coefficients(m.rho_inf)[2]
    m_eff = 1.0 / 3.0 + 5e-5
    tol = round((m.final_time - m.initial_time) / m.time_step) * m.tolerance[0] * (b0 * m.time_step) ** 2 / m_eff
    errs = {"x_tip": np.max(np.abs(xt[:, 0] - ref["x_tip"])), "z_tip": np.max(np.abs(xt[:, 2] - ref["z_tip"])),
            "x_mid": np.max(np.abs(xm[:, 0] - ref["x_mid"])), "z_mid": np.max(np.abs(xm[:, 2] - ref["z_mid"])),
            "theta_y": np.max(np.abs(wrap(theta_y(Rt) - ref["ry_tip"])))}
    print(f"\npendulum N={N}: " + ", ".join(f"{k} {v:.3e}" for k, v in errs.items()) + f"; tolerance {tol:.2e}")
    for v in errs.values():
        assert v < tol
    assert sim.violation.max() < 1e-10


# ----------------------------------------------------------------------------------------
# hand-written decks against ModelBuilder
# ----------------------------------------------------------------------------------------
def assert_same_model(a, b):
    (ma, pa), (mb_, pb) = a, b
    for f in ("node_ids", "beam_ids", "load_ids", "beam_inertia", "has_damping", "has_gravity"):
        assert getattr(ma, f) == getattr(mb_, f), f
    for f in ("beam_nodes", "clamped_nodes", "dead_nodes", "follower_nodes", "body_nodes"):
        np.testing.assert_array_equal(getattr(ma, f), getattr(mb_, f), err_msg=f)
    assert len(ma.joint_groups) == len(mb_.joint_groups)
    for (ka, na, ia), (kb, nb, ib) in zip(ma.joint_groups, mb_.joint_groups):
        assert ka == kb and ia == ib
        np.testing.assert_array_equal(na, nb)
    assert [(c, k, r.tolist()) for c, k, r in ma.load_time_groups] == \
        [(c, k, r.tolist()) for c, k, r in mb_.load_time_groups]
    la, ta = jax.tree_util.tree_flatten(pa)
    lb, tb = jax.tree_util.tree_flatten(pb)
    assert ta == tb
    for x, y in zip(la, lb):
        x, y = np.asarray(x), np.asarray(y)
        assert x.shape == y.shape
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12 * max(1.0, np.abs(y).max(initial=0.0)))


def test_frames_viscoelastic_deck():
    m = mbdyn.load(os.path.join(HAND, "frames_viscoelastic.mbd"))
    v = m.variables
    EA, EI, GJ = 1e7, 2.5e3, 2e3
    GA = EA / 2.6 * 5 / 6
    assert v["EA"] == EA and v["h"] == 0.5 and v["HALF"] == 1 and isinstance(v["HALF"], int) and v["N"] == 2
    np.testing.assert_allclose([v["GA"], v["ALPHA"], v["OMEGA"]], [GA, np.pi / 6, 0.5], rtol=1e-15)
    assert (m.initial_time, m.final_time, m.time_step, m.method, m.rho_inf, m.max_iterations) == \
        (0.5, 1.5, 1e-3, "ms", 0.8, 15)
    assert m.tolerance == (1e-6, 0.0) and m.problem == "dynamic"
    assert m.loads == {1: (("force", 1),), 2: (("couple", 2),)} and m.joints == {1: 1}

    a = np.pi / 6
    x0, R1, w = np.array([1.0, 2.0, 3.0]), Rz(a), np.array([0, 0, 0.5])
    R2 = R1 @ Rx(a)  # reference 2: frame 1 twisted about its x axis
    b = jf.ModelBuilder()
    for k in range(5):
        x = x0 + R1 @ [0.5 * k, 0, 0]
        b.add_node(k + 1, x, R2 if k == 2 else R1, np.cross(w, x - x0), w)
    b.add_clamp(1)
    D1 = np.diag([EA, GA, GA, GJ, EI, EI])
    D2 = D1.copy()
    D2[4, 5] = D2[5, 4] = 50.0
    f3 = [0, 0.01, 0]
    b.add_beam(("beam", 1), (1, 2, 3), jf.Section(D1, damping=1e-3), offsets=[[0, 0, 0], [0, 0, 0], f3],
               orientation=R1)
    b.add_beam(("beam", 2), (3, 4, 5), jf.Section(D2, damping=1e-3 * D1), offsets=[f3, [0, 0, 0], [0, 0, 0]],
               orientation=R1)
    # follower force with an arm: the arm's moment is a follower couple; times shifted by t0
    b.add_force(5, force=(0, 0, -1.0), couple=np.cross([0, 0.1, 0], [0, 0, -1.0]), follower=True,
                load_id=("force", 1), time_function=tfn.ramp(0.0, 0.5, 0.0, 1.0))
    b.add_force(5, couple=(1.0, 0, 0), load_id=("couple", 2), time_function=tfn.cosine(0.0, 1.0, 0.0, 1.0))
    assert_same_model((m.model, m.params), b.build())
    assert m.model.has_damping


def test_hinges_bodies_gravity_deck():
    m = mbdyn.load(os.path.join(HAND, "hinges_bodies_gravity.mbd"))
    assert m.rho_inf == 0.6 and m.method == "ms" and m.max_iterations == 25
    assert m.bodies == {1: 4, 2: 5, 3: 1}
    assert m.joints == {10: 100, 11: ("joint", 11), 12: ("joint", 12), 13: ("joint", 13)}
    b = jf.ModelBuilder()
    b.add_node(100, (0, 0, 0))
    b.add_node(1, (0, 0, 0))
    b.add_node(2, (0.5, 0, 0))
    b.add_node(3, (1.0, 0, 0))
    b.add_node(4, (1.0, 0, 0), Rx(0.1))
    R5 = Rz(np.pi / 4)
    b.add_node(5, (1.5, 0, 0), R5)
    b.add_clamp(100)
    b.add_beam(("beam", 1), (1, 2, 3), jf.Section(np.diag([1e7, 1e7, 1e7, 1e3, 1e3, 1e3])), orientation=np.eye(3))
    J1 = np.array([[0.1, 0.01, 0], [0.01, 0.2, 0], [0, 0, 0.25]])
    b.add_body(4, 2.5, (0.1, 0, 0), J1)
    Rh = R5.T @ Rz(np.pi / 3)  # inertia axes given globally, turned 60 deg about z
    b.add_body(5, 1.5, R5.T @ np.array([0.1, 0.1, 0]), Rh @ np.diag([0.01, 0.02, 0.03]) @ Rh.T)
    b.add_body(1, 0.5, (0, 0, 0), np.eye(3))
    b.set_gravity((0, 0, -9.81))
    # hinge axis (joint axis 3) along global y, joint axis 1 along x
    b.add_joint(("joint", 11), 1, None, position=(0, 0, 0), frame=np.column_stack([[1, 0, 0], [0, 0, -1], [0, 1, 0]]),
                rotation_lock=(True, True, False))
    b.add_spherical_hinge(("joint", 12), 4, 3, position=(1, 0, 0))
    # MBDyn imposes node 2 (5) relative to node 1 (4); jfvbeam turns side a relative to side b
    b.add_joint(("joint", 13), 5, 4, position=(1.25, 0, 0), frame=np.eye(3), drive=tfn.ramp(0.0, 0.01, 0.0, 0.005),
                drive_axis=2)
    assert_same_model((m.model, m.params), b.build())

    sim = m.run()  # 5 steps of 1 ms
    assert sim.status == jf.Status.SUCCESS and len(sim.time) == 6
    assert sim.violation.max() < 1e-10
    # the total joint turns node 5 relative to node 4 by 0.5 rad/s x t about the joint z axis
    R4, R5t = sim.rotation[:, m.model.node(4)], sim.rotation[:, m.model.node(5)]
    F4 = np.einsum("tij,jk->tik", R4, R4[0].T)  # joint frame (initially I) carried by node 4
    F5 = np.einsum("tij,jk->tik", R5t, R5t[0].T)
    rel = np.einsum("tji,tjk->tik", F4, F5)
    ang = np.arctan2(rel[:, 1, 0], rel[:, 0, 0])
    np.testing.assert_allclose(ang, 0.5 * sim.time, rtol=0, atol=1e-9)


def test_load_text_and_path_agree():
    path = os.path.join(HAND, "hinges_bodies_gravity.mbd")
    a = mbdyn.load(path)
    b = mbdyn.load(open(path).read())
    assert b.source == "<text>" and a.source == path
    assert_same_model((a.model, a.params), (b.model, b.params))


# ----------------------------------------------------------------------------------------
# expressions
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("expr, value", [
    ("1 + 2 * 3", 7), ("(1 + 2) * 3", 9), ("2 ^ 3 ^ 2", 512), ("-2 ^ 2", -4), ("2 * -3", -6),
    ("7 / 2", 3), ("-7 / 2", -3), ("7. / 2", 3.5), ("1e-3 * 2", 2e-3), (".5 + 1.", 1.5),
    ("sqrt(16) + cos(0) + exp(0) + sin(0)", 6.0), ("atan2(1, 1) * 4", np.pi), ("2 * pi", 2 * np.pi),
    ("x ^ 2 / y", 4.5), ("abs(-3) + tanh(0)", 3.0),
])
def test_expressions(expr, value):
    v = mbdyn.evaluate_expression(expr, {"x": (3.0, False), "y": (2, True)})
    assert v == pytest.approx(value, rel=1e-15, abs=0)
    assert type(v) is type(value) or isinstance(value, float)


@pytest.mark.parametrize("expr", ["2 *", "foo + 1", "__import__('os')", "(1 + 2", "1 / 0", "sqrt(1, 2)",
                                  "open('x')", "x.y", "1 + [2]"])
def test_bad_expressions(expr):
    with pytest.raises(ValueError):
        mbdyn.evaluate_expression(expr, {})


# ----------------------------------------------------------------------------------------
# refused statements name their line
# ----------------------------------------------------------------------------------------
BASE = """# minimal deck
begin: data;
	problem: initial value;
end: data;
begin: initial value;
	initial time: 0.;
	final time: 1.;
	time step: 1e-2;
{problem}
end: initial value;
begin: control data;
{control}
end: control data;
begin: nodes;
	structural: 1, static, 0., 0., 0., eye, null, null;
	structural: 2, static, 0.5, 0., 0., eye, null, null;
	structural: 3, static, 1., 0., 0., eye, null, null;
{nodes}
end: nodes;
begin: elements;
	joint: 1, clamp, 1, node, node;
	beam3: 1,
		1, null, 2, null, 3, null,
		eye,
		{law},
		same, same;
{elements}
end: elements;
"""
LAW = "linear elastic generic, diag, 1e7, 1e7, 1e7, 1e3, 1e3, 1e3"


def make(problem="", control="", nodes="", law=LAW, elements=""):
    return BASE.format(problem=problem, control=control, nodes=nodes, law=law, elements=elements)


def test_base_deck_imports():
    m = mbdyn.load(make(elements="\tforce: 1, absolute, 3, position, null, 0., 0., 1., const, 2.;"))
    np.testing.assert_allclose(np.asarray(m.params.loads.dead), [[0, 0, 2.0, 0, 0, 0]])
    assert m.problem == "dynamic" and m.rho_inf == 0.6  # MBDyn's default method: ms, 0.6


REFUSED = [
    dict(elements="\taerodynamic beam3: 2, 1, null, 2, null, 3, null;",
         marker="aerodynamic beam3", match="element type 'aerodynamic beam3' is not supported by jfvbeam"),
    dict(law="linear elastic isotropic, 1e9, 0.3", marker="linear elastic isotropic",
         match="constitutive law 'linear elastic isotropic' is not supported by jfvbeam"),
    dict(elements='\tforce: 1, absolute, 3, position, null, 0., 0., 1., string, "sin(Time)";', marker="string",
         match="drive 'string' is not supported by jfvbeam"),
    dict(elements="\tjoint: 2, prismatic, 2, 3;", marker="prismatic",
         match="joint type 'prismatic' is not supported by jfvbeam"),
    dict(problem="\tmethod: hope, .6;", marker="hope", match="integration method 'hope' is not supported"),
    dict(nodes="\tstructural: 4, modal, 2., 0., 0., eye, null, null;", marker="modal",
         match="node type 'modal' is not supported by jfvbeam"),
    dict(nodes="\telectric: 5, 0.;", marker="electric", match="node type 'electric' is not supported"),
    dict(control="\tfoo bar: 3;", marker="foo bar", match="control data statement 'foo bar' is not supported"),
    dict(problem="\tfancy option: yes;", marker="fancy option", match="problem statement 'fancy option'"),
    dict(elements="\tforce: 1, absolute, 3, position, null, 0., 0., 2 * foo, const, 1.;", marker="foo",
         match="unknown variable 'foo'"),
    dict(problem='set: real x = __import__("os").system("true");', marker="__import__",
         match="unexpected character"),
    dict(elements="\tforce: 1, absolute, 3, position, 0., 0.1, 0., 0., 0., 1., const, 1.;", marker="0.1",
         match="non-null arm"),
    dict(control="\tstructural nodes: 4;", marker="structural nodes",
         match="control data declares 4 structural nodes, the deck defines 3"),
    dict(problem="\teigenanalysis: 0.5, use lapack;", marker="eigenanalysis",
         match="only one analysis at the initial time"),
    dict(elements="\tgravity: uniform, 0., 0., -1., ramp, 1., 0., 1., 0.;", marker="gravity",
         match="time-varying gravity"),
    dict(elements="\tforce: 1, absolute, 3, position, null, 0., 0., 1., cosine, 0., 1., 1., 3, 0.;", marker="cosine",
         match="cosine drive"),
    dict(elements="\tjoint: 2, total joint, 2, 3, position constraint, active, active, active, "
                  "single, 1., 0., 0., const, 1., orientation constraint, inactive, inactive, inactive, null;",
         marker="total joint", match="imposed relative displacements are not supported"),
    dict(elements="\tbody: 1, 3, condense, 2, 1., null, eye, 1., null, eye;", marker="condense",
         match="'condense' bodies are not supported"),
    dict(elements="\tbeam3: 1, 1, null, 2, null, 3, null, eye, " + LAW + ", same, same;", marker="beam3: 1, 1",
         match="beam 1 already defined"),
    dict(nodes="\tstructural: 4, static, 2., 0., 0., matr, 1., 0., 0., 0., 2., 0., 0., 0., 1., null, null;",
         marker="matr", match="not a proper orthonormal rotation"),
    dict(problem="\ttime step: 0.3;", marker="0.3", match="does not divide the interval"),
    dict(problem="\tfinal time: forever;", marker="forever", match="'final time: forever' is not supported"),
    dict(elements="\tforce: 1, absolute, 7, position, null, 0., 0., 1., const, 1.;", marker="absolute, 7",
         match="structural node 7 is not defined"),
]


@pytest.mark.parametrize("case", REFUSED, ids=[c["match"][:40] for c in REFUSED])
def test_refused_statement_names_its_line(case):
    kw = {k: case[k] for k in ("problem", "control", "nodes", "law", "elements") if k in case}
    text = make(**kw)
    line = next(i + 1 for i, s in enumerate(text.splitlines()) if case["marker"] in s)
    with pytest.raises(jf.ModelError, match=rf"^line {line}: .*{re.escape(case['match'])}") as e:
        mbdyn.load(text)
    assert isinstance(e.value, mbdyn.MBDynImportError)
    print(f"\n{e.value}")


def test_builder_errors_get_the_line():
    """Errors found by ModelBuilder (here a non-symmetric 6x6 stiffness) carry the line of
    the statement."""
    law = ("linear elastic generic, matr, " + ", ".join(
        str(v) for v in (np.diag([1e7, 1e7, 1e7, 1e3, 1e3, 1e3]) + np.triu(np.ones((6, 6)), 1)).ravel()))
    text = make(law=law)
    line = next(i + 1 for i, s in enumerate(text.splitlines()) if s.strip().startswith("beam3:"))
    with pytest.raises(mbdyn.MBDynImportError, match=rf"^line {line}: .*not symmetric"):
        mbdyn.load(text)


def test_lexical_errors():
    with pytest.raises(mbdyn.MBDynImportError, match=r"^line 3: unterminated /\* comment"):
        mbdyn.load("begin: data;\n problem: initial value;\n/* open\n comment\n")
    with pytest.raises(mbdyn.MBDynImportError, match=r"^line 2: statement not terminated by ';'"):
        mbdyn.load("begin: data;\n problem: initial value\n")
    with pytest.raises(mbdyn.MBDynImportError, match=r"^line 1: 'set: real pi2 = 2 \* pii'.*unknown variable"):
        mbdyn.load("set: real pi2 = 2 * pii;\n")
    with pytest.raises(mbdyn.MBDynImportError, match=r"^line 2: .*'L' is a const variable"):
        mbdyn.load("set: const real L = 1.;\nset: L = 2.;\n")


def test_named_drives_laws_and_other_forms():
    """``drive caller`` / ``constitutive law`` definitions used by ``reference``, component
    and piecewise-linear drives, sine drives, ``ifndef``, rotation-vector and Euler 3-1-3
    orientations, a revolute rotation joint, a static problem folding the drives' final values."""
    text = make(
        problem="set: ifndef real K = 2.;\nset: ifndef real K = 3.;\n\tmax iterations: 7;",
        control="\tmodel: static;",
        nodes="\tstructural: 4, static, 1.25, 0., 0., vector, 0., 0., pi / 2, null, null;\n"
              "\tstructural: 5, static, 1.5, 0., 0., euler313, pi / 2, 0., 0., null, null;",
        law="reference, 7",
        elements="\tjoint: 2, revolute rotation, 3, 4;\n"
                 "\tbeam3: 2, 3, reference, global, 1., 0., 0., 4, null, 5, null, eye, reference, 7, same, same;\n"
                 "\tforce: 1, follower, 5, position, null, component, reference, 3, null, "
                 "piecewise linear, 3, 0., 0., 0.5, 2., 1., K;\n"
                 "\tcouple: 2, absolute, 3, 1., 1., 1., sine, 0., pi, 0.5, forever, 1.;",
    ).replace("begin: nodes;", "drive caller: 3, ramp, K, 0., forever, 0.;\n"
                                "constitutive law: 7, 6, linear elastic generic, diag, 1e7, 1e7, 1e7, 1e3, 1e3, 1e3;\n"
                                "begin: nodes;")
    m = mbdyn.load(text)
    assert m.variables["K"] == 2.0 and m.problem == "static" and m.max_iterations == 7 and m.n_steps == 100
    R4, R5 = np.asarray(m.params.nodes.orientation)[3:5]
    np.testing.assert_allclose(R4, Rz(np.pi / 2), atol=1e-15)
    np.testing.assert_allclose(R5, Rz(np.pi / 2), atol=1e-15)
    np.testing.assert_allclose(np.asarray(m.params.beams.stiffness)[1, 0], np.diag([1e7, 1e7, 1e7, 1e3, 1e3, 1e3]))
    np.testing.assert_allclose(np.asarray(m.params.beams.offset)[1, 0], [0, 0, 0], atol=1e-15)
    # static problem: each load at its drive's final value (t = 1): ramp K t = 2, table 2,
    # sine 1 + 0.5 sin(pi) = 1
    np.testing.assert_allclose(np.asarray(m.params.loads.follower), [[2.0, 0, 0, 0, 0, 0], [0, 0, 2.0, 0, 0, 0]])
    np.testing.assert_allclose(np.asarray(m.params.loads.dead), [[0, 0, 0, 1.0, 1.0, 1.0]], atol=1e-15)
    assert m.loads == {1: (("force", 1, "x"), ("force", 1, "z")), 2: (("couple", 2),)}
    (kind, nodes, ids), = m.model.joint_groups
    assert not any(kind.pos_lock) and kind.rot == "axis" and ids == (("joint", 2),)
    # the same deck as a dynamic problem keeps the drives as time functions
    m = mbdyn.load(text.replace("\tmodel: static;", ""))
    kinds = {(c, k) for c, k, _ in m.model.load_time_groups}
    assert kinds == {("follower", "ramp"), ("follower", "table"), ("dead", "sine")}
    np.testing.assert_allclose(np.asarray(m.params.load_time[[k for _, k, _ in m.model.load_time_groups]
                                                             .index("ramp")])[0], [0, 1, 0, 2])
