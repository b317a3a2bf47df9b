"""jfvbeam.gather's sums and placements at static indices against JAX's scatters, bit for
bit (the same contributions added in the same order), with repeated and dropped indices
and trailing axes."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jfvbeam import gather


@pytest.mark.parametrize("rest", [(), (3,), (3, 3)])
def test_add_at_and_put_match_scatters(rest):
    rng = np.random.default_rng(len(rest))
    for trial in range(20):
        n, m = int(rng.integers(1, 30)), int(rng.integers(0, 60))
        idx = rng.integers(0, n + 1, size=m)  # n: dropped
        v = jnp.asarray(rng.standard_normal((m,) + rest) * 10.0 ** rng.integers(-8, 8, size=(m,) + rest))
        ref = jnp.zeros((n,) + rest).at[idx].add(v, mode="drop")
        got = jax.jit(lambda v: gather.add_at(n, idx, v))(v)
        assert got.shape == ref.shape
        np.testing.assert_array_equal(got, ref)
        u = rng.permutation(n)[: int(rng.integers(0, n + 1))]
        w = jnp.asarray(rng.standard_normal((u.size,) + rest))
        base = jnp.asarray(rng.standard_normal((n,) + rest))
        np.testing.assert_array_equal(gather.put(n, u, w), jnp.zeros((n,) + rest).at[u].set(w))
        np.testing.assert_array_equal(gather.put(n, u, w, base), base.at[u].set(w))


@pytest.mark.parametrize("rest", [(), (3,)])
def test_junction_slots_are_summed_apart_bit_for_bit(rest):
    """A few slots with many contributions (a junction's node) are summed on their own,
    in the scatter's order: the passes over all slots are as many as most slots need."""
    rng = np.random.default_rng(11)
    n = 640
    idx = np.concatenate([rng.permutation(np.repeat(np.arange(n), 2)), np.repeat(rng.choice(n, 8), 9), [n, n]])
    idx = idx[rng.permutation(idx.size)]
    v = jnp.asarray(rng.standard_normal((idx.size,) + rest) * 10.0 ** rng.integers(-8, 8, size=(idx.size,) + rest))
    ref = jnp.zeros((n,) + rest).at[idx].add(v, mode="drop")
    np.testing.assert_array_equal(jax.jit(lambda v: gather.add_at(n, idx, v))(v), ref)
    full = [e for e in jax.make_jaxpr(lambda v: gather.add_at(n, idx, v))(v).eqns
            if e.primitive.name == "gather" and e.outvars[0].aval.shape[0] == n]
    assert np.bincount(idx[idx < n]).max() >= 11 and len(full) == 2


def test_add_at_two_dimensional_indices():
    rng = np.random.default_rng(7)
    idx = rng.integers(0, 9, size=(5, 4))
    v = jnp.asarray(rng.standard_normal((5, 4, 2)))
    np.testing.assert_array_equal(gather.add_at(9, idx, v), jnp.zeros((9, 2)).at[idx].add(v))


@pytest.mark.parametrize("case", ["rigid", "elastic in air"])
def test_no_scatter_or_search_loop_in_a_time_step_or_its_start(case):
    """The windmill's stepping loop and its consistent start assemble without scatters (each
    would be a while loop); in air, with a wind table and generator loads, the airfoil and
    time-function tables add no search loop and Newton's placeholder factors no elimination
    loop: the loops left are the run's, Newton's and the banded solver's own."""
    from jfvbeam.analyses import dynamic as D
    from jfvbeam.examples import windmill as W
    from jfvbeam.state import initial_state
    import jfvbeam as jf

    if case == "rigid":
        model, params, _ = W.build_windmill("rigid", omega=30.0)
    else:
        model, params, _ = W.build_windmill("elastic", 20.0, wind=20.0, collective=0.03, generator_torque=300.0,
                                            wind_time=jf.timefunctions.table((0.0, 3.0, 5.0), (1.0, 1.0, 1.25)))
    n_steps, n_out = D._check_run("ms", 0.005, 0.6, 0.01, 1)
    opts = jf.NewtonOptions(rtol=1e-8, xtol=1e-8, max_iter=25, jacobian_reuse=30, keep_across_steps=case == "rigid")
    kept = D.kept_factorization(model, opts)
    st0, h = initial_state(params), np.float64(0.005)
    start = jax.make_jaxpr(lambda p, s, hh: D._initial_carry(model, "ms", p, s, hh, kept))(params, st0, h)
    carry = jax.eval_shape(lambda p, s, hh: D._initial_carry(model, "ms", p, s, hh, kept), params, st0, h)
    go = D._runner(model, "ms", opts, 1, n_out, n_steps, 6, False, False)
    loop = jax.make_jaxpr(go.resume)(params, carry, h, np.float64(0.6), np.int32(0), np.float64(np.inf),
                                     np.int32(n_steps))
    for text in (str(start), str(loop)):
        assert "scatter" not in text and "searchsorted" not in text and "_interp" not in text

    def loops(j):
        """File of the innermost library frame of every loop in ``j``, nested ones included."""
        found = []
        for e in j.eqns:
            if e.primitive.name in ("while", "scan"):
                tb = e.source_info.traceback
                files = [f.file_name.split("/")[-1] for f in (tb.frames if tb else []) if "/jfvbeam/" in f.file_name]
                found.append(files[0] if files else None)
            for v in e.params.values():
                for x in (v if isinstance(v, (list, tuple)) else [v]):
                    inner = x if hasattr(x, "eqns") else getattr(x, "jaxpr", None)
                    if hasattr(inner, "eqns"):
                        found += loops(inner)
        return found

    for where in loops(start.jaxpr) + loops(loop.jaxpr):
        assert where in ("dynamic.py", "newton.py", "banded.py"), f"a loop from {where or 'a jitted JAX function'}"
    n_banded = loops(loop.jaxpr).count("banded.py")
    # the rigid windmill solves dense; the elastic one's banded loops: one factorisation (its
    # elimination scan and the two sweeps of its border's solve) and one solve (two sweeps);
    # a placeholder factorised like the others would add three more per Newton call
    assert n_banded == (0 if case == "rigid" else 5)
