"""The time loop's modified Newton: the factorised Jacobian kept from step to step.

``simulate``'s default carries the factors across steps, refreshes them when an iteration
contracts poorly, and stops when the estimated remaining error (update x theta / (1 -
theta), multipliers included) is below ``xtol`` = 1e-8.  The reference is the same
discrete equations solved by full Newton (a fresh Jacobian every iteration) to 1e-12: the
two must agree to the accumulated tolerance, ``steps x xtol`` of the model size, and the
kept factors must actually be kept (far fewer Jacobians than steps)."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

import jfvbeam as jf
from jfvbeam.analyses.dynamic import Restart

FULL = jf.NewtonOptions(rtol=1e-12, xtol=1e-12, max_iter=25, jacobian_reuse=1)
DEFAULT = inspect.signature(jf.simulate).parameters["newton_options"].default
XTOL = DEFAULT.xtol


def test_default_newton_keeps_the_factors():
    assert DEFAULT.keep_across_steps and DEFAULT.jacobian_reuse > 1 and XTOL == 1e-8


@pytest.fixture(scope="module")
def pendulum():
    """Rigid body on a revolute hinge (multipliers), released 120 degrees from hanging."""
    b = jf.ModelBuilder()
    a = np.radians(120.0)
    c, s = np.cos(np.pi / 2 - a), np.sin(np.pi / 2 - a)
    b.add_node("n", (0.0, 0.0, 0.0), orientation=np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]))
    b.add_body("n", 1.0, centre=(1.0, 0.0, 0.0), inertia=np.diag([2e-3, 1e-3, 1e-3]))
    b.add_revolute_hinge("hinge", "n", None, axis=(0.0, 1.0, 0.0))
    b.set_gravity((0.0, 0.0, -9.81))
    return b.build()


@pytest.mark.parametrize("kind,rho", [("ms", 0.6), ("galpha", 1.0)])
@pytest.mark.parametrize("steps_per_period", [64, 512])
def test_pendulum_kept_jacobian_against_full_newton(pendulum, kind, rho, steps_per_period):
    model, params = pendulum
    period = 2.755  # about (large amplitude)
    dt, n = period / steps_per_period, 600
    ref = jf.simulate(model, params, n * dt, dt, integrator=kind, rho_inf=rho, newton_options=FULL)
    sim = jf.simulate(model, params, n * dt, dt, integrator=kind, rho_inf=rho)
    assert sim.status == jf.Status.SUCCESS and sim.cuts == 0
    dR = np.max(np.abs(sim.rotation - ref.rotation))
    dE = np.max(np.abs(sim.total_energy - ref.total_energy)) / 9.81
    print(f"{kind} rho {rho}, T/{steps_per_period}: {sim.jacobians} Jacobians in {sim.steps} steps "
          f"(full Newton {ref.jacobians}), {np.sum(sim.iterations) / sim.steps:.2f} iterations per step; "
          f"rotation difference {dR:.1e}, energy {dE:.1e} of m g L")
    # each step within xtol of the rotation parameters (the model size is 1 m)
    assert dR < n * XTOL
    assert dE < n * XTOL
    assert ref.jacobians >= 2 * ref.steps  # full Newton: a Jacobian per iteration, >= 2 per step
    if steps_per_period == 512:  # small rotations per step: the factors serve several steps
        assert sim.jacobians < 0.5 * sim.steps
    else:  # 0.1 rad per step: they are refreshed at most steps, and nothing fails
        assert sim.jacobians < sim.steps


def p3_cantilever(inertia):
    """P3 of benchmarks/: 1 m cantilever, 5 N transverse tip step load from rest (0.3 m peak
    deflection, geometrically nonlinear); no multipliers."""
    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(1e5, 5e4, 5e4, 10.0, 10.0, 10.0,
                                    mass=jf.MassProperties(1.0, (0.0, 0.0), np.diag([2e-4, 1e-4, 1e-4])))
    ids = b.add_beam_line("beam", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 4, sec)
    b.add_clamp(ids[0])
    b.add_force(ids[-1], force=(0.0, 5.0, 0.0))
    return b.build(beam_inertia=inertia)


@pytest.mark.parametrize("inertia,kind,dt", [("consistent", "galpha", 2e-3), ("lumped", "ms", 1e-3)])
def test_cantilever_kept_jacobian_against_full_newton(inertia, kind, dt):
    model, params = p3_cantilever(inertia)
    t_end = 0.3
    ref = jf.simulate(model, params, t_end, dt, integrator=kind, rho_inf=0.6, newton_options=FULL)
    sim = jf.simulate(model, params, t_end, dt, integrator=kind, rho_inf=0.6)
    dx = np.max(np.abs(sim.position - ref.position))
    print(f"{inertia} {kind} dt {dt:g}: {sim.jacobians} Jacobians in {sim.steps} steps, "
          f"{np.sum(sim.iterations) / sim.steps:.2f} iterations per step; position difference {dx:.1e} m "
          f"(tip deflection {np.max(np.abs(ref.position[:, -1, 1])):.3f} m)")
    assert sim.status == jf.Status.SUCCESS and sim.cuts == 0
    assert dx < sim.steps * XTOL * 1.0
    assert sim.jacobians < 0.6 * sim.steps  # the violent start of a step response: ~2 steps per Jacobian


def test_restart_with_other_newton_options(tmp_path):
    """A restart written with kept factors continues under full Newton (the carried factors
    are replaced) and after a save / load; both match an uninterrupted full-Newton run."""
    model, params = p3_cantilever("lumped")
    dt = 1e-3
    ref = jf.simulate(model, params, 0.2, dt, newton_options=FULL)
    first = jf.simulate(model, params, 0.1, dt)
    assert first.restart.factorization == "dense"
    path = tmp_path / "restart.npz"
    first.restart.save(path)
    for r in (first.restart, Restart.load(path, model, params)):
        rest = jf.simulate(model, params, 0.2, dt, restart=r, newton_options=FULL)
        assert rest.status == jf.Status.SUCCESS and rest.restart.factorization == ""
        assert np.max(np.abs(rest.position[-1] - ref.position[-1])) < ref.steps * XTOL


def spinning_blade():
    """P4 of benchmarks/ shortened: the P3 beam (4 elements, lumped) on a hub that a
    velocity-driven revolute hinge spins up to 20 rad/s in 0.2 s (0.02 rad per step after)."""
    import jfvbeam.timefunctions as tf

    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(1e5, 5e4, 5e4, 10.0, 10.0, 10.0,
                                    mass=jf.MassProperties(1.0, (0.0, 0.0), np.diag([2e-4, 1e-4, 1e-4])))
    b.add_node("hub", (0.0, 0.0, 0.0))
    b.add_beam_line("blade", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 4, sec, first_node="hub")
    b.add_revolute_hinge("drive", "hub", None, axis=(0.0, 0.0, 1.0), drive=tf.cosine(0.0, 0.2, 0.0, 20.0),
                         drive_type="velocity")
    return b.build(beam_inertia="lumped")


def test_kept_factors_turn_with_a_spinning_rotor(monkeypatch):
    """Factors kept across steps are applied co-rotated with the nodes: on a rotor turning
    0.02 rad per step they stay good for more steps (measured with ``jacobian_reuse`` 30:
    0.13 against 0.32 Jacobians and 3.6 against 4.9 iterations per step), and the motion
    matches full Newton's."""
    from jfvbeam.analyses import dynamic

    t_end, dt = 0.6, 1e-3
    ref = jf.simulate(*spinning_blade(), t_end, dt, newton_options=FULL)
    runs = {}
    for rotate in (True, False):
        monkeypatch.setattr(dynamic, "ROTATE_KEPT_FACTORS", rotate)
        runs[rotate] = jf.simulate(*spinning_blade(), t_end, dt)  # a new model: its own compiled loop
    for rotate, sim in runs.items():
        dx = np.max(np.abs(sim.position - ref.position))
        print(f"co-rotated {rotate}: {sim.jacobians / sim.steps:.2f} Jacobians and "
              f"{np.sum(sim.iterations) / sim.steps:.2f} iterations per step; position difference {dx:.1e} m")
        assert sim.status == jf.Status.SUCCESS and sim.cuts == 0
        assert dx < sim.steps * XTOL
    turned, fixed = runs[True], runs[False]
    assert turned.jacobians < 0.8 * fixed.jacobians
    assert np.sum(turned.iterations) < 0.8 * np.sum(fixed.iterations)
