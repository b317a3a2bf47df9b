"""Dynamics against MBDyn's golden histories (tests/data, copied from the project's MBDyn runs).

* P5 cantilever (decks dyn_cantilever_N4/N16.mbd): L = 1, m = 1 kg/m, EI = 1e3, EA = GA =
  1e7, GJ = 1e3, rotary inertia 1e-4 / 5e-5 / 5e-5 kg m, lumped inertia, dead tip force
  (0, 0, 3) N from t = 0, ms rho_inf = 0.6, dt = 1e-3, 1 s.  Columns t, x, z, theta_y of
  the tip.
* P6 flexible pendulum (decks pendulum_N4/N16.mbd): the same beam with EI = GJ = 100,
  EA = GA = 1e6, revolute hinge at the root about global y, gravity 9.81 along -z,
  released horizontal, 2 s; output every 2 steps: tip x, z, theta_y and mid-node x, z.

Both mesh sizes of a problem are built side by side in one model (independent
structures, the N = 16 one offset along y), so each problem compiles once; the two
blocks of the equations are uncoupled, only Newton's stopping test sees both.

Tolerances come from what MBDyn guarantees.  Its Newton test is an absolute residual
2-norm of 1e-4 N; a residual r left in a step displaces the solution by r / k_dyn with the
dynamic stiffness ``k_dyn = m_modal / (b0 h)^2`` of the dominant mode (b0 the ms
coefficient), i.e. ``delta = 1e-4 (b0 h)^2 / m_modal`` per step.  For the elastic
cantilever mode these step errors add up like a random walk (sqrt(n) delta); for the
pendulum's neutral swing they are phase errors that add up linearly (n delta), which is
what the measured difference does (it grows linearly in time).  MBDyn prints 10
significant digits: 5e-11 m for coordinates near 1 m.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

import jfvbeam as jf
from test_dynamics_integrators import TIGHT_NEWTON, dominant_frequency, ms_coefficients, true_frequency

DATA = os.path.join(os.path.dirname(__file__), "data")
MBDYN_TOL = 1e-4  # N, "tolerance: 1e-4" in the decks (absolute residual 2-norm); jfvbeam
# solves to 1e-10 of its force scale (TIGHT_NEWTON), so the error budget is MBDyn's
RHO, DT = 0.6, 1e-3
B0 = ms_coefficients(RHO)[2]
ROTARY = np.diag([1e-4, 5e-5, 5e-5])


def load(name):
    with open(os.path.join(DATA, name)) as f:
        header = f.readline().strip().split(",")
    d = np.loadtxt(os.path.join(DATA, name), delimiter=",", skiprows=1)
    return {k: d[:, i] for i, k in enumerate(header)}


def theta_y(R):
    """Rotation angle about global y of frames turning in the x-z plane, (-pi, pi]."""
    return np.arctan2(R[..., 0, 2], R[..., 0, 0])


def wrap(a):
    return np.angle(np.exp(1j * a))


@pytest.fixture(scope="module")
def p5():
    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(1e7, 1e7, 1e7, 1e3, 1e3, 1e3, mass=jf.MassProperties(1.0, (0.0, 0.0), ROTARY))
    tips = {}
    for N, y in ((4, 0.0), (16, 0.5)):
        ids = b.add_beam_line(("p5", N), (0.0, y, 0.0), (1.0, y, 0.0), N, sec)
        b.add_clamp(ids[0])
        b.add_force(ids[-1], force=(0.0, 0.0, 3.0), load_id=("tip", N))
        tips[N] = ids[-1]
    model, params = b.build(beam_inertia="lumped")
    sim = jf.simulate(model, params, 1.0, DT, integrator="ms", rho_inf=RHO, newton_options=TIGHT_NEWTON)
    assert sim.status == jf.Status.SUCCESS
    return sim, tips


@pytest.fixture(scope="module")
def pendulum():
    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(1e6, 1e6, 1e6, 100.0, 100.0, 100.0,
                                    mass=jf.MassProperties(1.0, (0.0, 0.0), ROTARY))
    nodes = {}
    for N, y in ((4, 0.0), (16, 0.5)):
        ids = b.add_beam_line(("p6", N), (0.0, y, 0.0), (1.0, y, 0.0), N, sec)
        b.add_revolute_hinge(("hinge", N), ids[0], None, axis=(0.0, 1.0, 0.0))
        nodes[N] = (ids[N], ids[-1])  # (mid node, tip node)
    b.set_gravity((0.0, 0.0, -9.81))
    model, params = b.build(beam_inertia="lumped")
    sim = jf.simulate(model, params, 2.0, DT, integrator="ms", rho_inf=RHO, save_every=2, newton_options=TIGHT_NEWTON)
    assert sim.status == jf.Status.SUCCESS
    return sim, nodes


@pytest.mark.parametrize("N", [4, 16])
def test_p5_cantilever_matches_mbdyn(p5, N):
    sim, tips = p5
    ref = load(f"dyn_cantilever_N{N}_tip.csv")
    np.testing.assert_allclose(sim.time, ref["t"], rtol=0, atol=1e-12)
    x, R = sim.node(tips[N])
    # dominant (first bending) mode: tip-normalised modal mass of a uniform cantilever m L / 4
    delta = MBDYN_TOL * (B0 * DT) ** 2 / 0.25
    n = len(ref["t"]) - 1
    tol_z = np.sqrt(n) * delta  # 3.4e-9 m, 1.7e-6 of the 2 mm peak
    # the tip slope follows the deflection through the mode shape: scale by their ratio
    tol_ry = tol_z * np.max(np.abs(ref["ry_tip"])) / np.max(np.abs(ref["z_tip"]))
    # x ~ 1 m is printed with 10 digits: one unit of the last digit (rounding 5e-11 plus
    # the start-up of the unresolved axial mode, w h ~ 5, in MBDyn's first steps)
    tol_x = 1e-10
    ez = np.max(np.abs(x[:, 2] - ref["z_tip"]))
    ex = np.max(np.abs(x[:, 0] - ref["x_tip"]))
    er = np.max(np.abs(theta_y(R) - ref["ry_tip"]))
    print(f"P5 N={N}: max |dz| {ez:.3e} m (tol {tol_z:.2e}), |dx| {ex:.3e} m (tol {tol_x:.1e}), "
          f"|d theta_y| {er:.3e} rad (tol {tol_ry:.2e}); Newton iterations/step {sim.iterations[1:].mean():.2f}")
    assert ez < tol_z
    assert ex < tol_x
    assert er < tol_ry
    # the other tip components stay zero (planar problem)
    assert np.max(np.abs(x[:, 1] - x[0, 1])) < 1e-12


@pytest.mark.parametrize("N", [4, 16])
def test_p5_first_frequency(p5, N):
    """Dominant period of the tip history vs MBDyn's eigenvalue and the continuum value."""
    sim, tips = p5
    eig = load("eig_cantilever_frequencies.csv")
    row = (eig["N_elem"] == N) & (eig["bending_mode"] == 1)
    f_mbdyn = float(eig["freq_Hz_mbdyn_eig"][row][0])
    f_timo = float(eig["freq_Hz_timoshenko_continuum"][row][0])  # 17.6897 Hz
    x, _ = sim.node(tips[N])
    w_bar, _ = dominant_frequency(x[:, 2], DT)
    # the ms integrator shortens the frequency by its period error at w h = 0.11 (1.2e-3);
    # undo it with the scheme's exact characteristic root (linear modal response)
    f = true_frequency("ms", RHO, w_bar, DT) / (2 * np.pi)
    ref = load(f"dyn_cantilever_N{N}_tip.csv")
    f_of_mbdyn = true_frequency("ms", RHO, dominant_frequency(ref["z_tip"], DT)[0], DT) / (2 * np.pi)
    print(f"P5 N={N}: first frequency from the tip history {f:.7f} Hz (raw {w_bar / 2 / np.pi:.7f}); "
          f"same analysis of MBDyn's history {f_of_mbdyn:.7f}; MBDyn eigenvalue {f_mbdyn}; "
          f"continuum Timoshenko {f_timo}: rel. diff {f / f_timo - 1:.3e}")
    # the eigenvalue is printed to 6 digits (5e-5 Hz); the 2 mm tip motion shifts the
    # frequency by O((w / L)^2) = 4e-6 relative (7e-5 Hz) from the linearised one
    tol = 5e-5 + 4e-6 * f_mbdyn
    assert abs(f - f_mbdyn) < tol
    # so the distance to the continuum value is MBDyn's discretisation error
    assert abs(f - f_timo) < abs(f_mbdyn - f_timo) + tol


@pytest.mark.parametrize("N", [4, 16])
def test_pendulum_matches_mbdyn(pendulum, N):
    sim, nodes = pendulum
    ref = load(f"pendulum_N{N}_tip.csv")
    np.testing.assert_allclose(sim.time, ref["t"], rtol=0, atol=1e-12)
    mid, tip = nodes[N]
    xt, Rt = sim.node(tip)
    xm, _ = sim.node(mid)
    # swing mode: modal mass J_hinge / L^2 (m L^3 / 3 plus the rotary inertia, L = 1)
    m_eff = 1.0 / 3.0 + ROTARY[1, 1]
    delta = MBDYN_TOL * (B0 * DT) ** 2 / m_eff
    n_steps = int(round(2.0 / DT))
    tol = n_steps * delta  # 1.6e-7 m: phase errors of a neutral mode add up linearly
    errs = {
        "x_tip": np.max(np.abs(xt[:, 0] - ref["x_tip"])),
        "z_tip": np.max(np.abs(xt[:, 2] - ref["z_tip"])),
        "x_mid": np.max(np.abs(xm[:, 0] - ref["x_mid"])),
        "z_mid": np.max(np.abs(xm[:, 2] - ref["z_mid"])),
    }
    e_ry = np.max(np.abs(wrap(theta_y(Rt) - ref["ry_tip"])))  # MBDyn's angle wraps at +-pi
    ez = np.abs(xt[:, 2] - ref["z_tip"])
    print(f"pendulum N={N}: " + ", ".join(f"{k} {v:.3e} m" for k, v in errs.items())
          + f", theta_y {e_ry:.3e} rad; tolerance {tol:.2e} m ({tol:.2e} rad); |dz_tip| at t = 0.5, 1, 1.5, 2 s: "
          + " ".join(f"{ez[i]:.1e}" for i in (250, 500, 750, 1000))
          + f"; tip z at 2 s {xt[-1, 2]:.9f} (MBDyn {ref['z_tip'][-1]:.9f}); violation {sim.violation.max():.1e}")
    for v in errs.values():
        assert v < tol
    assert e_ry < tol / 1.0  # rigid swing: tip displacement error = L x angle error
    assert sim.violation.max() < 1e-10
