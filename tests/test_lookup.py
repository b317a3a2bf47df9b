"""jfvbeam.lookup.interp against numpy's and JAX's interp (the same bits: the same
arithmetic, one interval search shared by the columns), and the time functions' tables
that use it."""
import jax
import jax.numpy as jnp
import numpy as np

from jfvbeam import lookup, timefunctions


def test_interp_equals_numpy_and_jax_interp_bit_for_bit():
    rng = np.random.default_rng(11)
    for trial in range(100):
        n = int(rng.integers(2, 15))
        xp = np.sort(rng.standard_normal(n))
        if trial % 4 == 0:
            xp[n // 2] = xp[n // 2 - 1]  # a repeated abscissa (a jump)
        fp = rng.standard_normal((n, 3))
        x = np.concatenate([3.0 * rng.standard_normal(30), xp, [xp[0] - 1.0, xp[-1] + 1.0]])
        got = np.asarray(lookup.interp(jnp.asarray(x), jnp.asarray(xp), jnp.asarray(fp)))
        assert got.shape == (x.size, 3)
        for j in range(3):
            np.testing.assert_array_equal(got[:, j], np.asarray(jnp.interp(x, xp, fp[:, j])))
            if trial % 4:  # numpy's interp: its own arithmetic (a few ulp), another side of a jump
                scale = np.abs(fp[:, j]).max()
                np.testing.assert_allclose(got[:, j], np.interp(x, xp, fp[:, j]), rtol=0, atol=4e-16 * scale)
        np.testing.assert_array_equal(lookup.count_at_or_below(jnp.asarray(xp), jnp.asarray(x)),
                                      np.searchsorted(xp, x, side="right"))


def test_interp_shapes_jit_and_vmap():
    xp, fp = jnp.asarray([0.0, 1.0, 2.5]), jnp.asarray([[1.0, -2.0], [3.0, 0.5], [2.0, 2.0]])
    x = jnp.asarray([[0.2, 1.9], [-1.0, 3.0]])
    got = jax.jit(lookup.interp)(x, xp, fp)
    assert got.shape == (2, 2, 2)
    np.testing.assert_array_equal(got[..., 1], jnp.interp(x, xp, fp[:, 1]))
    np.testing.assert_array_equal(lookup.interp(1.25, xp, fp), [jnp.interp(1.25, xp, fp[:, j]) for j in range(2)])
    tables = jnp.stack([fp, 2.0 * fp])  # one table per design, vmapped
    np.testing.assert_array_equal(jax.vmap(lambda f: lookup.interp(x, xp, f))(tables)[1], 2.0 * got)
    assert np.isnan(lookup.interp(jnp.nan, xp, fp)).all()  # strictly increasing table: NaN in, NaN out


def test_interp_has_no_loop_and_differentiates_like_jnp_interp():
    xp, fp = jnp.asarray([0.0, 1.0, 2.5, 4.0]), jnp.asarray([[1.0, -2.0], [3.0, 0.5], [2.0, 2.0], [0.0, 1.0]])
    text = str(jax.make_jaxpr(lambda x: lookup.interp(x, xp, fp))(jnp.zeros(5)))
    assert "while" not in text and "scan" not in text
    x = jnp.asarray([-0.5, 0.3, 1.7, 3.9, 5.0])
    for j in range(2):
        d = jax.vmap(jax.grad(lambda s: lookup.interp(s, xp, fp)[j]))(x)
        np.testing.assert_array_equal(d, jax.vmap(jax.grad(lambda s: jnp.interp(s, xp, fp[:, j])))(x))
        g = jax.grad(lambda f: jnp.sum(lookup.interp(x, xp, f)[:, j]))(fp)[:, j]
        np.testing.assert_allclose(g, jax.grad(lambda f: jnp.sum(jnp.interp(x, xp, f)))(fp[:, j]), rtol=1e-15)


def test_time_function_tables_equal_numpy_interp_and_its_integral():
    ts, ys = np.array([0.0, 3.0, 5.0, 60.0]), np.array([1.0, 1.0, 1.25, 1.25])
    f = timefunctions.table(ts, ys)
    t = np.linspace(-2.0, 70.0, 721)
    got = timefunctions.evaluate(f.kind, jnp.asarray(f.params), jnp.asarray(t))
    np.testing.assert_array_equal(got, jnp.interp(t, ts, ys))
    np.testing.assert_allclose(got, np.interp(t, ts, ys), rtol=1e-15)
    # the integral: exact for a piecewise-linear function by the trapezoidal rule over its
    # breakpoints (and the end points), held constant outside the table
    for T in (0.7, 3.0, 4.2, 30.0, 65.0):
        s = np.unique(np.concatenate([[0.0, T], ts[ts < T]]))
        v = np.interp(s, ts, ys)
        ref = np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(s))
        np.testing.assert_allclose(timefunctions.integral(f.kind, jnp.asarray(f.params), T), ref, rtol=1e-14)
