"""The paper's exact case: a Timoshenko cantilever under end loads (linear and nonlinear).

Exact linear solution (beam along x, length L, clamped at x = 0, tip force F = (Fx, Fy, Fz)
and couple C = (Cx, Cy, Cz) at x = L, constant section; linear strains eps = u' + e1 x phi
(paper Eq. 13), i.e. gamma2 = v' - phi3, gamma3 = w' + phi2):

    internal force  T(s) = F,       moment  M(s) = C + (L - s) e1 x F
    u   = Fx x / EA
    v   = Fy x / GA2 + Fy (L x^2/2 - x^3/6) / EI3 + Cz x^2 / (2 EI3)
    w   = Fz x / GA3 + Fz (L x^2/2 - x^3/6) / EI2 - Cy x^2 / (2 EI2)
    phi1 = Cx x / GJ
    phi2 = -Fz (L x - x^2/2) / EI2 + Cy x / EI2
    phi3 =  Fy (L x - x^2/2) / EI3 + Cz x / EI3

The paper writes the tip-force case with xi = 2x/L - 1 (xi = -1 at the clamp, +1 at the tip,
l = L the whole length):  p_y = 1/2 (l/GA)(xi + 1) + 1/48 (l^3/EJ)(5 + 9 xi + 3 xi^2 - xi^3),
which is the v above.  Its printed phi_z = 1/2 (l^2/EJ)(3 + 2 xi - xi^2) is four times the
slope of its own p_y bending part; the correct value is phi_z = 1/8 (l^2/EJ)(3 + 2 xi - xi^2)
(= Fy (L x - x^2/2)/EI): see test_paper_formula.

The FV beam reproduces this exactly for any number of elements (nodal values are exact
because the interpolated strains of the exact nodal values are exact at xi = -+1/sqrt(3)).

All element counts are solved at once in one model of independent cantilevers (one compile
for the linear and one for the nonlinear analysis); each cantilever has its own clamp and
tip load, so the assembled system is block diagonal and each block is the single cantilever.
"""

import csv
import os

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import jfvbeam as jf

L = 1.0
NS = (1, 2, 3, 4, 5, 8)
EA, GA2, GA3, GJ, EI2, EI3 = 2.0e6, 5.0e4, 3.0e4, 5.0e3, 1.2e4, 8.0e3
XI_EVAL = np.array([-1.0, 1.0]) / np.sqrt(3.0)
DATA = os.path.join(os.path.dirname(__file__), "data", "static_timoshenko_tipload.csv")


def exact(x, F, C, EA=EA, GA2=GA2, GA3=GA3, GJ=GJ, EI2=EI2, EI3=EI3):
    Fx, Fy, Fz = F
    Cx, Cy, Cz = C
    u = np.stack([Fx * x / EA + 0 * x,
                  Fy * x / GA2 + Fy * (L * x**2 / 2 - x**3 / 6) / EI3 + Cz * x**2 / (2 * EI3),
                  Fz * x / GA3 + Fz * (L * x**2 / 2 - x**3 / 6) / EI2 - Cy * x**2 / (2 * EI2)], -1)
    phi = np.stack([Cx * x / GJ + 0 * x,
                    -Fz * (L * x - x**2 / 2) / EI2 + Cy * x / EI2,
                    Fy * (L * x - x**2 / 2) / EI3 + Cz * x / EI3], -1)
    return u, phi


def exact_internal(s, F, C):
    F, C = np.asarray(F, float), np.asarray(C, float)
    T = np.broadcast_to(F, s.shape + (3,))
    M = C + np.cross((L - s)[..., None] * np.array([1.0, 0, 0]), F)
    return T, M


@pytest.fixture(scope="module")
def multi():
    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(EA, GA2, GA3, GJ, EI2, EI3)
    ids = {}
    for k, n in enumerate(NS):
        z = 0.1 * k  # side by side, within the span (the model's length scale stays L)
        ids[n] = b.add_beam_line(("c", n), (0, 0, z), (L, 0, z), n, sec)
        b.add_clamp(ids[n][0])
        b.add_force(ids[n][-1], load_id=("tip", n))
    model, params = b.build()
    assert model.length_scale == L
    return model, params, ids


def with_tip_load(model, params, F, C):
    for n in NS:
        params = jf.set_load(model, params, ("tip", n), force=F, couple=C)
    return params


CASES = {
    "force-y": ((0, 1.0, 0), (0, 0, 0)),
    "force-z": ((0, 0, 1.0), (0, 0, 0)),
    "couple-z": ((0, 0, 0), (0, 0, 1.0)),
    "couple-y": ((0, 0, 0), (0, 1.0, 0)),
    "axial": ((1.0, 0, 0), (0, 0, 0)),
    "torque": ((0, 0, 0), (1.0, 0, 0)),
    "combined": ((0.3, -1.0, 2.0), (0.5, -0.7, 0.2)),
}


def test_paper_formula():
    """The paper's xi-form of the tip deflection equals the closed form above (l = L); its
    printed rotation is 4x too large (misprint), the 1/8 form is the derivative of p_y."""
    P, EI, GA = 1.0, EI3, GA2
    x = np.linspace(0, L, 11)
    xi = 2 * x / L - 1
    p_y = 0.5 * (L / GA) * (xi + 1) + (L**3 / EI) / 48 * (5 + 9 * xi + 3 * xi**2 - xi**3)
    u, phi = exact(x, (0, P, 0), (0, 0, 0))
    np.testing.assert_allclose(p_y, u[:, 1], rtol=1e-14, atol=0)
    np.testing.assert_allclose((L**2 / EI) / 8 * (3 + 2 * xi - xi**2), phi[:, 2], rtol=1e-14, atol=0)
    # bending part of p_y differentiated in x (d/dx = 2/L d/dxi) gives the 1/8 form
    dpdx = (L**3 / EI) / 48 * (9 + 6 * xi - 3 * xi**2) * 2 / L
    np.testing.assert_allclose(dpdx, (L**2 / EI) / 8 * (3 + 2 * xi - xi**2), rtol=1e-14)


@pytest.fixture(scope="module")
def linear_solutions(multi):
    model, params, ids = multi
    return {k: jf.solve_linear_static(model, with_tip_load(model, params, F, C)) for k, (F, C) in CASES.items()}


def _scales(F, C):
    """Force scale of a load case (N)."""
    return np.abs(F).max() + np.abs(C).max() / L


@pytest.mark.parametrize("case", list(CASES))
def test_linear_nodal_values_exact(multi, linear_solutions, case):
    model, params, ids = multi
    F, C = CASES[case]
    sol = linear_solutions[case]
    worst = 0.0
    for n in NS:
        idx = [model.node(i) for i in ids[n]]
        x = np.asarray(params.nodes.position)[idx, 0]
        np.testing.assert_allclose(x, np.linspace(0, L, 2 * n + 1), rtol=0, atol=1e-15)
        u_ex, phi_ex = exact(x, F, C)
        uscale = max(np.abs(u_ex).max(), L * np.abs(phi_ex).max())
        du = np.abs(sol.displacement[idx] - u_ex).max() / uscale
        dphi = np.abs(sol.rotation_vector[idx] - phi_ex).max() * L / uscale
        worst = max(worst, du, dphi)
        # exact to round-off (the formulation is exact here); 1e-12 is ~100x the observed floor
        assert du < 1e-12 and dphi < 1e-12, (n, du, dphi)
        # node_displacement / node_rotation_vector agree with the arrays
        np.testing.assert_array_equal(sol.node_displacement(ids[n][-1]), sol.displacement[idx[-1]])
        np.testing.assert_array_equal(sol.node_rotation_vector(ids[n][-1]), sol.rotation_vector[idx[-1]])
    print(f"\n{case}: worst relative nodal error over N={NS}: {worst:.2e}")


@pytest.mark.parametrize("case", list(CASES))
def test_linear_internal_forces_and_reactions_exact(multi, linear_solutions, case):
    model, params, ids = multi
    F, C = CASES[case]
    sol = linear_solutions[case]
    fs = _scales(F, C)
    D = np.diag([EA, GA2, GA3, GJ, EI2, EI3])
    for n in NS:
        e = [model.beam((("c", n), "beam", j)) for j in range(n)]
        s = (L / n) * (np.arange(n)[:, None] + 0.5 * (1 + XI_EVAL[None, :]))  # arc length of the points
        np.testing.assert_allclose(sol.sections.arclength[e], s, rtol=0, atol=1e-14)
        T, M = exact_internal(s, F, C)
        sec = sol.sections
        np.testing.assert_allclose(sec.force[e], T, rtol=0, atol=1e-12 * fs)
        np.testing.assert_allclose(sec.moment[e], M, rtol=0, atol=1e-12 * fs * L)
        # section frames are the global axes here
        np.testing.assert_allclose(sec.force_local[e], T, rtol=0, atol=1e-12 * fs)
        np.testing.assert_allclose(sec.moment_local[e], M, rtol=0, atol=1e-12 * fs * L)
        # strains = D^-1 theta
        psi = np.linalg.solve(D, np.concatenate([T, M], -1)[..., None])[..., 0]
        np.testing.assert_allclose(sec.strain[e], psi, rtol=0, atol=1e-12 * np.abs(psi).max())
        # reactions: the clamp balances the tip load (moments about the root node)
        r = sol.reactions[ids[n][0]]
        np.testing.assert_allclose(r[:3], -np.asarray(F), rtol=0, atol=1e-12 * fs)
        np.testing.assert_allclose(r[3:], -(np.asarray(C) + np.cross([L, 0, 0], F)), rtol=0, atol=1e-12 * fs * L)


def test_signs_of_the_rotations(linear_solutions, multi):
    """Force along +y turns the tip about +z; force along +z turns it about -y."""
    model, params, ids = multi
    tip = ids[1][-1]
    assert linear_solutions["force-y"].node_rotation_vector(tip)[2] > 0
    assert linear_solutions["force-z"].node_rotation_vector(tip)[1] < 0
    assert linear_solutions["force-z"].node_displacement(tip)[2] > 0


def test_nonlinear_tiny_load_matches_linear(multi, linear_solutions):
    """At a load giving rotations theta ~ 1e-7 the nonlinear solution equals the linear one up to
    the geometric nonlinearity.  In 3D under combined loads that is first order in theta: the
    dead tip couple and force keep their global direction while the sections turn (by the
    torsion, say), so their section components change by O(theta) relative.  Hence: the
    relative difference must be below ~theta_max, and it must double when the load doubles
    (it is the nonlinearity, not an error of either solver; Newton's tolerance, rtol 1e-10 on
    the scaled residual, is far below)."""
    model, params, ids = multi
    F, C = CASES["combined"]
    k = 1e-3
    diffs = []
    key = None
    for kk in (k, 2 * k):
        p = with_tip_load(model, params, kk * np.asarray(F), kk * np.asarray(C))
        lin = jf.solve_linear_static(model, p)
        non = jf.solve_static(model, p)
        assert non.status == jf.Status.SUCCESS
        # linearity of the linear analysis
        np.testing.assert_allclose(lin.displacement, kk * linear_solutions["combined"].displacement, rtol=0,
                                   atol=1e-14 * np.abs(lin.displacement).max())
        theta = np.abs(lin.rotation_vector).max()
        scale = max(np.abs(lin.displacement).max(), L * theta)
        du = np.abs(non.displacement - lin.displacement).max() / scale
        dphi = np.abs(non.rotation_vector - lin.rotation_vector).max() * L / scale
        print(f"\nload x {kk:g}: max rotation {theta:.2e}; nonlinear vs linear relative difference: "
              f"displacement {du:.2e}, rotation {dphi:.2e}")
        assert theta < 1e-6
        assert du < theta and dphi < theta
        diffs.append(max(du, dphi))
        # the second load value reuses the compiled nonlinear analysis
        keys = [kk for kk in model._cache if isinstance(kk, tuple) and kk and kk[0] == "static"]
        assert len(keys) == 1
        if key is None:
            key, fn = keys[0], model._cache[keys[0]]
        assert model._cache[key] is fn
        if hasattr(fn, "_cache_size"):
            assert fn._cache_size() == 1
    ratio = diffs[1] / diffs[0]
    print(f"difference ratio at double load: {ratio:.4f} (first-order nonlinearity: 2)")
    assert abs(ratio - 2) < 1e-3


def reissner_tip(P, EA, GA, EI, L=1.0):
    """Exact planar Reissner (geometrically exact, extensible, shearable) cantilever with a dead
    tip force P normal to the initial axis: shooting on x_tip, theta = rotation of the section."""

    def integrate(xt):
        def rhs(s, y):
            x, w, th = y
            N, Q, M = P * np.sin(th), P * np.cos(th), P * (xt - x)  # section forces, moment about s
            e, g, k = N / EA, Q / GA, M / EI
            return [(1 + e) * np.cos(th) - g * np.sin(th), (1 + e) * np.sin(th) + g * np.cos(th), k]

        return solve_ivp(rhs, (0, L), [0.0, 0.0, 0.0], method="DOP853", rtol=1e-13, atol=1e-20).y[:, -1]

    xt = L
    for _ in range(6):  # fixed point on the tip abscissa (contraction ~ theta^2)
        y = integrate(xt)
        xt = y[0]
    return y  # x_tip, w_tip, theta_tip


def test_nonlinear_tip_load_against_mbdyn_golden(multi):
    """EA = 1e9, GA = 1e5, EI = GJ = 1e4, L = 1, dead tip load 1 N along z (the MBDyn deck):
    jfvbeam's nonlinear tip deflection and rotation against the exact geometrically nonlinear
    (Reissner) values of the golden file, recomputed here by shooting.  The nonlinear
    correction to the linear value is 1.5e-9 relative, so the 1e-10 tolerance resolves it."""
    model, params, ids = multi
    rows = {int(r["N_elem"]): r for r in csv.DictReader(open(DATA))}
    r0 = rows[1]
    w_ex, th_ex = float(r0["w_reissner_exact"]), float(r0["theta_reissner_exact"])
    x_t, w_t, th_t = reissner_tip(1.0, 1e9, 1e5, 1e4)
    np.testing.assert_allclose([w_t, th_t], [w_ex, th_ex], rtol=1e-11)
    # the linear Timoshenko values of the file
    np.testing.assert_allclose(float(r0["w_timoshenko_linear"]), 1 / 1e5 + 1 / (3 * 1e4), rtol=1e-15)

    D = np.diag([1e9, 1e5, 1e5, 1e4, 1e4, 1e4])
    p = params._replace(beams=params.beams._replace(stiffness=np.broadcast_to(D, params.beams.stiffness.shape)))
    p = with_tip_load(model, p, (0, 0, 1.0), (0, 0, 0))
    sol = jf.solve_static(model, p)
    lin = jf.solve_linear_static(model, p)
    print("\n N   w_jfvbeam              relerr_w(jfv)  relerr_theta(jfv)  relerr_w(MBDyn)  jfv-MBDyn")
    for n in NS:
        tip = ids[n][-1]
        w = sol.node_displacement(tip)[2]
        th = -sol.node_rotation_vector(tip)[1]  # load along +z turns the tip about -y
        ew, eth = w / w_ex - 1, th / th_ex - 1
        line = f"{n:2d}  {w:.15e}  {ew:+.2e}      {eth:+.2e}"
        if n in rows:
            w_mb = float(rows[n]["w_tip_mbdyn"])
            line += f"          {w_mb / w_ex - 1:+.2e}        {w / w_mb - 1:+.2e}"
            # the file's own error column
            np.testing.assert_allclose(w_mb / w_ex - 1, float(rows[n]["relerr_w_vs_reissner"]), rtol=2e-3, atol=0)
        print(line)
        assert abs(ew) < 1e-10 and abs(eth) < 1e-10, (n, ew, eth)
        # it is the nonlinear value, not the linear one (1.5e-9 away)
        assert abs(lin.node_displacement(tip)[2] / w_ex - 1) > 1e-9
        # axial shortening: the exact value, to the discretisation of the O(theta^2) effect
        np.testing.assert_allclose(sol.node_displacement(tip)[0], x_t - L, rtol=1e-2)
        # the clamp balances the load in the deformed configuration
        r = sol.reactions[ids[n][0]]
        np.testing.assert_allclose(r[:3], [0, 0, -1.0], rtol=0, atol=1e-9)
        arm = sol.node_position(tip) - sol.node_position(ids[n][0])
        np.testing.assert_allclose(r[3:], -np.cross(arm, [0, 0, 1.0]), rtol=0, atol=1e-9)
