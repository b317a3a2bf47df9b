"""Rotation parameterisations (jfvbeam.rotations) against independent constructions.

References: the paper (Ghiringhelli, Masarati & Mantegazza, AIAA J. 38(1), 2000), section
"Large Rotations": modified Gibbs-Rodriguez parameters ``g = 2 tan(phi/2) n``,
``R = I + 4/(4 + g.g) (gx + 1/2 gx gx)``, ``omega = G g_dot`` with
``G = 4/(4 + g.g) (I + 1/2 gx)`` (Eq. 8) and, from the linearisation section,
``Delta G g' = 2/(4 + g.g) (-g.Delta g G + Delta g x) g' = -2/(4 + g.g) [(G g') (x) g + g' x] Delta g``.

Independent references used here: the matrix exponential of ``skew(phi)`` (scipy.linalg.expm),
finite differences (Richardson-extrapolated central differences) of ``R(g(t))``,
``jax.jacfwd``, and elementary rotation matrices written out in numpy.
"""

import zlib

import numpy as np
import jax
import jax.numpy as jnp
import pytest
from scipy.linalg import expm

import jfvbeam  # noqa: F401  (float64)
from jfvbeam import rotations as _rot


class _Jitted:
    """The library's functions, each wrapped in jax.jit (one compile per shape instead of one per
    primitive in eager mode, which keeps this module fast)."""

    def __getattr__(self, name):
        f = jax.jit(getattr(_rot, name))
        setattr(self, name, f)
        return f


rot = _Jitted()

RNG = np.random.default_rng(20240611)


def np_skew(v):
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def np_expm_rotvec(phi):
    """exp(skew(phi)) by Rodrigues' closed form cos I + sin K + (1 - cos) n n^T (numpy, independent;
    cross-checked against scipy's Pade matrix exponential in test_reference_rodrigues)."""
    phi = np.asarray(phi, dtype=float)
    a = np.linalg.norm(phi)
    if a == 0.0:
        return np.eye(3)
    n = phi / a
    return np.cos(a) * np.eye(3) + np.sin(a) * np_skew(n) + (1 - np.cos(a)) * np.outer(n, n)


def test_reference_rodrigues():
    for phi in random_unit(10) * RNG.uniform(0, 2 * np.pi, (10, 1)):
        # scipy's expm itself is accurate to ~1e-14 here
        np.testing.assert_allclose(np_expm_rotvec(phi), expm(np_skew(phi)), rtol=0, atol=1e-13)


def random_unit(n):
    v = RNG.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def random_g(n, max_angle=3.0):
    """Parameters of rotations with angles spread over (0, max_angle)."""
    ang = RNG.uniform(0.0, max_angle, size=n)
    return random_unit(n) * (2.0 * np.tan(ang / 2.0))[:, None]


G_SAMPLES = np.concatenate([random_g(40), 1e-3 * random_unit(3), [[0.0, 0.0, 0.0], [100.0, -30.0, 5.0]]])


@pytest.fixture(autouse=True)
def _seed(request):
    """Each test draws its random samples from its own fixed seed (independent of test order)."""
    global RNG
    RNG = np.random.default_rng(zlib.crc32(request.node.name.encode()))


def test_skew_and_axial():
    a, b = RNG.normal(size=(2, 3))
    np.testing.assert_allclose(np.asarray(rot.skew(a)) @ b, np.cross(a, b), rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.asarray(rot.axial(rot.skew(a))), a, rtol=0, atol=1e-15)


def test_rotation_from_g_is_orthonormal():
    R = np.asarray(rot.rotation_from_g(jnp.asarray(G_SAMPLES)))
    np.testing.assert_allclose(np.einsum("nki,nkj->nij", R, R), np.broadcast_to(np.eye(3), R.shape), rtol=0,
                               atol=2e-15)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, rtol=0, atol=2e-15)


def test_rotation_from_g_equals_rodrigues_exponential():
    """R(g) = exp(skew(phi)) with phi = 2 atan(|g|/2) g/|g| (the definition of g)."""
    g = G_SAMPLES
    n = np.linalg.norm(g, axis=1, keepdims=True)
    # phi from its own definition, independently of the library's conversion
    phi_def = g * np.where(n > 0, 2 * np.arctan(n / 2) / np.where(n > 0, n, 1), 1.0)
    np.testing.assert_allclose(np.asarray(rot.rotvec_from_g(jnp.asarray(g))), phi_def, rtol=1e-15, atol=1e-16)
    R = np.asarray(rot.rotation_from_g(jnp.asarray(g)))
    np.testing.assert_allclose(R, np.stack([np_expm_rotvec(p) for p in phi_def]), rtol=0, atol=5e-15)
    # g_from_rotvec inverts it
    np.testing.assert_allclose(np.asarray(rot.g_from_rotvec(jnp.asarray(phi_def))), g, rtol=1e-13, atol=1e-16)


def test_rotation_from_rotvec_equals_exponential():
    phi = np.concatenate([random_unit(20) * RNG.uniform(0, 2 * np.pi, (20, 1)), 1e-6 * random_unit(3),
                          [[0.0, 0.0, 0.0]]])
    np.testing.assert_allclose(np.asarray(rot.rotation_from_rotvec(jnp.asarray(phi))),
                               np.stack([np_expm_rotvec(p) for p in phi]), rtol=0, atol=5e-15)


def _fd(f, t, h):
    """Richardson-extrapolated central difference: O(h^4) truncation error."""
    d1 = (f(t + h) - f(t - h)) / (2 * h)
    d2 = (f(t + h / 2) - f(t - h / 2)) / h
    return (4 * d2 - d1) / 3


@pytest.mark.parametrize("k", range(6))
def test_G_maps_parameter_rate_to_angular_velocity(k):
    """skew(omega) = R_dot R^T with omega = G(g) g_dot, R_dot by finite differences of R(g(t))."""
    g0 = G_SAMPLES[k] if k < 5 else np.array([1.5, -2.0, 0.7])
    gdot = RNG.normal(size=3)
    Rf = lambda t: np.asarray(rot.rotation_from_g(jnp.asarray(g0 + t * gdot)))
    # h = 1e-3: truncation ~ h^4 |R'''''| ~ 1e-12, round-off ~ 1e-16 / h ~ 1e-13
    Rdot = _fd(Rf, 0.0, 1e-3)
    W = Rdot @ Rf(0.0).T
    np.testing.assert_allclose(W + W.T, 0.0, atol=1e-10)
    omega = np.asarray(rot.G_from_g(jnp.asarray(g0))) @ gdot
    np.testing.assert_allclose(0.5 * np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]), omega,
                               rtol=0, atol=1e-10 * max(1.0, np.linalg.norm(omega)))


def _H_paper_first_form(g, a, dg):
    """Delta G a = 2/(4 + g.g) (-(g.dg) G a + dg x a)   (paper, first line; numpy)."""
    c = 4.0 / (4.0 + g @ g)
    G = c * (np.eye(3) + 0.5 * np_skew(g))
    return 2.0 / (4.0 + g @ g) * (-(g @ dg) * (G @ a) + np.cross(dg, a))


def _H_paper_matrix(g, a):
    """H = -2/(4 + g.g) [(G a) outer g + a x]   (paper, second line; numpy)."""
    c = 4.0 / (4.0 + g @ g)
    G = c * (np.eye(3) + 0.5 * np_skew(g))
    return -2.0 / (4.0 + g @ g) * (np.outer(G @ a, g) + np_skew(a))


@pytest.mark.parametrize("k", range(8))
def test_H_is_derivative_of_G_times_a(k):
    g = G_SAMPLES[k] if k < 7 else np.zeros(3)
    a = RNG.normal(size=3)
    H = np.asarray(rot.H_from_g(jnp.asarray(g), jnp.asarray(a)))
    J = np.asarray(jax.jacfwd(lambda gg: rot.G_from_g(gg) @ jnp.asarray(a))(jnp.asarray(g)))
    np.testing.assert_allclose(H, J, rtol=0, atol=1e-15 * max(1.0, np.abs(J).max()) * 4)
    np.testing.assert_allclose(H, _H_paper_matrix(g, a), rtol=0, atol=1e-15)
    dg = RNG.normal(size=3)
    np.testing.assert_allclose(H @ dg, _H_paper_first_form(g, a, dg), rtol=0, atol=1e-15 * 8)


def test_compose_g_matches_matrix_product():
    ga, gb = random_g(300, max_angle=2.5), random_g(300, max_angle=2.5)
    Ra = np.stack([np_expm_rotvec(2 * np.arctan(np.linalg.norm(g) / 2) * g / np.linalg.norm(g)) for g in ga])
    Rb = np.stack([np_expm_rotvec(2 * np.arctan(np.linalg.norm(g) / 2) * g / np.linalg.norm(g)) for g in gb])
    Rab = Ra @ Rb
    # keep products away from pi, where their parameters blow up (cos(phi/2) > 0.1)
    keep = (np.trace(Rab, axis1=1, axis2=2) + 1) / 4 > 0.1**2
    assert keep.sum() > 100
    gab = np.asarray(rot.compose_g(jnp.asarray(ga[keep]), jnp.asarray(gb[keep])))
    np.testing.assert_allclose(np.asarray(rot.rotation_from_g(jnp.asarray(gab))), Rab[keep], rtol=0, atol=2e-14)


def test_g_rotation_round_trip():
    g = G_SAMPLES
    g2 = np.asarray(rot.g_from_rotation(rot.rotation_from_g(jnp.asarray(g))))
    # |g| = 2 tan(phi/2) is ill-conditioned as phi -> pi: error ~ eps (1 + |g|^2/4) |g|
    tol = 4e-15 * (1 + np.sum(g * g, 1, keepdims=True) / 4) * (1 + np.linalg.norm(g, axis=1, keepdims=True))
    assert np.all(np.abs(g2 - g) <= tol)


@pytest.mark.parametrize("angle", [0.0, 1e-10, 1e-5, 0.3, 1.0, 2.0, 3.0, np.pi - 1e-2, np.pi - 1e-3])
def test_rotvec_rotation_round_trip(angle):
    phi = angle * random_unit(8)
    R = np.stack([np_expm_rotvec(p) for p in phi])  # independent forward map
    phi2 = np.asarray(rot.rotvec_from_rotation(jnp.asarray(R)))
    # near pi the angle comes from the quaternion's small scalar part: error ~ eps / (pi - angle)
    tol = 4e-15 / max(np.pi - angle, 1e-3) * 10 + 1e-15
    np.testing.assert_allclose(phi2, phi, rtol=0, atol=tol)
    np.testing.assert_allclose(np.asarray(rot.rotation_from_rotvec(jnp.asarray(phi2))), R, rtol=0, atol=5e-15)


def np_euler123(a1, a2, a3):
    """R = Rx(a1) Ry(a2) Rz(a3), written out independently."""
    c1, s1, c2, s2, c3, s3 = np.cos(a1), np.sin(a1), np.cos(a2), np.sin(a2), np.cos(a3), np.sin(a3)
    Rx = np.array([[1, 0, 0], [0, c1, -s1], [0, s1, c1]])
    Ry = np.array([[c2, 0, s2], [0, 1, 0], [-s2, 0, c2]])
    Rz = np.array([[c3, -s3, 0], [s3, c3, 0], [0, 0, 1]])
    return Rx @ Ry @ Rz


def test_euler123_round_trip_against_numpy():
    a = np.stack([RNG.uniform(-np.pi, np.pi, 60), RNG.uniform(-np.pi / 2 + 1e-3, np.pi / 2 - 1e-3, 60),
                  RNG.uniform(-np.pi, np.pi, 60)], -1)
    R = np.stack([np_euler123(*ai) for ai in a])
    np.testing.assert_allclose(np.asarray(rot.rotation_from_euler123(jnp.asarray(a))), R, rtol=0, atol=1e-15 * 4)
    a2 = np.asarray(rot.euler123_from_rotation(jnp.asarray(R)))
    # a1, a3 lose precision like eps / cos(a2) near gimbal lock (|a2| up to pi/2 - 1e-3 here)
    assert np.all(np.abs(a2 - a) <= 1e-15 * 10 / np.cos(a[:, 1:2]))
    # Euler 1-2-3 of a single elementary rotation
    for i, Rk in enumerate([np_euler123(0.4, 0, 0), np_euler123(0, 0.4, 0), np_euler123(0, 0, 0.4)]):
        e = np.zeros(3)
        e[i] = 0.4
        np.testing.assert_allclose(np.asarray(rot.euler123_from_rotation(jnp.asarray(Rk))), e, atol=1e-15)


@pytest.mark.parametrize("size", [1e-12, 1e-9, 1e-6, 1e-3])
def test_rotation_delta_small_angle_precision(size):
    """R(g) - I keeps full relative precision entry by entry for tiny g.

    Exact: R - I = sin(phi) K + 2 sin^2(phi/2) K^2 (K = skew(n)); the diagonal entries are
    purely second order (~phi^2) and are lost entirely by computing R(g) and subtracting I.
    """
    for n in random_unit(5):
        g = size * n
        phi = 2 * np.arctan(size / 2)
        K = np_skew(n)
        skew_part, sym_part = np.sin(phi) * K, 2 * np.sin(phi / 2) ** 2 * (K @ K)
        exact = skew_part + sym_part
        dR = np.asarray(rot.rotation_delta_from_g(jnp.asarray(g)))
        # entrywise relative precision: off-diagonal entries ~ phi, diagonal ones ~ phi^2
        np.testing.assert_allclose(dR, exact, rtol=1e-15 * 4, atol=0)
        # the naive difference R(g) - I cannot resolve the diagonal (second-order) entries
        naive = np.asarray(rot.rotation_from_g(jnp.asarray(g))) - np.eye(3)
        if size <= 1e-9:
            assert np.abs(np.diag(naive) - np.diag(exact)).max() > 0.5 * np.abs(np.diag(exact)).max()


def test_batched_shapes():
    g = random_g(12).reshape(3, 4, 3)
    R = rot.rotation_from_g(jnp.asarray(g))
    assert R.shape == (3, 4, 3, 3)
    assert rot.G_from_g(jnp.asarray(g)).shape == (3, 4, 3, 3)
    np.testing.assert_allclose(np.asarray(rot.g_from_rotation(R)), g, rtol=1e-11, atol=1e-12)
    f = jax.jit(jax.vmap(rot.rotation_from_g))
    np.testing.assert_allclose(np.asarray(f(jnp.asarray(g.reshape(-1, 3)))), np.asarray(R).reshape(-1, 3, 3),
                               rtol=0, atol=1e-15)


def test_small_products_match_numpy():
    """jfvbeam.small's multiply-add products, skew, cross, R(g) - I and G(g) against numpy
    (batched, fused and plain), to round-off; ``products`` restores the setting."""
    from jfvbeam import small

    rng = np.random.default_rng(7)
    A, B = rng.normal(size=(4, 3, 3)), rng.normal(size=(4, 3, 2))
    v, w = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
    g = 0.7 * rng.normal(size=(4, 3))
    for fused in (True, False):
        with small.products(fused):
            assert small.FUSED == fused
            np.testing.assert_allclose(small.mv(A, v), np.einsum("nij,nj->ni", A, v), atol=1e-15)
            np.testing.assert_allclose(small.mtv(A, v), np.einsum("nji,nj->ni", A, v), atol=1e-15)
            np.testing.assert_allclose(small.mm(A, B), A @ B, atol=1e-15)
            np.testing.assert_allclose(small.mtm(A, B), np.swapaxes(A, 1, 2) @ B, atol=1e-15)
            np.testing.assert_allclose(small.mv(small.skew(v), w), np.cross(v, w), atol=1e-15)
            np.testing.assert_allclose(small.cross(v, w), np.cross(v, w), atol=1e-15)
            R = np.stack([expm(np.cross(np.eye(3), 2 * np.arctan(np.linalg.norm(x) / 2) * x / np.linalg.norm(x)))
                          for x in g])
            np.testing.assert_allclose(np.eye(3) + small.rotation_delta(g), R, atol=1e-14)
            np.testing.assert_allclose(small.G(g), _rot.G_from_g(g), atol=1e-15)
    assert small.FUSED


def test_picks_and_the_element_last_skew_and_cross():
    """``small.pick`` along any axis is numpy's ``take``; the element-last kernel's skew and
    cross (components on axis -2, elements last) against numpy's cross product."""
    from jfvbeam import small
    from jfvbeam.elements import beam3_batched as bb

    rng = np.random.default_rng(11)
    x = rng.normal(size=(2, 3, 4))
    idx = np.array([[2, 0], [1, 1]])
    for axis in (0, 1, 2, -1, -2):
        k = idx % x.shape[axis]
        np.testing.assert_array_equal(small.pick(jnp.asarray(x), k, axis), np.take(x, k, axis=axis))
    v, w = rng.normal(size=(2, 3, 5)), rng.normal(size=(2, 3, 5))  # (points, xyz, elements)
    ref = np.cross(v, w, axis=1)
    np.testing.assert_allclose(bb._cross(v, w), ref, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.einsum("pije,pje->pie", bb._skew(v), w), ref, rtol=0, atol=1e-15)
    g = 0.8 * v
    np.testing.assert_allclose(bb._c(g), 4.0 / (4.0 + np.sum(g * g, axis=1)), rtol=4.5e-16, atol=0)
