"""``newton(..., report=True)``: the report belongs to the returned unknowns, and asking for
it changes nothing else (unknowns, iterations, norms, Jacobians), with fresh and reused
factors.  The reference is the report function evaluated afresh at the returned ``q``."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jfvbeam.newton import NewtonOptions, newton

rng = np.random.default_rng(3)
N = 6
A = jnp.asarray(np.eye(N) * 4.0 + 0.5 * rng.standard_normal((N, N)))
B = jnp.asarray(rng.standard_normal(N))


def residual(q):
    return A @ q + 0.3 * q**3 + 0.2 * jnp.sin(q) - B


def rep(q):
    return {"energy": 0.5 * q @ (A @ q), "cubes": q**3}


def rj(q):
    return residual(q), jax.jacfwd(residual)(q)


@pytest.mark.parametrize("reuse", [1, 3])
@pytest.mark.parametrize("tol", [(1e-30, 1e-9), (1e-9, 1e-30)])  # converged by the update; by the residual
def test_report_is_of_the_returned_unknowns(reuse, tol):
    rtol, xtol = tol
    opts = NewtonOptions(rtol=rtol, xtol=xtol, max_iter=40, jacobian_reuse=reuse)
    free, w = np.arange(N), jnp.ones(N)
    plain = jax.jit(lambda q0: newton(rj, q0, free, w, w, opts, residual))(jnp.zeros(N))
    rep_rj = lambda q: (*rj(q), rep(q))  # noqa: E731
    rep_r = lambda q: (residual(q), rep(q))  # noqa: E731
    with_rep = jax.jit(lambda q0: newton(rep_rj, q0, free, w, w, opts, rep_r, report=True))(jnp.zeros(N))
    assert int(plain.status) == 0 and int(with_rep.status) == 0
    np.testing.assert_array_equal(with_rep.q, plain.q)
    for f in ("iterations", "residual_norm", "update_norm", "jacobians"):
        np.testing.assert_array_equal(getattr(with_rep, f), getattr(plain, f))
    fresh = rep(with_rep.q)
    np.testing.assert_allclose(with_rep.report["energy"], fresh["energy"], rtol=1e-15)
    np.testing.assert_allclose(with_rep.report["cubes"], fresh["cubes"], rtol=1e-15, atol=1e-300)
    assert float(jnp.max(jnp.abs(residual(with_rep.q)))) < 1e-8
