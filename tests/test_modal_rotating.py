"""Modes of rotating blades: rotating-frame linearisation, Southwell form, Campbell tracking.

References (independent of the library):
* rigid flapping / lagging about a hinge at offset ``e`` (exact rigid-body dynamics in the
  rotating frame): flap ``nu^2 = Omega^2 (I_zz - I_xx + e S) / I_yy``, lag
  ``nu^2 = Omega^2 e S / I_zz``, with the blade's inertia ``I`` about the hinge and
  ``S = int m (r - e) dr`` (references.md; Bramwell, *Helicopter Dynamics*, ch. 6; the
  ``I_zz - I_xx`` term is the sections' rotary inertia, 1 for a slender blade with e = 0,
  i.e. the textbook Southwell coefficient K = 1 of the articulated blade);
* elastic flap and lag of a uniform rotating Euler-Bernoulli beam,
  ``EI w'''' - (T w')' - c m Omega^2 w = m omega^2 w`` with ``T = m Omega^2 (R^2 - r^2) / 2``
  (c = 0 flap, 1 lag), solved here by Chebyshev collocation (numpy/scipy, 24 points; 1e-7 accurate);
* the Southwell coefficient of the first cantilever flap mode for Omega -> 0 by Rayleigh's
  quotient with the non-rotating mode shape, ``K = int T phi'^2 / (Omega^2 int m phi^2)``
  (1.193 for e = 0, the value commonly tabulated for the first flap mode of a uniform
  cantilever blade; computed here by quadrature).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

import jfvbeam as jf
from jfvbeam.analyses.campbell import campbell, mac

L, M_LIN, EI, EI_LAG = 5.0, 10.0, 1e4, 4e4  # flap (about e2 -> motion along z) and lag stiffness
J_SEC = np.diag([1e-3, 5e-4, 5e-4])
EA = GA = 1e10  # practically inextensible and shear-rigid, as the references assume (stiffer
# makes the eigenproblem's round-off, ~ eps K_axial / M, visible in the bending frequencies)


def blade(root, e=0.0, n=8, inertia="consistent"):
    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(EA, GA, GA, 1e5, EI, EI_LAG,
                                    mass=jf.MassProperties(M_LIN, (0.0, 0.0), J_SEC))
    ids = b.add_beam_line("b", (e, 0.0, 0.0), (e + L, 0.0, 0.0), n, sec)
    if root == "clamped":
        b.add_clamp(ids[0])
    elif root == "flap":  # hinge axis y: flapping out of the rotor plane (z)
        b.add_revolute_hinge("hinge", ids[0], None, axis=(0.0, 1.0, 0.0))
    else:  # lag hinge, axis z (parallel to the rotor shaft)
        b.add_revolute_hinge("hinge", ids[0], None, axis=(0.0, 0.0, 1.0))
    return b.build(beam_inertia=inertia), ids


def rotating_modes(model, params, omega, n_modes=6, steady=True):
    p = jf.with_rotating_frame(params, (0.0, 0.0, omega))
    st = jf.solve_static(model, p) if steady else None
    return jf.solve_modes(model, p, st, n_modes=n_modes), st


def cheb(n):
    x = np.cos(np.pi * np.arange(n + 1) / n)
    c = np.r_[2.0, np.ones(n - 1), 2.0] * (-1.0) ** np.arange(n + 1)
    X = np.tile(x, (n + 1, 1)).T
    D = np.outer(c, 1 / c) / (X - X.T + np.eye(n + 1))
    return D - np.diag(D.sum(1)), x


def reference_frequencies(omega, e, root, lag, k=4, n=24):
    """rad/s of the rotating uniform Euler-Bernoulli beam by Chebyshev collocation."""
    D, x = cheb(n)
    r = e + (x + 1) * L / 2
    Dr = D * 2 / L
    T = M_LIN * omega**2 * ((e + L) ** 2 - r**2) / 2
    A = (EI_LAG if lag else EI) * np.linalg.matrix_power(Dr, 4) - Dr @ np.diag(T) @ Dr - (M_LIN * omega**2 if lag else 0.0) * np.eye(n + 1)
    B = M_LIN * np.eye(n + 1)
    D2, D3 = Dr @ Dr, Dr @ Dr @ Dr
    root_rows = [np.eye(n + 1)[n], Dr[n] if root == "clamped" else D2[n]]
    bc = {0: D2[0], 1: D3[0], n - 1: root_rows[0], n: root_rows[1]}
    for i, row in bc.items():
        A[i], B[i] = row, 0.0
    lam = scipy.linalg.eigvals(A, B)
    lam = np.sort(lam[np.isfinite(lam)].real)
    return np.sqrt(lam[lam > 1e-9][:k])


def test_reference_solver_is_right_at_rest():
    """The collocation reference reproduces beta L = 1.8751, 4.6941, 7.8548 at Omega = 0."""
    w = reference_frequencies(0.0, 0.0, "clamped", False, k=3)
    np.testing.assert_allclose(w / np.sqrt(EI / (M_LIN * L**4)), np.array([1.875104069, 4.694091133, 7.854757438]) ** 2,
                               rtol=2e-7)  # round-off of the 4th-order collocation matrix


@pytest.mark.parametrize("e", [0.0, 0.5])
def test_articulated_rigid_blade_flap_and_lag(e):
    """A rigid blade (one body: mass m L, centre at mid-span) on a flap or a lag hinge at
    offset e: the exact rigid-body frequencies.  With e = 0 the flap frequency is the rotor
    speed (K = 1) up to the sections' rotary inertia; the lag frequency vanishes."""
    I_xx = J_SEC[0, 0] * L
    I_yy = M_LIN * L**3 / 3 + J_SEC[1, 1] * L
    I_zz = M_LIN * L**3 / 3 + J_SEC[2, 2] * L
    S = M_LIN * L**2 / 2
    J_cm = np.diag([I_xx, I_yy - M_LIN * L**3 / 4, I_zz - M_LIN * L**3 / 4])
    for root, axis, nu2 in (("flap", (0.0, 1.0, 0.0), (I_zz - I_xx + e * S) / I_yy), ("lag", (0.0, 0.0, 1.0), e * S / I_zz)):
        b = jf.ModelBuilder()
        b.add_node("hub", (e, 0.0, 0.0))
        b.add_body("hub", M_LIN * L, centre=(L / 2, 0.0, 0.0), inertia=J_cm)
        b.add_revolute_hinge("hinge", "hub", None, axis=axis)
        model, params = b.build()
        for om in (10.0, 40.0):
            # e = 0 lag: neutral about the shaft, the static problem is singular; the
            # undeformed state is the equilibrium of the rigid body anyway
            res, _ = rotating_modes(model, params, om, n_modes=1, steady=nu2 > 0)
            got = res.frequencies[0] * 2 * np.pi
            print(f"rigid {root} e={e} Omega={om}: nu/Omega = {got / om:.12f}, exact {np.sqrt(nu2):.12f}")
            if nu2 == 0.0:  # e = 0 lag: a neutral (zero-frequency) mode
                assert got < 1e-6 * om
            else:
                assert abs(got / (np.sqrt(nu2) * om) - 1) < 1e-12


def test_loaded_hinge_away_from_its_node_adds_geometric_stiffness():
    """A rigid blade whose node sits 0.25 m out along the blade but whose flap hinge is on
    the shaft (e = 0): the hinge reaction (the centrifugal force) acts at an offset from the
    node, and its geometric stiffness comes from the static multipliers.  Exact:
    nu^2 = Omega^2 (I_spin - I_blade) / I_flap about the hinge."""
    m, a = M_LIN * L, 0.25
    J_cm = np.diag([J_SEC[0, 0] * L, m * L**2 / 12, m * L**2 / 12])
    b = jf.ModelBuilder()
    b.add_node("root", (a, 0.0, 0.0))
    b.add_body("root", m, centre=(L / 2, 0.0, 0.0), inertia=J_cm)
    b.add_revolute_hinge("hinge", "root", None, position=(0.0, 0.0, 0.0), axis=(0.0, 1.0, 0.0))
    model, params = b.build()
    res, st = rotating_modes(model, params, 20.0, n_modes=1)
    I_flap = m * L**2 / 12 + m * (a + L / 2) ** 2
    nu = 20.0 * np.sqrt((I_flap - J_cm[0, 0]) / I_flap)
    print(f"hinge off its node: nu/Omega = {res.frequencies[0] * 2 * np.pi / 20:.12f}, exact {nu / 20:.12f}")
    assert abs(res.frequencies[0] * 2 * np.pi / nu - 1) < 1e-12
    # the hinge pulls the blade inwards with the centrifugal force
    np.testing.assert_allclose(st.joint_reactions["hinge"][:3], [-m * 400.0 * (a + L / 2), 0.0, 0.0], rtol=1e-12)
    with pytest.warns(UserWarning, match="no joint multipliers"):
        jf.solve_modes(model, jf.with_rotating_frame(params, (0.0, 0.0, 20.0)), st.state, n_modes=1)


@pytest.mark.parametrize("inertia", ["consistent", "lumped"])
@pytest.mark.parametrize("e", [0.0, 0.5])
def test_articulated_elastic_blade_against_collocation(inertia, e):
    """Elastic blades on a flap hinge and on a lag hinge at offset e (8 elements): the first
    two flap (resp. lag) frequencies against the collocation reference with a pinned root.
    The first flap mode of the e = 0 blade is the rigid flapping at nu = Omega (K = 1)."""
    for root, lab, lag in (("flap", "bending-3", False), ("lag", "bending-2", True)):
        if lag and e == 0.0:  # neutral about the shaft: no unique steady state (singular statics)
            continue
        (model, params), _ = blade(root, e, n=8, inertia=inertia)
        for om in (10.0, 40.0):
            res, _ = rotating_modes(model, params, om, n_modes=6)
            w = np.sort(res.frequencies[np.array([x == lab for x in res.labels])] * 2 * np.pi)
            w = w[w > 1e-3 * om][:2]  # e = 0 lag hinge: drop the neutral rigid lag mode (nu = 0)
            ref = reference_frequencies(om, e, "hinged", lag, 2)
            print(f"{inertia} {root} e={e} Omega={om}: {w / om} ref {ref / om} rel. err {w / ref - 1}")
            tol = (1e-4, 5e-5) if inertia == "consistent" else (1e-4, 2e-3)  # lumped: coarser second mode
            assert abs(w[0] / ref[0] - 1) < tol[0] and abs(w[1] / ref[1] - 1) < tol[1]


@pytest.fixture(scope="module")
def clamped_blade():
    return blade("clamped", 0.0, n=8)


@pytest.fixture(scope="module")
def hinged_blade():
    return blade("flap", 0.0, n=8)


@pytest.mark.parametrize("om", [0.0, 5.0, 20.0, 60.0])
def test_clamped_blade_flap_and_lag_against_collocation(clamped_blade, om):
    """First three flap and lag frequencies of the rotating cantilever (8 elements) agree
    with the collocation reference within the discretisation error."""
    (model, params), _ = clamped_blade
    res, _ = rotating_modes(model, params, om, n_modes=9)
    w = res.frequencies * 2 * np.pi
    flap = np.sort(w[np.array([lab == "bending-3" for lab in res.labels])])[:3]
    lag = np.sort(w[np.array([lab == "bending-2" for lab in res.labels])])[:3]
    ref_f = reference_frequencies(om, 0.0, "clamped", False, 3)
    ref_l = reference_frequencies(om, 0.0, "clamped", True, 3)
    print(f"Omega {om}: flap rel. err {flap / ref_f - 1}; lag rel. err {lag / ref_l - 1}")
    for got, ref in ((flap, ref_f), (lag, ref_l)):
        assert np.all(np.abs(got / ref - 1) < np.array([1e-4, 2e-4, 2e-3]))
    assert np.all(np.abs(res.damping_ratios) < 1e-9)  # gyroscopic, undamped: purely imaginary eigenvalues


def test_southwell_coefficients(clamped_blade, hinged_blade):
    """w^2 = w0^2 + K Omega^2: K of the first cantilever flap mode tends to the Rayleigh
    value 1.193 at low speed; the first flap mode of the hinged blade has K = 1 exactly
    (w0 = 0); lag modes follow w^2 = w0^2 + (K - 1) Omega^2 with the same K."""
    # Rayleigh quotient with the non-rotating cantilever mode (numpy, independent)
    bl = 1.875104069
    s = np.linspace(0.0, L, 20001)
    kb = bl / L
    sig = (np.cosh(bl) + np.cos(bl)) / (np.sinh(bl) + np.sin(bl))
    phi = np.cosh(kb * s) - np.cos(kb * s) - sig * (np.sinh(kb * s) - np.sin(kb * s))
    dphi = kb * (np.sinh(kb * s) + np.sin(kb * s) - sig * (np.cosh(kb * s) - np.cos(kb * s)))
    K_rayleigh = np.trapezoid(M_LIN * (L**2 - s**2) / 2 * dphi**2, s) / np.trapezoid(M_LIN * phi**2, s)
    assert abs(K_rayleigh - 1.193) < 5e-4
    (model, params), _ = clamped_blade
    r0, _ = rotating_modes(model, params, 0.0, 2)
    w0 = {lab: f * 2 * np.pi for f, lab in zip(r0.frequencies, r0.labels)}
    # each mode at Omega = 0.2 w0 of its own: the lag problem is the flap one with w^2 + Omega^2
    # for w^2 and its own EI, so at equal Omega / w0 the two K agree exactly for a uniform
    # Euler-Bernoulli blade.  (The blade's EA / EI = 1e6 makes its lowest frequencies
    # sensitive to round-off in M and K, ~1e-6 relative: at Omega = 0.05 w0 that is ~1e-3 in
    # K; at 0.2 w0, 16 times less.)
    K = {}
    for lab, lag in (("bending-3", 0.0), ("bending-2", 1.0)):
        om = 0.2 * w0[lab]
        r, _ = rotating_modes(model, params, om, 2)
        w = {lb: f * 2 * np.pi for f, lb in zip(r.frequencies, r.labels)}
        K[lab] = (w[lab] ** 2 - w0[lab] ** 2) / om**2 + lag
    K_flap, K_lag = K["bending-3"], K["bending-2"]
    print(f"clamped: K_flap {K_flap:.6f}, K_lag {K_lag:.6f}, Rayleigh {K_rayleigh:.6f}")
    assert abs(K_flap / K_rayleigh - 1) < 5e-3  # O((Omega / w0)^2) from the mode-shape change
    assert abs(K_lag / K_flap - 1) < 3e-4  # 1.5e-5 and 3.6e-5 measured
    (model, params), _ = hinged_blade
    for om in (5.0, 50.0):
        r, _ = rotating_modes(model, params, om, 3)
        K = (r.frequencies[r.labels.index("bending-3")] * 2 * np.pi) ** 2 / om**2  # lowest flap mode
        I_yy = M_LIN * L**3 / 3 + J_SEC[1, 1] * L
        print(f"hinged blade, Omega {om}: K = {K:.9f} (rigid flapping {(I_yy - J_SEC[0, 0] * L) / I_yy:.9f})")
        assert abs(K - (I_yy - J_SEC[0, 0] * L) / I_yy) < 1e-5


def test_steady_state_is_the_centrifugal_equilibrium():
    """The rotating-frame static solution stretches a uniform bar by m Omega^2 L^3 / (3 EA)."""
    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(1e7, 1e7, 1e7, 1e3, 1e3, 1e3, mass=jf.MassProperties(2.0, (0.0, 0.0), J_SEC))
    ids = b.add_beam_line("b", (0.0, 0.0, 0.0), (2.0, 0.0, 0.0), 16, sec)
    b.add_clamp(ids[0])
    model, params = b.build(beam_inertia="consistent")
    for om in (10.0, 30.0):
        st = jf.solve_static(model, jf.with_rotating_frame(params, (0.0, 0.0, om)))
        ux = st.node_displacement(ids[-1])[0]
        lin = 2.0 * om**2 * 8.0 / (3 * 1e7)
        # exact for the linear bar; the geometrically exact solution differs by O(strain) = O(lin / L)
        assert abs(ux / lin - 1) < 3 * lin / 2.0 + 1e-6
        np.testing.assert_allclose(st.reactions[ids[0]][0], -2.0 * om**2 * (2.0 + ux) ** 2 / 2 * (1 + 0 * ux), rtol=1e-3)


def test_gravity_must_be_steady_in_the_rotating_frame():
    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(1e7, 1e7, 1e7, 1e3, 1e3, 1e3, mass=jf.MassProperties(2.0, (0.0, 0.0), J_SEC))
    ids = b.add_beam_line("b", (0.0, 0.0, 0.0), (2.0, 0.0, 0.0), 1, sec)
    b.add_clamp(ids[0])
    b.set_gravity((0.0, -9.81, 0.0))
    _, params = b.build()
    with pytest.raises(jf.ModelError, match="gravity .* not parallel"):
        jf.with_rotating_frame(params, (0.0, 0.0, 10.0))


def test_campbell_tracks_crossing_modes(clamped_blade):
    """Campbell diagram of the cantilever blade from 0 to 3 w1: branches are followed by
    MAC through the crossing of the first lag mode with the second flap mode's order; each
    branch keeps its type and rises monotonically (flap more than lag)."""
    (model, params), _ = clamped_blade
    r0, _ = rotating_modes(model, params, 0.0, 2)
    w1 = r0.frequencies[0] * 2 * np.pi
    speeds = np.linspace(0.0, 3 * w1, 13)
    cd = campbell(model, params, speeds, n_modes=4)
    assert sorted(cd.labels) == ["bending-2", "bending-2", "bending-3", "bending-3"]
    assert np.all(np.diff(cd.frequencies, axis=0) > 0)
    assert cd.tracking_mac.min() > 0.9
    # each tracked branch against its own collocation reference (mode type from the label)
    for k, lab in enumerate(cd.labels):
        order = sum(1 for j in range(k) if cd.labels[j] == lab)
        ref = np.array([reference_frequencies(om, 0.0, "clamped", lab == "bending-2", order + 1)[order]
                        for om in speeds])
        np.testing.assert_allclose(cd.frequencies[:, k] * 2 * np.pi, ref, rtol=1e-3)
    # sort order differs from branch order somewhere: the tracking is not a sort
    print("Campbell (Hz):\n", np.column_stack([speeds, cd.frequencies]))


def test_mac_identifies_identical_and_orthogonal_shapes():
    A = np.eye(4)[:, :2]
    np.testing.assert_allclose(mac(A, np.column_stack([A[:, 1] * -3.0, A[:, 0], np.ones(4)])),
                               [[0.0, 1.0, 0.25], [1.0, 0.0, 0.25]])
