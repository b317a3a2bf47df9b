"""jfvbeam.plotting: every function returns a Figure whose lines carry the input data.

Same small models as tests/test_export.py (a two-element pendulum with a body on a node
in no beam, 20 steps; a clamped two-element cantilever, static and modal).  The Agg
backend is set by tests/conftest.py.
"""

from __future__ import annotations

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest

import jfvbeam as jf
from jfvbeam import export, plotting
from jfvbeam.analyses.campbell import CampbellDiagram
from jfvbeam.analyses.random_response import RandomResponse

SEC = jf.Section.from_constants(1e7, 1e7, 1e7, 1e3, 1e3, 1e3,
                                mass=jf.MassProperties(1.0, inertia=np.diag([1e-4, 5e-5, 5e-5])))
TIP = ("arm", 4)


@pytest.fixture(scope="module")
def pendulum():
    b = jf.ModelBuilder()
    ids = b.add_beam_line("arm", (0, 0, 0), (1, 0, 0), 2, SEC)
    b.add_node("bob", (1.2, 0, 0))
    b.add_revolute_hinge("pivot", ids[0], None, axis=(0, 1, 0))
    b.add_spherical_hinge("link", ids[-1], "bob")
    b.add_body(ids[-1], 0.5)
    b.add_body("bob", 0.2, inertia=np.diag([1e-3, 1e-3, 1e-3]))
    b.set_gravity((0, 0, -9.81))
    model, params = b.build()
    return model, params, jf.simulate(model, params, 0.02, 1e-3)


@pytest.fixture(scope="module")
def cantilever():
    b = jf.ModelBuilder()
    ids = b.add_beam_line("c", (0, 0, 0), (1, 0, 0), 2, SEC)
    b.add_clamp(ids[0])
    b.add_force(ids[-1], force=(0, 0, 50.0))
    model, params = b.build()
    return model, params, jf.solve_static(model, params), jf.solve_modes(model, params, n_modes=4)


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def _xyz(line):
    return np.stack(line.get_data_3d(), -1)


def test_backend():
    assert matplotlib.get_backend().lower() == "agg"


def test_deformed_shape_simulation(pendulum):
    model, params, sim = pendulum
    fig = plotting.deformed_shape(model, sim, time_index=10)
    assert isinstance(fig, matplotlib.figure.Figure) and len(fig.axes) == 1
    ax = fig.axes[0]
    E = model.n_beams
    assert len(ax.lines) == 2 * (E + 1)  # reference and deformed: a line per beam + the free node's marker
    deformed = ax.lines[E + 1:]
    for e in range(E):
        np.testing.assert_array_equal(_xyz(deformed[e]), sim.position[10][model.beam_nodes[e]])
    np.testing.assert_array_equal(_xyz(deformed[E]), sim.position[10][[model.node("bob")]])
    np.testing.assert_array_equal(_xyz(ax.lines[0]), sim.position[0][model.beam_nodes[0]])
    assert len(ax.collections) == 3  # the e1, e2, e3 quivers
    fig = plotting.deformed_shape(model, params, triads=False, reference=False)
    assert len(fig.axes[0].lines) == E + 1 and not fig.axes[0].collections


def test_deformed_shape_static_scaled(cantilever):
    model, params, st, _ = cantilever
    fig = plotting.deformed_shape(model, st, scale=10.0)
    ax = fig.axes[0]
    x0 = st.position - st.displacement
    assert len(ax.lines) == 2 * model.n_beams
    np.testing.assert_allclose(_xyz(ax.lines[-1]), (x0 + 10.0 * st.displacement)[model.beam_nodes[-1]],
                               rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="initial configuration"):
        plotting.deformed_shape(model, st.state, scale=2.0)


def test_internal_forces(cantilever, pendulum):
    model, params, st, _ = cantilever
    fig = plotting.internal_forces(st)
    assert len(fig.axes) == 6
    s = st.sections
    theta = np.concatenate([s.force_local, s.moment_local], -1)
    for j, name in enumerate(("N", "T2", "T3", "Mt", "M2", "M3")):
        ax = fig.axes[[0, 2, 4, 1, 3, 5][j]]  # forces left column, moments right
        assert ax.get_ylabel().startswith(name + " ")
        assert len(ax.lines) == 1
        np.testing.assert_array_equal(ax.lines[0].get_xdata(), s.arclength.ravel())
        np.testing.assert_array_equal(ax.lines[0].get_ydata(), theta[:, :, j].ravel())
    pmodel, _, sim = pendulum
    fig = plotting.internal_forces(sim, time_index=7, frame="global")
    np.testing.assert_array_equal(fig.axes[1].lines[0].get_ydata(), sim.section_moment[7][:, :, 0].ravel())
    np.testing.assert_array_equal(fig.axes[0].lines[0].get_xdata(), pmodel.beam_arclength.ravel())


def test_internal_forces_two_lines():
    """Two lines of beams: one curve each (a new line starts where the arc length restarts)."""
    b = jf.ModelBuilder()
    a = b.add_beam_line("a", (0, 0, 0), (1, 0, 0), 2, SEC)
    c = b.add_beam_line("b", (0, 1, 0), (1, 1, 0), 3, SEC)
    b.add_clamp(a[0])
    b.add_clamp(c[0])
    b.add_force(a[-1], force=(0, 0, 5.0))
    model, params = b.build()
    st = jf.solve_linear_static(model, params)
    fig = plotting.internal_forces(st)
    lines = fig.axes[0].lines
    assert len(lines) == 2
    np.testing.assert_array_equal(lines[1].get_xdata(), st.sections.arclength[2:].ravel())


def test_time_history_energies_and_path(pendulum):
    model, params, sim = pendulum
    i = model.node(TIP)
    fig = plotting.time_history(sim, TIP, "velocity")
    ax = fig.axes[0]
    assert len(fig.axes) == 1 and len(ax.lines) == 3
    for c in range(3):
        np.testing.assert_array_equal(ax.lines[c].get_xdata(), sim.time)
        np.testing.assert_array_equal(ax.lines[c].get_ydata(), sim.velocity[:, i, c])
    fig = plotting.time_history(sim, TIP, "euler123", components=(1,))
    np.testing.assert_array_equal(fig.axes[0].lines[0].get_ydata(), sim.node_euler123(TIP)[:, 1])
    fig = plotting.time_history(sim, TIP, "displacement", components=(2,))
    np.testing.assert_array_equal(fig.axes[0].lines[0].get_ydata(), sim.position[:, i, 2] - sim.position[0, i, 2])
    with pytest.raises(ValueError, match="quantity"):
        plotting.time_history(sim, TIP, "acceleration")
    fig = plotting.energies(sim)
    np.testing.assert_array_equal(fig.axes[0].lines[3].get_ydata(), sim.total_energy)
    fig = plotting.hub_path(sim, TIP, axes=(0, 2))
    ax = fig.axes[0]
    d = sim.position[:, i] - sim.position[0, i]
    np.testing.assert_array_equal(ax.lines[0].get_xdata(), 1e3 * d[:, 0])
    np.testing.assert_array_equal(ax.lines[0].get_ydata(), 1e3 * d[:, 2])
    fig = plotting.hub_path(sim, TIP, relative=False, units="m")
    np.testing.assert_array_equal(fig.axes[0].lines[0].get_ydata(), sim.position[:, i, 2])


def test_section_history(pendulum):
    model, params, sim = pendulum
    e = model.beam(("arm", "beam", 1))
    fig = plotting.section_history(sim, ("arm", "beam", 1), point=1)
    top, bottom = fig.axes
    assert len(top.lines) == 3 and len(bottom.lines) == 3
    for c in range(3):
        np.testing.assert_array_equal(top.lines[c].get_xdata(), sim.time)
        np.testing.assert_array_equal(top.lines[c].get_ydata(), sim.section_force[:, e, 1, c])
        np.testing.assert_array_equal(bottom.lines[c].get_ydata(), sim.section_moment[:, e, 1, c])
    fig = plotting.section_history(sim, ("arm", "beam", 1), frame="local")
    np.testing.assert_array_equal(fig.axes[0].lines[0].get_ydata(), sim.section_force_local[:, e, 0, 0])
    assert fig.axes[0].lines[0].get_label() == "N"
    with pytest.raises(ValueError, match="point"):
        plotting.section_history(sim, ("arm", "beam", 1), point=2)
    with pytest.raises(KeyError, match="unknown beam"):
        plotting.section_history(sim, "tower")


def test_mode_shape(cantilever):
    model, params, _, modes = cantilever
    fig = plotting.mode_shape(model, modes, 0, params)
    ax = fig.axes[0]
    E = model.n_beams
    assert len(ax.lines) == 2 * E
    x0 = np.asarray(params.nodes.position)
    a = export.mode_scale(model, modes.shapes[0])
    np.testing.assert_allclose(_xyz(ax.lines[E]), (x0 + a * modes.shapes[0, :, :3])[model.beam_nodes[0]],
                               rtol=0, atol=1e-15)
    np.testing.assert_array_equal(_xyz(ax.lines[0]), x0[model.beam_nodes[0]])
    assert f"{modes.frequencies[0]:.4g} Hz" in ax.get_title()


def test_campbell_and_psd_wrappers():
    speeds = np.linspace(0.0, 30.0, 4)
    F = np.array([[1.0, 3.0]]) + 0.01 * speeds[:, None]
    d = CampbellDiagram(speeds, F, np.zeros_like(F), ("bending-2", "bending-3"), np.ones_like(F))
    fig = plotting.campbell(d, per_rev=(1, 2))
    ax = fig.axes[0]
    assert len(ax.lines) == 2 + 2
    np.testing.assert_array_equal(ax.lines[1].get_ydata(), F[:, 1])
    np.testing.assert_allclose(ax.lines[0].get_xdata(), speeds * 60 / (2 * np.pi))
    f = np.linspace(0.0, 50.0, 101)
    psd = np.exp(-((f - 20.0) / 3.0) ** 2)[None] + 1e-3
    r = RandomResponse(frequencies=f, psd=psd, force_psd=np.ones_like(f), frf=psd.astype(complex), coherence=psd,
                       spectrum=psd, peak_frequencies=np.array([20.0]), peak_bins=np.array([40]),
                       peak_prominences=np.array([1.0]), df=0.5, fs=100.0, nperseg=200, n_averages=8, transient=0.0,
                       band=(1.0, 40.0), time=np.zeros(1), force=np.zeros(1), response=np.zeros((1, 1)),
                       response_nodes=("tip",), simulation=None)
    fig = plotting.random_response(r, modal_frequencies=[20.2])
    assert len(fig.axes) == 2
    np.testing.assert_array_equal(fig.axes[0].lines[0].get_ydata(), psd[0, f > 0])
    assert plotting.plot_campbell is not None and plotting.plot_random_response is not None
