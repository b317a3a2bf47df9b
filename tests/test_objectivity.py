"""Objectivity (frame indifference) of the FV beam, at element and at model level.

Element level (jfvbeam.elements.beam3.residual, the forces the element exerts on its three
nodes, moments about the nodes): a curved element with offsets, arbitrary node and section
frames, a fully coupled law and, optionally, a prestress.  Q is a 2 rad rotation about a
random axis, c a translation.

1. A rigid motion of the whole element from its stress-free reference (u_i = (Q - I) x_i + c,
   every node turned by Q, i.e. g_i = g(Q)) gives zero residual; with a prestress, the
   prestress forces rotated by Q.
2. Superposing Q on a deformed state (reference rotated by Q and moved by c, increment
   u -> Q u, g -> Q g) rotates the residual by Q and leaves the section strains unchanged.
3. A deformed state used as the new reference (updated Lagrangian) reproduces the residual
   of that state, and a rigid increment from it rotates its residual by Q.

Model level: a cantilever built along an arbitrary direction (node frames turned with it)
gives the rotated solution of the x-aligned one, linear and nonlinear.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jfvbeam as jf
from jfvbeam import rotations as rot
from jfvbeam.elements import beam3

EA = 1.0e7
residual = jax.jit(beam3.residual)


def random_rotation(rng, angle=None):
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    a = rng.uniform(0.2, 1.0) if angle is None else angle
    return np.asarray(rot.rotation_from_rotvec(jnp.asarray(a * n))), a * n


def coupled_law(rng):
    d = np.array([EA, 2e6, 1.5e6, 1e4, 2e4, 3e4])
    Qm, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    K = Qm @ np.diag(rng.uniform(0.2, 1.8, 6)) @ Qm.T
    s = 1 / np.sqrt(np.diag(K))
    W = np.diag(np.sqrt(d))
    D = W @ (s[:, None] * K * s[None, :]) @ W
    return 0.5 * (D + D.T)


def element(prestress=False, seed=11):
    """A curved, offset element in its stress-free reference (or with a prestress)."""
    rng = np.random.default_rng(seed)
    x = np.array([[0.0, 0.0, 0.0], [0.52, 0.09, 0.03], [1.0, 0.06, 0.16]])
    R = np.stack([random_rotation(rng)[0] for _ in range(3)])
    f = 0.04 * rng.normal(size=(3, 3))
    p0 = x + np.einsum("kij,kj->ki", R, f)
    tang = beam3.DN_EVAL @ p0
    frames = []
    for t in tang:  # e1 along the tangent, e2/e3 turned arbitrarily about it
        e1 = t / np.linalg.norm(t)
        e2 = np.cross([0.3, 0.1, 1.0], e1)
        e2 /= np.linalg.norm(e2)
        Rf = np.stack([e1, e2, np.cross(e1, e2)], 1)
        c, s = np.cos(0.6), np.sin(0.6)
        frames.append(Rf @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]]))
    ds = np.asarray(beam3.ds_dxi(jnp.asarray(x), jnp.asarray(R), jnp.asarray(f)))
    D = np.stack([coupled_law(rng), coupled_law(rng)])
    pre = np.zeros((2, 6))
    if prestress:
        pre = rng.normal(size=(2, 6)) * np.array([1e4, 3e3, 3e3, 1e2, 2e2, 2e2])
    return beam3.BeamData(
        x_ref=jnp.asarray(x), R_ref=jnp.asarray(R), offset=jnp.asarray(f), sec_R_ref=jnp.asarray(np.stack(frames)),
        sec_eps_ref=jnp.zeros((2, 3)), sec_kap_ref=jnp.zeros((2, 3)),
        dN=jnp.asarray(beam3.DN_EVAL / ds[:, None]), D=jnp.asarray(D), prestress=jnp.asarray(pre))


def rot6(Q, r):
    """Rotate the forces and moments (k, 6) by Q."""
    r = np.asarray(r)
    return np.concatenate([r[:, :3] @ Q.T, r[:, 3:] @ Q.T], 1)


RNG = np.random.default_rng(2024)
Q, PHI_Q = random_rotation(RNG, angle=2.0)
C_SHIFT = np.array([0.7, -1.3, 0.4])
G_Q = np.asarray(rot.g_from_rotvec(jnp.asarray(PHI_Q)))


def rigid_increment(d, Q=Q, c=C_SHIFT):
    x = np.asarray(d.x_ref)
    u = x @ Q.T - x + c
    return jnp.asarray(np.concatenate([u, np.tile(rot.g_from_rotation(jnp.asarray(Q)), (3, 1))], 1))


def deformation(seed=3):
    rng = np.random.default_rng(seed)
    return jnp.asarray(np.concatenate([0.03 * rng.normal(size=(3, 3)), 0.25 * rng.normal(size=(3, 3))], 1))


# round-off floor of the residual: strains are O(1e-16) relative to |p'| ~ 1 and enter times
# EA, so |r| ~ EA * 1e-16 (x a few): observed 4e-16 EA - 1e-15 EA; tolerance 1e-14 EA.
TOL = 1e-14 * EA


@pytest.mark.parametrize("prestress", [False, True])
def test_rigid_motion_of_reference_state(prestress):
    d = element(prestress)
    r0, s0 = residual(jnp.zeros((3, 6)), d)
    if not prestress:
        assert np.abs(np.asarray(r0)).max() == 0.0
    else:
        assert np.abs(np.asarray(r0)).max() > 1e3
    np.testing.assert_allclose(np.asarray(rot.g_from_rotation(jnp.asarray(Q))), G_Q, rtol=1e-14)
    r, s = residual(rigid_increment(d), d)
    err = np.abs(np.asarray(r) - rot6(Q, r0)).max()
    print(f"\nrigid motion (2 rad, prestress={prestress}): residual error {err:.2e} N (EA = {EA:.0e} N)")
    assert err < TOL
    assert np.abs(np.asarray(s.psi) - np.asarray(s0.psi)).max() < 1e-15 * 100
    np.testing.assert_allclose(np.asarray(s.R), Q @ np.asarray(s0.R), atol=1e-14)
    np.testing.assert_allclose(np.asarray(s.position), np.asarray(s0.position) @ Q.T + C_SHIFT, atol=1e-14)


def rotated_reference(d, Q=Q, c=C_SHIFT):
    return d._replace(x_ref=d.x_ref @ Q.T + c, R_ref=jnp.einsum("ij,kjl->kil", Q, d.R_ref),
                      sec_R_ref=jnp.einsum("ij,kjl->kil", Q, d.sec_R_ref))


@pytest.mark.parametrize("prestress", [False, True])
def test_superposed_rotation_rotates_residual(prestress):
    d = element(prestress)
    q = deformation()
    r, s = residual(q, d)
    qQ = jnp.concatenate([q[:, :3] @ Q.T, q[:, 3:] @ Q.T], 1)
    rQ, sQ = residual(qQ, rotated_reference(d))
    scale = np.abs(np.asarray(r)).max()
    err = np.abs(np.asarray(rQ) - rot6(Q, r)).max()
    print(f"\nsuperposed rotation: |r| = {scale:.2e}, error {err:.2e} N")
    assert scale > 1e4  # a genuinely deformed state
    assert err < TOL + 1e-14 * scale
    np.testing.assert_allclose(np.asarray(sQ.psi), np.asarray(s.psi), rtol=0, atol=1e-14)
    np.testing.assert_allclose(np.asarray(sQ.theta_local), np.asarray(s.theta_local), rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(np.asarray(sQ.R), Q @ np.asarray(s.R), atol=1e-14)
    np.testing.assert_allclose(np.asarray(sQ.position), np.asarray(s.position) @ Q.T + C_SHIFT, atol=1e-14)


def as_reference(d, q, s):
    """The configuration d + q as the new reference (what the static solver does per step)."""
    q = np.asarray(q)
    Rn = np.asarray(rot.rotation_from_g(jnp.asarray(q[:, 3:]))) @ np.asarray(d.R_ref)
    return d._replace(x_ref=d.x_ref + q[:, :3], R_ref=jnp.asarray(Rn), sec_R_ref=s.R, sec_eps_ref=s.psi[:, :3],
                      sec_kap_ref=s.psi[:, 3:])


@pytest.mark.parametrize("prestress", [False, True])
def test_deformed_state_as_reference(prestress):
    d = element(prestress)
    q = deformation(seed=8)
    r, s = residual(q, d)
    d2 = as_reference(d, q, s)
    # the updated reference reproduces the state it was taken from
    r2, s2 = residual(jnp.zeros((3, 6)), d2)
    scale = np.abs(np.asarray(r)).max()
    err_ref = np.abs(np.asarray(r2) - np.asarray(r)).max()
    np.testing.assert_allclose(np.asarray(s2.psi), np.asarray(s.psi), rtol=0, atol=1e-14)
    np.testing.assert_allclose(np.asarray(s2.position), np.asarray(s.position), rtol=0, atol=1e-14)
    # a rigid increment from the deformed reference rotates its residual
    r3, s3 = residual(rigid_increment(d2), d2)
    err = np.abs(np.asarray(r3) - rot6(Q, r2)).max()
    print(f"\ndeformed reference: |r| = {scale:.2e}; reproduces the state to {err_ref:.2e} N; "
          f"rigid increment error {err:.2e} N")
    assert err_ref < TOL + 1e-14 * scale
    assert err < TOL + 1e-14 * scale
    np.testing.assert_allclose(np.asarray(s3.psi), np.asarray(s2.psi), rtol=0, atol=1e-14)


# --- model level ---------------------------------------------------------------------------

LM = 1.2
SEC = jf.Section.from_constants(5e6, 4e5, 3e5, 2e3, 4e3, 2.5e3, elastic_centre=(0.01, -0.02),
                                shear_centre=(-0.015, 0.01))
F_TIP = np.array([40.0, -300.0, 500.0])
C_TIP = np.array([250.0, -600.0, 900.0])
Q_M, _ = random_rotation(np.random.default_rng(77), angle=1.9)
START_B = np.array([2.0, -1.0, 0.5])


@pytest.fixture(scope="module")
def pair():
    b = jf.ModelBuilder()
    a = b.add_beam_line("A", (0, 0, 0), (LM, 0, 0), 3, SEC)
    c = b.add_beam_line("B", START_B, START_B + LM * Q_M[:, 0], 3, SEC, orientation=Q_M)
    for ids in (a, c):
        b.add_clamp(ids[0])
    b.add_force(a[-1], force=F_TIP, couple=C_TIP, load_id="A")
    b.add_force(c[-1], force=Q_M @ F_TIP, couple=Q_M @ C_TIP, load_id="B")
    m, p = b.build()
    eA = [m.beam(("A", "beam", j)) for j in range(3)]
    eB = [m.beam(("B", "beam", j)) for j in range(3)]
    np.testing.assert_allclose(np.asarray(p.beams.orientation)[eB], Q_M @ np.asarray(p.beams.orientation)[eA],
                               atol=1e-14)
    return m, p, a, c, eA, eB


def check_rotated(sol, m, a, c, eA, eB, tol):
    iA, iB = [m.node(i) for i in a], [m.node(i) for i in c]
    scale = np.abs(sol.displacement[iA]).max()
    s = sol.sections
    fs = np.abs(s.force[eA]).max() + np.abs(s.moment[eA]).max() / LM
    errs = {
        "displacement": np.abs(sol.displacement[iB] - sol.displacement[iA] @ Q_M.T).max() / scale,
        "rotation": np.abs(sol.rotation[iB] - np.einsum("ij,njk->nik", Q_M, sol.rotation[iA])).max(),
        "rotation vector": np.abs(sol.rotation_vector[iB] - sol.rotation_vector[iA] @ Q_M.T).max(),
        "section force": np.abs(s.force[eB] - s.force[eA] @ Q_M.T).max() / fs,
        "section moment": np.abs(s.moment[eB] - s.moment[eA] @ Q_M.T).max() / (fs * LM),
        "local forces": np.abs(np.concatenate([s.force_local[eB] - s.force_local[eA],
                                               (s.moment_local[eB] - s.moment_local[eA]) / LM], -1)).max() / fs,
        "strain": np.abs(s.strain[eB] - s.strain[eA]).max() / np.abs(s.strain[eA]).max(),
        "section position": np.abs(s.position[eB] - (s.position[eA] @ Q_M.T + START_B)).max() / scale,
        "reaction": np.abs(sol.reactions[c[0]] - rot6(Q_M, sol.reactions[a[0]][None])[0]).max() / (fs * LM),
    }
    print("\n" + ", ".join(f"{k} {v:.1e}" for k, v in errs.items()))
    bad = {k: v for k, v in errs.items() if not v < tol}
    assert not bad, bad


def test_model_rotated_cantilever_linear(pair):
    m, p, a, c, eA, eB = pair
    # exact up to round-off; the rotated copy's stiffness is assembled from rotated geometry,
    # whose round-off (~1e-16 relative) is amplified by the conditioning (observed ~1e-12)
    check_rotated(jf.solve_linear_static(m, p), m, a, c, eA, eB, tol=1e-11)


def test_model_rotated_cantilever_nonlinear(pair):
    m, p, a, c, eA, eB = pair
    k = 2.0
    p = jf.set_load(m, p, "A", force=k * F_TIP, couple=k * C_TIP)
    p = jf.set_load(m, p, "B", force=k * Q_M @ F_TIP, couple=k * Q_M @ C_TIP)
    sol = jf.solve_static(m, p, steps=4)
    tip_rot = np.linalg.norm(sol.node_rotation_vector(a[-1]))
    print(f"\ntip rotation {tip_rot:.2f} rad")
    assert tip_rot > 0.8
    # Newton (rtol 1e-10 on the scaled residual) converges both copies alike: observed ~1e-13
    check_rotated(sol, m, a, c, eA, eB, tol=1e-11)
