"""Rigid pendulum released from a large amplitude: period, constraint, energy.

Two independent pendulums are built side by side in one model (so each integrator
compiles once):

* "rev": a node at the pivot carrying a rigid body (mass m, centre of mass at distance L
  along the node's x axis), a revolute hinge to the ground about global y at the node;
* "sph": the same body on a spherical hinge.  The body has a small inertia about its
  own axis (J_cm = diag(2 eps, eps, eps), a thin rod) so that the spin about the rod axis
  is not a singular (massless) dof.

Released from rest at theta0 = 120 deg from the hanging position, gravity along -z.
Exact period (moment of inertia J about the pivot): T = 4 sqrt(J / (m g L)) K(k^2),
k = sin(theta0 / 2) (scipy's ellipk takes the parameter k^2).  Energies are computed here
from the node kinematics (independently of the library's energy bookkeeping, which is
cross-checked against them).

Every run has N_STEPS outputs (save_every = 1) whatever dt, so one compilation per
integrator serves all step sizes; the convergence study compares the runs over the
common window covered by the finest step.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import ellipk

import jfvbeam as jf

# the tests check properties of the discrete solution to round-off (energy conserved
# exactly, the planar motion an exact solution): Newton to 1e-10, a fresh Jacobian at each
# step (simulate's default keeps it across steps and stops at 1e-8:
# test_kept_jacobian_against_full_newton)
from test_dynamics_integrators import TIGHT_NEWTON  # noqa: E402

M, LEN, G = 1.0, 1.0, 9.81
EPS = 1e-3 * M * LEN**2  # rod-axis inertia scale (kg m^2)
J_CM = np.diag([2 * EPS, EPS, EPS])
J_PIVOT = M * LEN**2 + EPS  # about the hinge axis
THETA0 = np.radians(120.0)
T_EXACT = 4.0 * np.sqrt(J_PIVOT / (M * G * LEN)) * ellipk(np.sin(THETA0 / 2) ** 2)
N_STEPS = 600
DIVISIONS = np.array([64, 128, 256, 512])  # steps per exact period
PIVOTS = {"rev": np.zeros(3), "sph": np.array([0.0, 3.0, 0.0])}


def Ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@pytest.fixture(scope="module")
def pendulums():
    b = jf.ModelBuilder()
    R0 = Ry(np.pi / 2 - THETA0)  # node x axis at theta0 from -z, towards +x
    for name, P in PIVOTS.items():
        b.add_node(name, P, orientation=R0)
        b.add_body(name, M, centre=(LEN, 0.0, 0.0), inertia=J_CM)
    b.add_revolute_hinge("hinge_rev", "rev", None, axis=(0.0, 1.0, 0.0))
    b.add_spherical_hinge("hinge_sph", "sph", None)
    b.set_gravity((0.0, 0.0, -G))
    return b.build()


_runs = {}


def run(pendulums, kind, rho, div):
    key = (kind, rho, div)
    if key not in _runs:
        model, params = pendulums
        dt = T_EXACT / div
        sim = jf.simulate(model, params, N_STEPS * dt, dt, integrator=kind, rho_inf=rho, newton_options=TIGHT_NEWTON)
        assert sim.status == jf.Status.SUCCESS
        _runs[key] = sim
    return _runs[key]


def angle_and_rate(sim, name):
    i = sim.model.node(name)
    d = sim.rotation[:, i, :, 0]  # direction pivot -> centre of mass
    theta = np.arctan2(d[:, 0], -d[:, 2])
    theta_dot = -sim.angular_velocity[:, i, 1]  # theta grows with a negative rotation about y
    return theta, theta_dot


def energy(sim, name):
    """Kinetic + gravity energy of one pendulum from its node kinematics (J)."""
    i = sim.model.node(name)
    R, w, x = sim.rotation[:, i], sim.angular_velocity[:, i], sim.position[:, i]
    c = np.array([LEN, 0.0, 0.0])
    J_node = J_CM + M * (c @ c * np.eye(3) - np.outer(c, c))
    Jg = np.einsum("tij,jk,tlk->til", R, J_node, R)
    ke = 0.5 * np.einsum("ti,tij,tj->t", w, Jg, w)
    z_cm = x[:, 2] + R[:, 2, :] @ c
    return ke + M * G * z_cm


def zero_crossings(t, y, ydot):
    """Times where y crosses zero, by cubic Hermite interpolation on each step (O(dt^4))."""
    out = []
    for k in np.flatnonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0):
        h = t[k + 1] - t[k]
        p0, p1, m0, m1 = y[k], y[k + 1], ydot[k] * h, ydot[k + 1] * h
        # Hermite cubic in s in [0, 1]
        coef = [2 * p0 + m0 - 2 * p1 + m1, -3 * p0 - 2 * m0 + 3 * p1 - m1, m0, p0]
        r = np.roots(coef)
        r = r[(np.abs(r.imag) < 1e-9) & (r.real >= -1e-12) & (r.real <= 1 + 1e-12)].real
        out.append(t[k] + h * r[np.argmin(np.abs(r - p0 / (p0 - p1)))])
    return np.array(out)


def period(sim, name, t_max):
    theta, theta_dot = angle_and_rate(sim, name)
    c = zero_crossings(sim.time, theta, theta_dot)
    c = c[c <= t_max]
    assert len(c) >= 2
    # crossings are half a period apart: T = 2 x slope of a line through them
    return 2.0 * np.polyfit(np.arange(len(c)), c, 1)[0]


@pytest.mark.parametrize("kind,rho", [("ms", 0.6), ("galpha", 0.6), ("galpha", 1.0), ("trapezoidal", 1.0)])
@pytest.mark.parametrize("name", ["rev", "sph"])
def test_large_amplitude_period_second_order(pendulums, name, kind, rho):
    t_common = N_STEPS * T_EXACT / DIVISIONS[-1]  # window covered by every run (1.17 T)
    errs, viol = [], []
    for div in DIVISIONS:
        sim = run(pendulums, kind, rho, div)
        errs.append(period(sim, name, t_common) / T_EXACT - 1.0)
        viol.append(sim.violation.max())
    errs = np.array(errs)
    p = np.log2(np.abs(errs[:-1] / errs[1:]))
    print(f"{name}: exact period {T_EXACT:.10f} s; {kind} rho {rho}, dt = T/{DIVISIONS}: relative period error "
          f"{errs}, observed orders {p}; max constraint violation {max(viol):.1e}")
    if kind == "galpha":
        # clean second order: the next term is relatively O((w dt)^2) <= (2 pi / 64)^2 = 1e-2,
        # i.e. <= 0.015 on each observed order
        assert np.all(np.abs(p - 2.0) < 0.03)
    else:
        # ms / trapezoidal update rotations through parameters relative to the previous
        # step (MBDyn's way): their O(dt^2) period coefficient is small here and an O(dt^3)
        # term of the same sign dominates at the coarsest steps (e = a dt^2 + b dt^3 fits
        # all four errors), so the observed order falls towards 2 as dt shrinks:
        # at least second order, decreasing
        assert np.all(p > 1.9) and np.all(np.diff(p) < 0)
    # (the Hermite-interpolated crossings are O(dt^4): far below these errors)
    assert max(viol) < 1e-10


def test_planar_motion_and_agreement(pendulums):
    """The spherical pendulum stays in the x-z plane and moves like the revolute one."""
    sim = run(pendulums, "ms", 0.6, DIVISIONS[-1])
    i, j = sim.model.node("rev"), sim.model.node("sph")
    # the planar motion is an exact solution of both models: only round-off breaks it
    assert np.max(np.abs(sim.rotation[:, j, 1, 0])) < 1e-12  # no y component of the rod axis
    assert np.max(np.abs(sim.angular_velocity[:, j, [0, 2]])) < 1e-10
    # the two models share the same equations of the swing: same discrete solution up to
    # the Newton tolerance (1e-10 on the scaled update)
    assert np.max(np.abs(sim.rotation[:, i] - sim.rotation[:, j])) < 1e-8
    # pivots stay put
    for n, P in PIVOTS.items():
        assert np.max(np.abs(sim.position[:, sim.model.node(n)] - P)) < 1e-12


def test_energy_galpha_rho_one_exact(pendulums):
    """Generalised-alpha with rho_inf = 1 is the trapezoidal rule on the Cayley parameter g
    of the step rotation, g = 2 tan(dtheta / 2) = dt (w_k + w_{k+1}) / 2: then
    J (w_{k+1}^2 - w_k^2) / 2 = (g / 2) (tau_k + tau_{k+1}) and, for the gravity torque
    tau = -m g L sin(theta), this equals -(V_{k+1} - V_k) = 2 m g L sin(dtheta / 2)
    sin(theta_mid) exactly: the pendulum's energy is conserved to round-off."""
    E_ref = M * G * LEN
    for div in DIVISIONS:
        sim = run(pendulums, "galpha", 1.0, div)
        for name in ("rev", "sph"):
            E = energy(sim, name)
            err = np.max(np.abs(E - E[0])) / E_ref
            print(f"galpha rho 1, dt = T/{div}, {name}: max relative energy error over {sim.time[-1] / T_EXACT:.1f} "
                  f"periods {err:.2e}")
            assert err < 1e-10  # round-off over 600 steps
        # the library's total energy is the sum of the two pendulums' (kinetic + gravity)
        Eb = energy(sim, "rev") + energy(sim, "sph")
        np.testing.assert_allclose(sim.total_energy, Eb, rtol=0, atol=1e-12 * np.abs(Eb).max())


def test_energy_trapezoidal_rho_one(pendulums):
    """Trapezoidal rule: no numerical dissipation; the energy error is the O(dt^2)
    integration error.  Its rotation update (rates of parameters relative to the previous
    step) is not time-symmetric, which leaves an O(dt^3) energy drift per period."""
    E_ref = M * G * LEN
    t_common = N_STEPS * T_EXACT / DIVISIONS[-1]
    osc, drift = [], []
    for div in DIVISIONS:
        sim = run(pendulums, "trapezoidal", 1.0, div)
        E = energy(sim, "rev")
        Es = energy(sim, "sph")
        assert np.max(np.abs(Es - E)) < 1e-9 * E_ref  # both models: same discrete solution
        k = sim.time <= t_common
        osc.append(np.max(np.abs(E[k] - E[0])) / E_ref)
        # after one period the pendulum is back at rest at theta0: the energy change there is
        # the secular drift (the oscillating part of the error vanishes at the turning point)
        drift.append((E[np.argmin(np.abs(sim.time - T_EXACT))] - E[0]) / E_ref)
        Eb = E + Es
        np.testing.assert_allclose(sim.total_energy, Eb, rtol=0, atol=1e-12 * np.abs(Eb).max())
    osc, drift = np.array(osc), np.array(drift)
    p_osc = np.log2(osc[:-1] / osc[1:])
    p_drift = np.log2(np.abs(drift[:-1] / drift[1:]))
    print(f"trapezoidal, dt = T/{DIVISIONS}: max relative energy error over t <= {t_common:.3f} s {osc} "
          f"(orders {p_osc}); energy change after one period {drift} (orders {p_drift})")
    # second order; next term relatively O((w dt)^2) <= 1e-2 -> within 0.1
    assert np.all(np.abs(p_osc - 2.0) < 0.1)
    # drift per period third order (the sampled turning point is off by <= dt / 2, where
    # the energy error is stationary: O(dt^2) relative) -> within 0.1
    assert np.all(np.abs(p_drift - 3.0) < 0.1)


def test_error_control_meets_the_tolerance_at_coarse_steps(pendulums):
    """At 16 steps per period the fixed-step period error is 12 %; with ``error_tol`` the
    steps are cut until the local error estimate fits, and the period error (against the
    exact elliptic-integral period) falls below the tolerance, shrinking with it.  Outputs
    stay on the requested grid; an unreachable tolerance stops with ERROR_TOO_LARGE."""
    model, params = pendulums
    div = 16
    dt = T_EXACT / div
    t_end = N_STEPS * dt
    fixed = period(run(pendulums, "ms", 0.6, div), "rev", t_end) / T_EXACT - 1.0
    errs = {}
    for tol in (1e-2, 1e-3):
        sim = jf.simulate(model, params, t_end, dt, integrator="ms", rho_inf=0.6, error_tol=tol)
        errs[tol] = period(sim, "rev", t_end) / T_EXACT - 1.0
        print(f"error_tol {tol:g}: {sim.steps} steps ({sim.cuts} cuts) for {N_STEPS} outputs, period error "
              f"{errs[tol]:+.2e} (fixed dt = T/{div}: {fixed:+.2e})")
        assert sim.steps > 2 * N_STEPS
        np.testing.assert_allclose(sim.time, np.arange(N_STEPS + 1) * dt, rtol=1e-12, atol=0)
        assert abs(errs[tol]) < tol
        assert sim.violation.max() < 1e-10
    assert abs(fixed) > 0.1
    assert abs(errs[1e-3]) < abs(errs[1e-2]) / 5
    with pytest.raises(jf.SolverError, match="local error estimate"):
        jf.simulate(model, params, t_end, dt, integrator="ms", rho_inf=0.6, error_tol=1e-9)
    with pytest.raises(ValueError, match="error_tol"):
        jf.simulate(model, params, t_end, dt, error_tol=0.0)
