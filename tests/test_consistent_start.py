"""The consistent start of large models (initial accelerations and multipliers) by a banded
LU, against the dense minimum-norm least squares (an SVD) on the same equations.

Scenes of ``test_banded``: a chain, a tree (with and without a border for its junction)
and a loop closed by hinges, spinning and under gravity, so that gyroscopic terms and the
joints' velocity terms enter the equations.  A chain without polar inertia (torsion rows
without mass: the equations are singular) must fall back to the least squares' minimum-norm
solution; beyond the fallback's size such a start stops the run with a clear error.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jfvbeam as jf
from jfvbeam import banded
from jfvbeam.analyses import dynamic
from jfvbeam.state import initial_state
from test_banded import SCENES

SPIN = np.array([0.3, -0.2, 1.1])  # rad/s, every node


def spinning(make):
    (model, params), _ = make()
    # rigid-body velocities of a rotation about the origin: every term of the start is exercised
    params = params._replace(nodes=params.nodes._replace(
        velocity=jnp.cross(SPIN, params.nodes.position), angular_velocity=jnp.broadcast_to(SPIN, (model.n_nodes, 3))))
    return model, params


def start(model, params, plan):
    """(accelerations (N, 6), multipliers) of the consistent start, ``plan`` forced."""
    def run(params):
        saved = dynamic._start_plan
        dynamic._start_plan = lambda m, k, *solver: plan
        try:
            st, hist, z, _ = dynamic._initial(model, "ms", params, initial_state(params))
        finally:
            dynamic._start_plan = saved
        return jnp.concatenate([hist.a, hist.wd], -1), z[6 * model.n_nodes:]
    return jax.jit(run)(params)


def gravity(model, params):
    return params._replace(gravity=jnp.array([0.0, -3.0, -9.81])) if model.has_gravity else params


@pytest.mark.parametrize("name,border", [("chain", False), ("tree", False), ("tree", True), ("loop", False)])
def test_banded_start_equals_the_least_squares(name, border):
    model, params = spinning(SCENES[name])
    plan = banded.plan(model, border=border)
    a_dense, lam_dense = start(model, params, None)
    a_band, lam_band = start(model, params, plan)
    assert np.abs(a_dense).max() > 1.0  # the spin's centripetal and gyroscopic terms
    assert lam_dense.size == 0 or np.abs(lam_dense).max() > 1e-3
    # the equilibrated equations' condition number is at most 2e4 here (1.8e4 the tree's):
    # both solutions agree to ~cond * eps of the solution's size
    x_dense, x_band = (np.concatenate([np.ravel(a), np.ravel(lam)]) for a, lam in ((a_dense, lam_dense),
                                                                                   (a_band, lam_band)))
    np.testing.assert_allclose(x_band, x_dense, rtol=0, atol=1e-11 * np.abs(x_dense).max())


def no_polar_inertia():
    mass = jf.MassProperties(0.5, (0.0, 0.0), np.diag([0.0, 5e-5, 5e-5]))
    b = jf.ModelBuilder()
    ids = b.add_beam_line("c", (0, 0, 0), (1.0, 0, 0), 6, jf.Section.from_constants(2e7, 1e6, 1e6, 2e3, 3e3, 4e3,
                                                                                      mass=mass))
    b.add_clamp(ids[0])
    b.add_force(ids[-1], (0.0, 300.0, 800.0), couple=(5.0, 0.0, 0.0))
    return b.build(beam_inertia="lumped"), ids[-1]


def test_singular_start_falls_back_to_the_minimum_norm_solution():
    (model, params), _ = no_polar_inertia()
    plan = banded.plan(model)
    st = initial_state(params)

    def banded_only(params):
        saved = dynamic._banded_start
        got = {}
        dynamic._banded_start = lambda terms, r0, J, dead, free, nz, plan, dense: got.setdefault(
            "r", dynamic._banded_solution(terms, r0, J, dead, free, nz, plan))[0]
        dynamic._start_plan, saved_plan = (lambda m, k, *solver: plan), dynamic._start_plan
        try:
            dynamic._initial(model, "ms", params, st)
        finally:
            dynamic._banded_start, dynamic._start_plan = saved, saved_plan
        return got["r"]

    _, ok = jax.jit(banded_only)(params)
    assert not ok  # the torsion rows have no mass: the banded LU is not sound
    a_dense, _ = start(model, params, None)
    a_band, _ = start(model, params, plan)
    np.testing.assert_array_equal(np.asarray(a_band), np.asarray(a_dense))  # the fallback's answer
    assert np.abs(a_dense[:, 3]).max() == 0.0  # minimum norm: no torsional acceleration


def test_singular_start_beyond_the_fallback_stops_the_run(monkeypatch):
    (model, params), _ = no_polar_inertia()
    plan = banded.plan(model)
    monkeypatch.setattr(dynamic, "_start_plan", lambda m, k, *solver: plan)
    monkeypatch.setattr(dynamic, "START_DENSE_MAX", 0)
    with pytest.raises(jf.SolverError, match="t = 0"):
        jf.simulate(model, params, 0.01, 1e-3)


def test_the_start_follows_the_runs_linear_solver(monkeypatch):
    """``NewtonOptions.linear_solver`` decides the start's path too: "banded" takes the LU
    on a small model, "dense" the least squares; both starts, and so both runs, agree."""
    import inspect

    from jfvbeam import programs

    model, params = spinning(SCENES["chain"])
    assert len(model.free_dofs) < dynamic.START_BANDED_MIN
    assert dynamic._start_plan(model, "ms") is None and dynamic._start_plan(model, "ms", "dense") is None
    assert dynamic._start_plan(model, "ms", "banded") is not None
    monkeypatch.setattr(programs, "ENABLED", False)  # trace the start here: the spy below sees it
    calls, real = [], dynamic._banded_start
    monkeypatch.setattr(dynamic, "_banded_start", lambda *a: calls.append(1) or real(*a))
    default = inspect.signature(jf.simulate).parameters["newton_options"].default
    runs = {}
    for solver in ("dense", "banded"):
        runs[solver] = jf.simulate(model, params, 0.01, 1e-3, newton_options=default._replace(linear_solver=solver))
        assert len(calls) == (solver == "banded")
    a, b = runs["dense"].velocity, runs["banded"].velocity
    assert np.abs(a[-1] - a[0]).max() > 1e-4  # the run moved
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * np.abs(a).max())  # 7e-16 measured
