"""Linear buckling of a cantilever column (paper, "Euler Critical Load").

One element, equally spaced nodes, axial compressive reference load (tip force -1 along the
axis).  In one bending plane (deflection v, rotation phi, bending stiffness EI, shear
stiffness GA, compression P) the linearised FV equations of the free nodes 2 and 3 are the
paper's Eq. 14 (A D Psi) plus the prestress terms of the arm matrix: with the axial force
t0 = -P e1, the transverse section force in the global frame is GA gamma_J - P phi_J (the
prestress turned by the section rotation) and each arm term (p_J - x_i) x t_J gains
P (v_J - v_i).  Writing gamma_J = N'_Ji v_i - N_Ji phi_i, kappa_J = N'_Ji phi_i at
xi_J = -+1/sqrt(3) (N' = (2/l) dN/dxi), the 4x4 determinant is, with
Lambda = P (1 + P/GA) l^2 / EI,

    det = (4 GA^2 / (27 l^4)) (EI/l^2)^2 (Lambda^2 - 60 Lambda + 144)

(worked out symbolically; every entry depends on P and GA only through P (1 + P/GA)).  So the
load factors satisfy

    P (1 + P/GA) = 6 (5 -+ sqrt(21)) EI / l^2,

the paper's Eq. 16 in the shear-rigid limit GA -> inf.  Each Lambda also has a negative root
P = -(GA + P+) (a tension load factor).  The continuum Reissner column has the same shear
correction, P (1 + P/GA) = pi^2 EI / (4 l^2).
"""

import numpy as np
import pytest

import jfvbeam as jf

L = 2.0
EA, GA2, GA3, GJ, EI2, EI3 = 1.0e7, 4.0e4, 2.5e4, 1.0e3, 3.0e3, 1.5e3
LAM = 6 * (5 - np.sqrt(21)), 6 * (5 + np.sqrt(21))


def fv_roots(EI, GA, lam):
    """Both roots P of P (1 + P/GA) = lam EI / l^2."""
    c = lam * EI / L**2
    Pp = 2 * c / (1 + np.sqrt(1 + 4 * c / GA))  # = GA/2 (sqrt(1 + 4c/GA) - 1), cancellation-free
    return Pp, -GA - Pp


def cantilever(n, sec, direction=(1.0, 0, 0), frame=None):
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    b = jf.ModelBuilder()
    ids = b.add_beam_line("col", (0.3, -0.2, 0.1), np.array([0.3, -0.2, 0.1]) + L * d, n, sec, orientation=frame)
    b.add_clamp(ids[0])
    b.add_force(ids[-1], force=-d, load_id="tip")
    m, p = b.build()
    return m, p, ids


def with_stiffness(p, **kw):
    c = dict(EA=EA, GA2=GA2, GA3=GA3, GJ=GJ, EI2=EI2, EI3=EI3)
    c.update(kw)
    D = jf.stiffness_from_constants(*c.values())
    return p._replace(beams=p.beams._replace(stiffness=np.broadcast_to(D, p.beams.stiffness.shape)))


@pytest.fixture(scope="module")
def one_element():
    return cantilever(1, jf.Section.from_constants(EA, GA2, GA3, GJ, EI2, EI3))


def plane_of(mode):
    """'xz' (w, phi2: bending about e2) or 'xy' (v, phi3: bending about e3)."""
    a = np.abs(mode)
    return "xz" if a[:, [2, 4]].max() > 1e3 * a[:, [1, 5]].max() else (
        "xy" if a[:, [1, 5]].max() > 1e3 * a[:, [2, 4]].max() else "mixed")


def test_one_element_both_roots_both_planes(one_element):
    m, p, ids = one_element
    r = jf.solve_buckling(m, p)
    lf, modes = r.load_factors, r.modes
    expected = {"xz": [fv_roots(EI2, GA3, lam) for lam in LAM], "xy": [fv_roots(EI3, GA2, lam) for lam in LAM]}
    pos = np.flatnonzero(lf > 0)
    assert len(pos) == 4
    print("\none element, finite shear stiffness:")
    for plane in ("xz", "xy"):
        got = sorted(lf[k] for k in pos if plane_of(modes[k]) == plane)
        want = [e[0] for e in expected[plane]]
        rel = np.abs(np.array(got) / np.array(want) - 1)
        print(f"  plane {plane}: load factors {got[0]:.10f}, {got[1]:.10f}; "
              f"P(1+P/GA) formula {want[0]:.10f}, {want[1]:.10f}; rel. err {rel.max():.1e}")
        assert rel.max() < 1e-9
        # the tension roots -(GA + P+) of the same quadratics
        neg = sorted((lf[k] for k in range(len(lf)) if lf[k] < 0 and plane_of(modes[k]) == plane), reverse=True)
        wantn = [e[1] for e in expected[plane]]
        np.testing.assert_allclose(neg, wantn, rtol=1e-9)
    assert r.critical == pytest.approx(expected["xy"][0][0], rel=1e-9)
    # shear matters here: the shear-rigid value is clearly different
    assert abs(r.critical / (LAM[0] * EI3 / L**2) - 1) > 1e-2


def test_one_element_shear_rigid_limit_is_eq16(one_element):
    """As GA grows the load factors tend to Eq. 16, the deviation falling like P/GA.

    (GA is kept <= 1e7: the eigenvalues' round-off grows like eps GA l^2/EI, ~1e-7 at GA = 1e9.)"""
    m, p, ids = one_element
    eq16 = np.sort([lam * EI / L**2 for lam in LAM for EI in (EI2, EI3)])
    print()
    for GA in (1e5, 1e6, 1e7):
        r = jf.solve_buckling(m, with_stiffness(p, GA2=GA, GA3=GA))
        pos = np.sort(r.load_factors[r.load_factors > 0])
        fv = np.sort([fv_roots(EI, GA, lam)[0] for lam in LAM for EI in (EI2, EI3)])
        # round-off ~ 1e-7 GA / 1e9 (docstring): 1e-9 up to GA = 1e6, three times it above
        np.testing.assert_allclose(pos, fv, rtol=max(1e-9, 3e-16 * GA))
        dev = 1 - pos / eq16
        # first order in 1/GA: P = c - c^2/GA + ..., c = lam EI / l^2
        np.testing.assert_allclose(dev * GA / eq16, 1.0, rtol=3 * eq16.max() / GA)
        print(f"GA = {GA:.0e}: lowest load factor {pos[0]:.8f}, Eq. 16 {eq16[0]:.8f}, "
              f"relative deviation {dev[0]:.2e} (P/GA = {eq16[0] / GA:.2e})")
    exact = np.pi**2 * EI3 / (4 * L**2)
    err_exact = eq16[0] / exact - 1
    err_fv = (eq16[0] - exact) / eq16[0]
    print(f"Eq. 16: P_fv = {eq16[0]:.6f} N, pi^2 EI/4l^2 = {exact:.6f} N; error {100 * err_exact:.3f}% of "
          f"the exact value, {100 * err_fv:.3f}% of the FV value (the paper's 1.48%)")
    assert round(100 * err_fv, 2) == 1.48 and round(100 * err_exact, 2) == 1.51


GA_RIGID = 1e7  # shear correction P/GA ~ 1e-4, accounted for below; round-off ~ eps GA l^2 / EI


def continuum(EI, GA):
    """Lowest root of P (1 + P/GA) = pi^2 EI / (4 l^2) (Reissner column, dead axial load)."""
    c = np.pi**2 * EI / (4 * L**2)
    return 2 * c / (1 + np.sqrt(1 + 4 * c / GA))


@pytest.fixture(scope="module")
def four_elements():
    sec = jf.Section.from_constants(EA, GA_RIGID, GA_RIGID, GJ, EI2, EI3)
    return cantilever(4, sec)


def test_four_elements_euler_load(four_elements):
    m, p, ids = four_elements
    r = jf.solve_buckling(m, p)
    print("\nfour elements, GA = 1e7:")
    for EI, plane in ((EI3, "xy"), (EI2, "xz")):
        got = min(r.load_factors[k] for k in range(len(r.load_factors))
                  if r.load_factors[k] > 0 and plane_of(r.modes[k]) == plane)
        euler = np.pi**2 * EI / (4 * L**2)
        err = got / euler - 1
        err_c = got / continuum(EI, GA_RIGID) - 1
        print(f"  plane {plane}: P = {got:.6f} N, pi^2 EI/4l^2 = {euler:.6f} N, error {100 * err:+.4f}%; "
              f"against the shear-corrected continuum {100 * err_c:+.4f}%")
        assert abs(err) < 5e-4 and abs(err_c) < 5e-4
        assert err_c > 0  # the FV column is stiffer than the continuum (as with one element)
    assert r.critical == pytest.approx(np.pi**2 * EI3 / (4 * L**2), rel=5e-4)


def test_rotated_copy_same_loads(four_elements):
    """The same column along an arbitrary direction, node frames turned with it.

    With the realistic shear stiffnesses (GA l^2/EI ~ 50): the load factors' round-off grows
    with that stiffness ratio (even a 90-degree turn about z, an exact permutation of the
    axes, changes them by ~1e-9 relative at GA = 1e7, ~1e-11 at GA = 1e5), so the comparison
    is made where round-off allows 1e-10."""
    m, p, ids = four_elements
    r0 = jf.solve_buckling(m, with_stiffness(p))  # same topology, the shear-flexible law
    rng = np.random.default_rng(5)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    Q *= np.sign(np.linalg.det(Q))
    sec = jf.Section.from_constants(EA, GA2, GA3, GJ, EI2, EI3)
    m2, p2, ids2 = cantilever(4, sec, direction=Q[:, 0], frame=Q)
    np.testing.assert_allclose(np.asarray(p2.beams.orientation), np.broadcast_to(Q, (4, 2, 3, 3)), atol=1e-14)
    r2 = jf.solve_buckling(m2, p2)
    k = 8
    rel = np.abs(r2.load_factors[:k] / r0.load_factors[:k] - 1).max()
    print(f"\nrotated copy: largest relative difference of the first {k} load factors {rel:.1e}")
    assert rel < 1e-10
    # modes rotate with the beam: the displacement amplitude |u| of each node is unchanged
    for j in range(2):
        a0 = np.linalg.norm(r0.modes[j][:, :3], axis=1)
        a2 = np.linalg.norm(r2.modes[j][:, :3], axis=1)
        np.testing.assert_allclose(a2 / a2.max(), a0 / a0.max(), atol=1e-8)
