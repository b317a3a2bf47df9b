"""Axial viscoelastic damping: a massless bar with a tip mass is a spring-mass-damper.

One beam element of length L along x, clamped at the root, no beam mass, a point mass M
at the tip; the section law is theta = D psi + E psi_dot with E a 6x6 matrix whose only
nonzero entry is E[0, 0] = eta (axial).  For a purely axial motion psi_1 = u' exactly and
the massless middle node keeps the strain uniform (the force is equal at both sections,
so their strain difference obeys EA d + eta d' = 0 and stays zero from a uniform start),
hence

    M x'' + (eta / L) x' + (EA / L) x = 0,   zeta = eta w / (2 EA),  decay rate c / (2 M).

References: the exact damped-oscillator solution, and the published integration schemes
re-implemented in numpy (test_dynamics_integrators.py), whose characteristic roots give
the discrete decay rate and frequency.
"""

from __future__ import annotations

import numpy as np
import pytest

import jfvbeam as jf
from test_dynamics_integrators import matrix_pencil, principal_root, sdof_recurrence

L, M_TIP, EA = 1.0, 1.0, 1e6
K = EA / L
OMEGA = np.sqrt(K / M_TIP)  # 1000 rad/s
N_OUT = 400
V0 = 100.0  # m/s: amplitude 0.1 m (10 % strain, still exactly linear for axial motion)


def build():
    b = jf.ModelBuilder()
    E = np.zeros((6, 6))
    E[0, 0] = 1.0  # scaled per case through params (no recompilation)
    sec = jf.Section.from_constants(EA, 1.0, 1.0, 1.0, 1.0, 1.0, damping=E)
    b.add_node("root", (0.0, 0.0, 0.0))
    b.add_node("mid", (L / 2, 0.0, 0.0), velocity=(V0 / 2, 0.0, 0.0))  # uniform initial strain rate
    b.add_node("tip", (L, 0.0, 0.0), velocity=(V0, 0.0, 0.0))
    b.add_beam("bar", ("root", "mid", "tip"), sec)
    b.add_clamp("root")
    b.add_mass("tip", M_TIP)
    return b.build()


@pytest.fixture(scope="module")
def bar():
    return build()


def with_eta(params, eta):
    d = params.beams.damping
    return params._replace(beams=params.beams._replace(damping=d * eta))


def run(bar, kind, rho, zeta, wh):
    model, params = bar
    eta = 2.0 * EA * zeta / OMEGA
    h = wh / OMEGA
    sim = jf.simulate(model, with_eta(params, eta), N_OUT * h, h, integrator=kind, rho_inf=rho)
    assert sim.status == jf.Status.SUCCESS
    return sim, eta, h


def test_damping_law_is_E_only(bar):
    model, params = bar
    E = np.asarray(params.beams.damping)
    assert E.shape == (1, 2, 6, 6)
    assert E[0, 0, 0, 0] == 1.0 and np.count_nonzero(E) == 2  # E[0, 0] at both evaluation points


@pytest.mark.parametrize("kind,rho", [
    ("ms", 0.6),
    # generalised-alpha needs the massless mid node's initial acceleration (from the time
    # derivative of its equilibrium, dynamic._massless_rows): without it the algorithmic
    # accelerations start inconsistent, a start-up transient of ~1e-7 of the amplitude
    ("galpha", 0.6),
])
@pytest.mark.parametrize("zeta", [0.05, 0.5])
def test_decay_rate_and_history(bar, kind, rho, zeta):
    wh = 0.01
    sim, eta, h = run(bar, kind, rho, zeta, wh)
    model = sim.model
    it, im = model.node("tip"), model.node("mid")
    t = sim.time
    x = sim.position[:, it, 0] - L
    v = sim.velocity[:, it, 0]
    c = eta / L
    wd = OMEGA * np.sqrt(1 - zeta**2)
    amp = V0 / wd
    # 1. exact damped oscillator: x = (v0 / wd) exp(-zeta w t) sin(wd t)
    exact = amp * np.exp(-zeta * OMEGA * t) * np.sin(wd * t)
    err = np.max(np.abs(x - exact)) / amp
    # the difference is the scheme's own integration error: the numpy recurrence of the
    # published scheme reproduces the library's history to round-off (positions ~1 m: eps
    # per step, coherent over N_OUT steps, / 0.1 m amplitude, x 10)
    xr, vr = sdof_recurrence(kind, rho, OMEGA, zeta, h, N_OUT, 0.0, V0)
    assert np.max(np.abs(x - xr)) / amp < 10 * N_OUT * np.finfo(float).eps * L / amp
    # and that error is O((w h)^2) per radian: < (w h)^2 x (w t_end) = 4e-4 here
    assert err < wh**2 * OMEGA * t[-1]
    # 2. decay rate and damped frequency measured from the history (poles of x and v)
    n = int(min(N_OUT, 3 * 2 * np.pi / (wd * h)))
    poles, a = matrix_pencil([x[: n + 1], v[: n + 1]], rank_tol=1e-9)
    p = poles[np.argmax(np.where(np.abs(np.angle(poles)) < np.pi / 2, a, -1))]
    s = np.log(p) / h
    decay, w_meas = -s.real, abs(s.imag)
    z_scheme = principal_root(kind, rho, OMEGA, zeta, h)
    s_scheme = np.log(z_scheme) / h
    print(f"{kind} rho={rho} zeta={zeta}: decay rate {decay:.6f} 1/s (c/2M = {c / (2 * M_TIP):.6f}, scheme "
          f"{-s_scheme.real:.6f}), damped frequency {w_meas:.6f} rad/s (exact {wd:.6f}); max |x - exact| / amplitude "
          f"{err:.2e}")
    # measured = the scheme's principal root (fit of round-off-exact data)
    assert abs(decay / -s_scheme.real - 1) < 1e-7
    assert abs(w_meas / abs(s_scheme.imag) - 1) < 1e-8
    # = the physical decay rate c / (2 M) up to the scheme's error, O((w h)^2) relative for
    # the decay (the algorithmic damping of rho_inf = 0.6 adds O((w h)^3) w, smaller still)
    assert abs(decay / (c / (2 * M_TIP)) - 1) < wh**2
    assert abs(w_meas / wd - 1) < wh**2
    # zeta = eta w / (2 EA), the form stated for the continuum law
    assert abs(decay / OMEGA / (eta * OMEGA / (2 * EA)) - 1) < wh**2
    # 3. the strain stays uniform (massless middle node at mid-displacement) and the
    # section force is EA eps + eta eps_dot, eps = x / L, at both evaluation points
    xm = sim.position[:, im, 0] - L / 2
    assert np.max(np.abs(xm - x / 2)) < 1e-12 * amp
    T1 = sim.section_force_local[:, 0, :, 0]
    np.testing.assert_allclose(T1, np.stack([K * x + c * v] * 2, 1), rtol=0, atol=1e-9 * K * amp)
