"""Lowered programs kept on disk (jfvbeam.programs): a new model of the same topology reads
the time loop back instead of tracing it, and the run is bit for bit the traced one's."""

import numpy as np
import pytest

import jfvbeam as jf
from jfvbeam import _config, programs


def pendulum(stiff=1e7, kick=None):
    """A 3-element arm, hinged to the ground, with a body at its tip, under gravity;
    ``kick`` (N, s): a vertical tip force switched on at that time."""
    sec = jf.Section.from_constants(stiff, 1e6, 1e6, 1e3, 1e3, 1e3,
                                    mass=jf.MassProperties(0.8, (0.0, 0.0), np.diag([2e-4, 1e-4, 1e-4])))
    b = jf.ModelBuilder()
    arm = b.add_beam_line("arm", (0, 0, 0), (0.9, 0, 0.3), 3, sec)
    b.add_revolute_hinge("pivot", arm[0], None, axis=(0, 1, 0))
    b.add_body(arm[-1], 0.3, inertia=np.diag([1e-3, 2e-3, 2e-3]))
    b.set_gravity((0, 0, -9.81))
    if kick is not None:
        from jfvbeam.timefunctions import table

        force, t = kick
        b.add_force(arm[-1], (0.0, 0.0, force), time_function=table((0.0, t - 1e-3, t, t + 1.0), (0.0, 0.0, 1.0, 1.0)))
    return b.build()


@pytest.fixture
def disk(tmp_path, monkeypatch):
    """Programs kept in a fresh folder; reads and writes counted."""
    monkeypatch.setattr(_config, "_dir", str(tmp_path))
    monkeypatch.setattr(programs, "ENABLED", True)
    counts = {"read": 0, "written": 0}
    read, write = programs._read, programs._write

    def counted_read(path):
        out = read(path)
        counts["read"] += 1
        return out

    def counted_write(*a):
        counts["written"] += 1
        return write(*a)

    monkeypatch.setattr(programs, "_read", counted_read)
    monkeypatch.setattr(programs, "_write", counted_write)
    return tmp_path / "programs", counts


def test_a_new_model_reads_the_programs_and_runs_bit_for_bit(disk, monkeypatch):
    folder, counts = disk
    model, params = pendulum()
    first = jf.simulate(model, params, 0.02, 1e-3)
    assert counts == {"read": 0, "written": 2}  # consistent start and stepping loop
    assert len(list(folder.glob("*.jfx"))) == 2
    # a new model object (its in-memory cache empty) and other parameter values: both
    # programs come from disk, nothing is traced
    model2, params2 = pendulum(stiff=2e7)
    from jfvbeam.analyses import dynamic

    def no_tracing(*a, **k):
        raise AssertionError("traced although the program is on disk")

    monkeypatch.setattr(dynamic, "_terms", no_tracing)
    monkeypatch.setattr(dynamic, "_initial", no_tracing)
    again = jf.simulate(model2, params, 0.02, 1e-3)
    other = jf.simulate(model2, params2, 0.02, 1e-3)
    assert counts == {"read": 2, "written": 2}
    fns = [fn for k, fn in model2._cache.items() if isinstance(k, tuple) and k[0] == "dynamic"]
    assert len(fns) == 1 and fns[0][1]._cache_size() == 1  # one loop for both parameter sets
    monkeypatch.undo()
    # the same runs traced in memory, without the disk
    programs.ENABLED = False
    try:
        traced = jf.simulate(pendulum()[0], params, 0.02, 1e-3)
        traced2 = jf.simulate(pendulum()[0], params2, 0.02, 1e-3)
    finally:
        programs.ENABLED = True
    for a, b in ((first, traced), (again, traced), (other, traced2)):
        np.testing.assert_array_equal(a.position, b.position)
        np.testing.assert_array_equal(a.reactions, b.reactions)
        assert a.steps == b.steps and a.jacobians == b.jacobians
    assert np.max(np.abs(other.position - first.position)) > 1e-9  # the stiffness mattered


def test_the_key_follows_topology_options_and_switches(disk, monkeypatch):
    folder, counts = disk
    model, params = pendulum()
    jf.simulate(model, params, 0.02, 1e-3)
    assert counts["written"] == 2
    jf.simulate(model, params, 0.02, 1e-3, save_every=2)  # another loop, the same start
    assert counts["written"] == 3
    from jfvbeam.analyses import dynamic

    monkeypatch.setattr(dynamic, "ROTATE_KEPT_FACTORS", False)  # a module switch
    jf.simulate(pendulum()[0], params, 0.02, 1e-3)
    assert counts["written"] == 5 and counts["read"] == 0
    # a different topology (one more element) never meets the pendulum's files
    sec = jf.Section.from_constants(1e7, 1e6, 1e6, 1e3, 1e3, 1e3)
    assert programs.fingerprint(model).digest() == programs.fingerprint(pendulum(5e7)[0]).digest()
    b = jf.ModelBuilder()
    ids = b.add_beam_line("arm", (0, 0, 0), (1, 0, 0), 3, sec)
    b.add_clamp(ids[0])
    assert programs.fingerprint(model).digest() != programs.fingerprint(b.build()[0]).digest()
    with pytest.raises(TypeError, match="no fingerprint"):
        programs.fingerprint((1, object()))


def test_an_unreadable_file_is_traced_and_written_anew(disk):
    folder, counts = disk
    model, params = pendulum()
    ref = jf.simulate(model, params, 0.02, 1e-3)
    for f in folder.glob("*.jfx"):
        f.write_bytes(b"jfvbeam-program-1 broken")
    sim = jf.simulate(pendulum()[0], params, 0.02, 1e-3)
    assert counts == {"read": 0, "written": 4}
    np.testing.assert_array_equal(sim.position, ref.position)
    sim = jf.simulate(pendulum()[0], params, 0.02, 1e-3)
    assert counts["read"] == 2


def test_carry_shape_is_that_of_the_consistent_start():
    """simulate prefetches the loop from _carry_shape, which does not trace the start: the
    structure, shapes and dtypes must be those of the start's result."""
    import jax

    from jfvbeam.analyses import dynamic
    from jfvbeam.examples import windmill
    from jfvbeam.state import initial_state

    for model, params in (pendulum(), windmill.build_windmill("rigid", omega=30.0)[:2]):
        for integrator, kept in (("ms", "dense"), ("galpha", "")):
            args = (model, integrator, params, initial_state(params), np.float64(1e-3), kept)
            full = jax.eval_shape(lambda p, s, h: dynamic._initial_carry(*args[:2], p, s, h, kept), *args[2:5])
            assert jax.tree.structure(full) == jax.tree.structure(dynamic._carry_shape(*args))
            assert jax.tree.leaves(full) == jax.tree.leaves(dynamic._carry_shape(*args))


def test_library_programs_carry_no_ynnpack_fusion():
    """XLA offloads elementwise and reduction fusions of per-node arrays to YNNPACK, slower
    there than its own loops (benchmarks/README.md, "YNNPACK fusions"): the library's
    programs are compiled without (``_config.NO_YNN_FUSIONS``)."""
    import jax
    import jax.numpy as jnp

    def per_node(R, v):  # rotate N vectors by N 3x3 matrices, as the node updates do
        return jnp.sum(R * v[:, None, :], -1) * 2.0 - v

    R, v = jnp.ones((2049, 3, 3)), jnp.ones((2049, 3))
    plain = jax.jit(per_node).lower(R, v).compile().as_text()
    if "__ynn_fusion" not in plain:
        pytest.skip("this jaxlib / backend emits no YNNPACK fusion here")
    if _config.NO_YNN_FUSIONS.items() - _config.compiler_options().items():
        pytest.skip("this jaxlib does not take the option")
    library = _config.jit(per_node).lower(R, v).compile().as_text()
    assert "__ynn_fusion" not in library
    np.testing.assert_array_equal(_config.jit(per_node)(R, v), jax.jit(per_node)(R, v))
