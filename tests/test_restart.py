"""Restart: save the integration state to a file, continue, and match the uninterrupted run
bit for bit (the same compiled step, the same step times j * dt)."""

import numpy as np
import pytest

import jfvbeam as jf
import jfvbeam.timefunctions as tf
from jfvbeam.analyses.dynamic import Restart


@pytest.fixture(scope="module")
def pendulum():
    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(1e6, 1e6, 1e6, 20.0, 40.0, 40.0,
                                    mass=jf.MassProperties(0.5, (0.0, 0.0), np.diag([2e-4, 1e-4, 1e-4])))
    ids = b.add_beam_line("p", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 2, sec)
    b.add_revolute_hinge("pin", ids[0], None, position=(0.0, 0.0, 0.0), axis=(0.0, 1.0, 0.0))
    b.add_force(ids[-1], force=(0.0, 0.5, 0.0), time_function=tf.cosine(0.0, 0.05, 0.0, 1.0))
    b.set_gravity((0.0, 0.0, -9.81))
    return b.build()


@pytest.mark.parametrize("integrator", ["ms", "galpha"])
def test_restart_is_bit_for_bit(pendulum, integrator, tmp_path):
    model, params = pendulum
    dt = 2e-3
    full = jf.simulate(model, params, 0.2, dt, integrator=integrator, save_every=5)
    half = jf.simulate(model, params, 0.1, dt, integrator=integrator, save_every=5)
    path = tmp_path / "state.npz"
    half.restart.save(path)
    r = Restart.load(path, model, params)
    assert r.step == 50 and r.time == pytest.approx(0.1, abs=1e-15)
    rest = jf.simulate(model, params, 0.2, dt, integrator=integrator, save_every=5, restart=r)
    np.testing.assert_array_equal(rest.time, full.time[10:])
    for name in ("position", "rotation", "velocity", "angular_velocity", "section_force", "reactions"):
        np.testing.assert_array_equal(getattr(rest, name), getattr(full, name)[10:], err_msg=name)
    assert np.max(np.abs(full.position[-1] - full.position[10])) > 1e-3  # it did move after the restart


def test_restart_refuses_other_settings(pendulum):
    model, params = pendulum
    half = jf.simulate(model, params, 0.01, 1e-3)
    with pytest.raises(ValueError, match="same settings"):
        jf.simulate(model, params, 0.02, 2e-3, restart=half.restart)
    with pytest.raises(ValueError, match="must be later"):
        jf.simulate(model, params, 0.01, 1e-3, restart=half.restart)


def test_run_lengths_in_one_output_bucket_share_the_compiled_loop(pendulum):
    """``simulate`` compiles its loop for a bucket of output counts with the number of
    steps traced: a shorter run in the same bucket (here 0.17 s and 0.2 s, 34 and 40
    outputs, bucket 40) reuses the program and equals the longer run's first outputs bit
    for bit, and a run ending mid-interval (0.199 s) ends on its own time."""
    from jfvbeam.analyses.dynamic import output_bucket

    model, params = pendulum
    dt = 1e-3
    assert output_bucket(34) == output_bucket(40) == 40
    full = jf.simulate(model, params, 0.2, dt, save_every=5)
    n_loops = sum(1 for k in model._cache if isinstance(k, tuple) and k[0] == "dynamic")
    short = jf.simulate(model, params, 0.17, dt, save_every=5)
    assert sum(1 for k in model._cache if isinstance(k, tuple) and k[0] == "dynamic") == n_loops
    assert len(short.time) == 35 and short.time[-1] == pytest.approx(0.17, abs=1e-12)
    for name in ("time", "position", "rotation", "velocity", "section_force", "reactions", "iterations"):
        np.testing.assert_array_equal(getattr(short, name), getattr(full, name)[:35], err_msg=name)
    odd = jf.simulate(model, params, 0.199, dt, save_every=5)
    assert len(odd.time) == 41 and odd.time[-1] == pytest.approx(0.199, abs=1e-12)
    np.testing.assert_array_equal(odd.position[:40], full.position[:40])


def test_progress_bar_ends_at_the_run_length(pendulum, capsys):
    """The progress bar counts the run's own output intervals (34 of a bucket of 40)."""
    model, params = pendulum
    jf.simulate(model, params, 0.17, 1e-3, save_every=5, progress=True)
    err = capsys.readouterr().err
    shown = [float(part.split("%")[0].split("]")[-1]) for part in err.split("\r") if "%" in part]
    assert shown and shown[-1] == 100.0 and max(shown) == 100.0


def test_trajectory_with_a_short_last_output_interval(pendulum):
    """``trajectory`` with ``save_every`` not dividing the steps (12 steps, outputs every 5):
    the last interval's surplus calls take no step, the run succeeds, its outputs are those
    of ``simulate`` (which cuts the last interval short the same way) within the Newton
    tolerance, and the derivative through the short interval is finite and equals central
    finite differences.  One compiled program: the forward-mode derivative (with the run
    as its primal output) serves every evaluation."""
    import jax
    import jax.numpy as jnp

    model, params = pendulum

    def tip_z(gz):
        o, status = jf.trajectory(model, params._replace(gravity=jnp.array([0.0, 0.0, gz])), 0.012, 1e-3,
                                  save_every=5)
        return o.x[:, -1, 2], (o.t, o.x, status)

    run = jax.jit(lambda gz: jax.jvp(tip_z, (gz,), (jnp.float64(1.0),), has_aux=True))
    z, dz, (t, x, status) = run(jnp.float64(-9.81))
    assert int(status) == 0
    np.testing.assert_allclose(np.asarray(t), [0.0, 0.005, 0.010, 0.012], rtol=0, atol=1e-15)
    sim = jf.simulate(model, params, 0.012, 1e-3, save_every=5)
    np.testing.assert_allclose(np.asarray(x), sim.position, rtol=0, atol=1e-9)
    assert np.all(np.isfinite(np.asarray(dz))) and abs(float(dz[-1])) > 0.0
    fd = (run(jnp.float64(-9.81 + 1e-3))[0] - run(jnp.float64(-9.81 - 1e-3))[0]) / 2e-3
    np.testing.assert_allclose(np.asarray(dz), np.asarray(fd), rtol=1e-6, atol=1e-12)
