"""The paper's windmill in ground resonance (jfvbeam.examples.windmill).

Independent references: the regressing-lag frequency |Omega - nu_lag| of the fixed frame
with nu_lag from the exact rigid articulated-blade formula nu^2 = Omega^2 e S / I
(references.md) -- checked here against the model's own rotating-frame modal analysis of
one blade; the growth-rate estimator is tested on exact synthetic signals in
test_stability.py.  The in-vacuo model has no physical damping, so its stable motion is
neutral: growth rate 0 up to the integrator's dissipation (~1e-4 1/s at omega h ~ 0.1);
"stable" means |rate| < 0.005 1/s (amplitude within 5 % over 10 s).
"""

from __future__ import annotations

import numpy as np
import pytest

import jfvbeam as jf
from jfvbeam.examples import windmill as W

STABLE = 5e-3


def lag_frequency_ratio():
    """nu_lag / Omega of the rigid articulated blade: formula and the model's own modal
    analysis in the rotating frame (hub clamped, one blade on the universal joint)."""
    m, L, e = W.BLADE["mass"] * W.SPAN, W.SPAN, W.HINGE_OFFSET
    S = m * L / 2
    I_lag = m * L**2 / 3 + W.BLADE["J"][1] * L  # about the lag axis (the shaft direction, blade e2)
    formula = np.sqrt(e * S / I_lag)
    b = jf.ModelBuilder()
    b.add_node("hub", (0.0, 0.0, 0.0))
    b.add_clamp("hub")
    R = W.blade_frame(0)
    P = e * R[:, 0]
    b.add_node("root", P, orientation=R)
    x = np.array([1.0, 0.0, 0.0])
    b.add_universal_hinge("h", "hub", "root", position=P, axis_a=np.cross(R[:, 0], x), axis_b=x)
    J = np.diag([W.BLADE["J"][0] * L, m * L**2 / 12 + W.BLADE["J"][1] * L, m * L**2 / 12 + W.BLADE["J"][2] * L])
    b.add_body("root", m, centre=(L / 2, 0.0, 0.0), inertia=J)
    model, params = b.build()
    p = jf.with_rotating_frame(params, 20.0 * x)
    modes = jf.solve_modes(model, p, jf.solve_static(model, p), n_modes=2)
    return formula, modes.frequencies[0] * 2 * np.pi / 20.0


def test_lag_frequency_formula_and_modal_analysis_agree():
    formula, modal = lag_frequency_ratio()
    assert abs(modal / formula - 1) < 1e-3  # the formula neglects the section inertias' small terms


@pytest.fixture(scope="module")
def rigid_vacuo():
    return {om: W.run_case("vacuum-stable", "rigid", omega=om, t_end=6.0) for om in (20.0, 30.0)}


def test_rigid_blades_in_vacuo_stable_at_20_unstable_at_30(rigid_vacuo):
    out20, g20, sim20, _ = rigid_vacuo[20.0]
    out30, _, sim30, _ = rigid_vacuo[30.0]
    # before the blades wind up (large, nonlinear motion beyond ~3 s)
    from jfvbeam.analyses.stability import growth_rate

    g30 = growth_rate(out30["time"], out30["hub_path"], t_start=0.3, t_stop=2.5)
    print(f"growth rate 20 rad/s {g20.rate:.5f} 1/s, 30 rad/s {g30.rate:.4f} 1/s at {2 * np.pi * g30.frequency:.3f} rad/s")
    assert sim20.status == jf.Status.SUCCESS
    assert abs(g20.rate) < STABLE
    assert g30.rate > 1.0  # ground resonance: amplitude x e^3 within 3 s
    # the unstable motion is the regressing lag whirl of the fixed frame
    _, ratio = lag_frequency_ratio()
    regressing = 30.0 * (1.0 - ratio)
    assert abs(abs(2 * np.pi * g30.frequency) / regressing - 1) < 0.10
    # the rotor keeps its speed while the tower is barely loaded at 20 rad/s
    assert np.max(np.abs(out20["hub_speed"] - 20.0)) < 0.05
    assert np.max(np.linalg.norm(out20["hub_path"], axis=1)) < 0.01


@pytest.mark.slow
def test_elastic_blades_in_vacuo():
    _, g20, _, _ = W.run_case("vacuum-stable", "elastic", t_end=6.0)
    _, g30, _, _ = W.run_case("vacuum-unstable", "elastic")
    print(f"elastic blades: growth rate 20 rad/s {g20.rate:.5f}, 30 rad/s {g30.rate:.4f} 1/s at "
          f"{2 * np.pi * g30.frequency:.3f} rad/s")
    assert abs(g20.rate) < 2 * STABLE
    assert g30.rate > 1.0
    # the regressing lag whirl (rigid-blade lag frequency; the elastic blade's is slightly lower)
    _, ratio = lag_frequency_ratio()
    assert abs(abs(2 * np.pi * g30.frequency) / (30.0 * (1.0 - ratio)) - 1) < 0.10


@pytest.mark.slow
def test_gust_unstable_and_recovery_stable():
    """In air: the 25 m/s gust takes the rotor to about 26 rad/s, where the aerodynamically
    damped system is still unstable; putting the stream back to 20 m/s restores stability."""
    out, g, _, info = W.run_case("gust", "rigid")
    print(f"gust: aerodynamic torque {info['aero_torque']:.0f} N m, final speed {out['hub_speed'][-1]:.3f} rad/s, "
          f"growth {g.rate:.4f} 1/s")
    assert 1000 < info["aero_torque"] < 2500  # the paper: about 1600 N m
    assert 24.0 < out["hub_speed"][-1] < 28.0
    assert g.rate > 0.05
    out, g, _, _ = W.run_case("recovery", "rigid")
    print(f"recovery: final speed {out['hub_speed'][-1]:.3f} rad/s, growth {g.rate:.4f} 1/s")
    assert abs(out["hub_speed"][-1] - 20.0) < 1.0
    assert g.rate < STABLE
    # the same verdicts with the momentum-theory inflow (frozen at the trim value)
    out, g, _, info = W.run_case("gust", "rigid", inflow="momentum")
    print(f"gust, momentum inflow: torque {info['aero_torque']:.0f} N m, final speed {out['hub_speed'][-1]:.3f} "
          f"rad/s, growth {g.rate:.4f} 1/s")
    assert g.rate > 0.05
    out, g, _, _ = W.run_case("recovery", "rigid", inflow="momentum")
    print(f"recovery, momentum inflow: growth {g.rate:.4f} 1/s")
    assert g.rate < STABLE


def test_momentum_inflow_is_self_consistent():
    """Axial momentum theory at the 20 m/s, 20 rad/s, 2 degree trim: the converged thrust
    and induction satisfy C_T = 4 a (1 - a) (checked here from the returned figures), the
    inflow slows the disc, and it lowers the torque towards the paper's ~1600 N m."""
    vi, a, T, Q, its = W.momentum_inflow("rigid", 20.0, np.deg2rad(2.0))
    ct = T / (0.5 * 1.225 * np.pi * (W.HINGE_OFFSET + W.SPAN) ** 2 * 20.0**2)
    print(f"momentum inflow: v_i = {vi:.4f} m/s, a = {a:.4f}, thrust {T:.0f} N, torque {Q:.0f} N m ({its} iterations)")
    assert 4 * a * (1 - a) == pytest.approx(ct, rel=1e-6)
    assert 0.0 < a < 0.1
    m, p, ids = W.build_windmill("rigid", 20.0, 0.0, wind=20.0, collective=np.deg2rad(2.0))
    Q0, _ = W.aerodynamic_torque(m, p, ids)  # free stream only (run_case's default)
    assert 1000 < Q < Q0


def test_command_line_writes_files_and_growth_line(tmp_path, capsys):
    from jfvbeam.cli import main

    assert main(["windmill", "--case", "vacuum-unstable", "--t-end", "2.0", "--out", str(tmp_path), "--quiet"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-1].startswith("growth rate: ") and lines[-1].endswith(" 1/s")
    assert float(lines[-1].split()[2]) > 1.0
    names = {p.name for p in tmp_path.iterdir()}
    for suffix in ("tower_forces.png", "hub_path.png", "hub_speed.png", "blade_angles.png"):
        assert f"windmill_vacuum-unstable_rigid_{suffix}" in names
    data = np.genfromtxt(tmp_path / "windmill_vacuum-unstable_rigid.csv", delimiter=",", names=True)
    assert data["time_s"][-1] == pytest.approx(2.0)
    with pytest.raises(SystemExit):
        main(["windmill", "--case", "nonsense"])


@pytest.mark.slow
def test_time_step_study_agrees_on_the_verdict():
    """The paper's "Assessment of the Integration": dt = 0.002, 0.005 and 0.01 s (rho_inf
    0.6) agree on the unstable verdict at 30 rad/s, on the growth rate within 2 % and on
    the whirl frequency within 0.5 % (measured: 3.5034, 3.5033, 3.4875 1/s and 23.073,
    23.069, 23.016 rad/s: the O(dt^2) period error of the whirl at dt = 0.01 s)."""
    from jfvbeam.analyses.stability import growth_rate

    model, params, ids = W.build_windmill("rigid", omega=30.0)
    rates, whirls = [], []
    for dt in (0.002, 0.005, 0.01):
        sim = jf.simulate(model, params, t_end=2.5, dt=dt, save_every=max(1, int(round(0.01 / dt))))
        out = W.windmill_outputs(sim, ids)
        g = growth_rate(out["time"], out["hub_path"], t_start=0.3, t_stop=2.5)
        rates.append(g.rate)
        whirls.append(abs(2 * np.pi * g.frequency))
        print(f"dt {dt}: growth {g.rate:.4f} 1/s, whirl {whirls[-1]:.3f} rad/s")
    rates, whirls = np.array(rates), np.array(whirls)
    assert np.all(rates > 1.0)
    assert np.max(np.abs(rates / rates[0] - 1)) < 0.02
    assert np.max(np.abs(whirls / whirls[0] - 1)) < 0.005
