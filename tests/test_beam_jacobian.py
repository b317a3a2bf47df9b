"""The beam's closed-form Jacobian (beam3.residual_jacobian) against forward-mode
differentiation of its residual (an independent method: jax.jacfwd of beam3.residual),
on curved, twisted elements with offsets, prestress, coupled (full, SPD) 6x6 laws and
updated-Lagrangian reference data, at configurations away from the reference."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jfvbeam  # noqa: F401  (float64)
from jfvbeam.elements import beam3
from jfvbeam.rotations import rotation_from_g


def _random_element(rng, scale):
    rot = lambda: np.asarray(rotation_from_g(scale * rng.normal(size=3)))
    A = rng.normal(size=(2, 6, 6))
    D = A @ np.swapaxes(A, 1, 2) + 6 * np.eye(6)
    s = np.array([0.0, 0.5, 1.0])
    x = np.stack([s, 0.1 * s**2, 0.05 * s], -1) + 0.01 * rng.normal(size=(3, 3))  # curved
    return beam3.BeamData(
        x_ref=jnp.asarray(x), R_ref=jnp.asarray(np.stack([rot() for _ in range(3)])),
        offset=jnp.asarray(0.1 * rng.normal(size=(3, 3))), sec_R_ref=jnp.asarray(np.stack([rot(), rot()])),
        sec_eps_ref=jnp.asarray(0.01 * rng.normal(size=(2, 3))), sec_kap_ref=jnp.asarray(0.1 * rng.normal(size=(2, 3))),
        dN=jnp.asarray(beam3.DN_EVAL / 0.5), D=jnp.asarray(D), prestress=jnp.asarray(rng.normal(size=(2, 6))))


@pytest.mark.parametrize("q_scale", [0.0, 0.3, 1.0])
def test_closed_form_jacobian_equals_forward_mode(q_scale):
    rng = np.random.default_rng(11)
    closed = jax.jit(beam3.residual_jacobian)
    forward = jax.jit(jax.jacfwd(lambda q, d: beam3.residual(q, d)[0]))
    for _ in range(6):
        d = _random_element(rng, 0.5)
        q = jnp.asarray(q_scale * rng.normal(size=(3, 6)))
        J, r, s = closed(q, d)
        Jf = forward(q, d)
        np.testing.assert_allclose(r, beam3.residual(q, d)[0], rtol=0, atol=1e-13 * float(jnp.max(jnp.abs(r))))
        np.testing.assert_allclose(J, Jf, rtol=0, atol=1e-14 * float(jnp.max(jnp.abs(Jf))))
