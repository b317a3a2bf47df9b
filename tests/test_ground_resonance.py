"""Ground resonance in Coleman coordinates (jfvbeam.analyses.ground_resonance).

Independent references: (a) for an isotropic support the roots of Coleman's complex
scalar characteristic equation (a different formulation of the same model) and, for an
undamped isotropic support, the double roots of the real quartic
``(w_h^2 - w^2)(nu^2 - (w - Omega)^2) = eps w^4`` (its discriminant); Floquet analysis of
the individual-blade equations with periodic coefficients (no Coleman transformation),
anisotropic support, N = 3 and 4, with and without damping; (b) the windmill's
time-simulation facts (growth -0.002 1/s at 20 rad/s, +3.50 1/s at 23.07 rad/s at
30 rad/s, onset between 24 and 26 rad/s) and the rigid articulated blade's lag frequency
formula; (c) fresh time simulations on both sides of the predicted boundary (slow);
(d) central finite differences of the boundary speeds, and the exact similarity law of
the model: scaling all the support's stiffness by s scales every boundary by sqrt(s).
"""

from __future__ import annotations

import itertools

import jax
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from jfvbeam.analyses import ground_resonance as G
from jfvbeam.examples import windmill as W


def _model(M=((100.0, 0.0), (0.0, 100.0)), K=((1e5, 0.0), (0.0, 1e5)), C=((0.0, 0.0), (0.0, 0.0)), N=3,
           mb=10.0, S=20.0, I=60.0, e=0.3, kl=0.0, cl=0.0):
    sup = G.Support(np.array(M, float), np.array(C, float), np.array(K, float), np.eye(2))
    return G.GroundResonanceModel(sup, G.Rotor(float(N), mb, S, I, e, kl, cl))


# -- (a) textbook cases ------------------------------------------------------------------

def _coleman_scalar_roots(m, c_h, k, N, mb, S, I, e, kl, cl, Om):
    """Roots s of (m_t s^2 + c_h s + k)(I (s - i Om)^2 + c (s - i Om) + K_z) - N S^2/2 s^4."""
    Kz = kl + e * S * Om**2
    hub = np.poly1d([m + N * mb, c_h, k])
    lag = np.poly1d([I, cl - 2j * I * Om, -I * Om**2 - 1j * cl * Om + Kz])
    return (hub * lag - np.poly1d([N * S**2 / 2, 0, 0, 0, 0])).roots


@pytest.mark.parametrize("damped", [False, True])
def test_isotropic_support_matches_coleman_characteristic_equation(damped):
    c_h, cl = (300.0, 150.0) if damped else (0.0, 0.0)
    gr = _model(C=((c_h, 0), (0, c_h)), cl=cl, kl=2e3)
    for Om in (10.0, 30.0, 45.0, 80.0):
        lam = G.eigenvalues(Om, gr)
        r = _coleman_scalar_roots(100.0, c_h, 1e5, 3, 10.0, 20.0, 60.0, 0.3, 2e3, cl, Om)
        ref = np.concatenate([r, r.conj()])  # the real system carries the complex one and its conjugate
        dist = np.abs(lam[:, None] - ref[None, :])
        assert np.max(np.min(dist, 1)) < 1e-9 * np.abs(ref).max()
        assert np.max(np.min(dist, 0)) < 1e-9 * np.abs(ref).max()


def test_undamped_isotropic_boundaries_are_the_double_roots_of_the_quartic():
    """Without damping: neutral (Re = 0) outside the range, unstable inside, the range's
    ends the speeds where two real frequencies coalesce."""
    m, k, N, mb, S, I, e = 100.0, 1e5, 3, 10.0, 20.0, 60.0, 0.3
    gr = _model()
    mt = m + N * mb
    eps = N * S**2 / (2 * mt * I)

    def disc(Om):  # product of squared root differences: < 0 exactly when one pair is complex
        nu2 = e * S * Om**2 / I
        p = np.poly1d([-1.0, 0.0, k / mt]) * np.poly1d([-1.0, 2 * Om, nu2 - Om**2]) - np.poly1d([eps, 0, 0, 0, 0])
        r = p.roots
        return np.real(np.prod([(a - b) ** 2 for a, b in itertools.combinations(r, 2)]))

    speeds = np.linspace(1.0, 150.0, 300)
    d = np.array([disc(o) for o in speeds])
    ch = np.flatnonzero(np.sign(d[1:]) != np.sign(d[:-1]))
    assert ch.size == 2
    lo, hi = (brentq(disc, speeds[i], speeds[i + 1], xtol=1e-14) for i in ch)
    rng = G.unstable_range(gr)
    print(f"isotropic: range {float(rng.lo):.10f} .. {float(rng.hi):.10f} rad/s, quartic {lo:.10f} .. {hi:.10f}")
    assert abs(float(rng.lo) / lo - 1) < 1e-10 and abs(float(rng.hi) / hi - 1) < 1e-10
    w = G.hub_frequencies(gr).max()
    for Om in np.linspace(2.0, 150.0, 75):
        s = float(G.max_real_part(Om, gr))
        if lo + 1e-3 < Om < hi - 1e-3:
            assert s > 1e-3
        else:
            assert abs(s) < 1e-10 * w


def _floquet_max_rate(gr, Om):
    """Largest log|rho| / T of the individual-blade equations (period T = 2 pi / Om)."""
    g = G._np(gr)
    Ms, Cs, Ks = g.support.mass, g.support.damping, g.support.stiffness
    r = g.rotor
    N = int(r.n_blades)
    Kz = r.lag_stiffness + r.offset * r.first_moment * Om**2
    n = 2 + N
    S = r.first_moment

    def mats(t):
        psi = Om * t + 2 * np.pi * np.arange(N) / N
        sn, cs = np.sin(psi), np.cos(psi)
        M = np.zeros((n, n))
        C = np.zeros((n, n))
        K = np.zeros((n, n))
        M[:2, :2] = Ms + N * r.mass * np.eye(2)
        C[:2, :2], K[:2, :2] = Cs, Ks
        M[0, 2:], M[1, 2:] = -S * sn, S * cs  # hub: S sum d2/dt2 (-zeta sin psi, zeta cos psi)
        C[0, 2:], C[1, 2:] = -2 * S * Om * cs, -2 * S * Om * sn
        K[0, 2:], K[1, 2:] = S * Om**2 * sn, -S * Om**2 * cs
        M[2:, 0], M[2:, 1] = -S * sn, S * cs  # blades: S (-u1'' sin psi + u2'' cos psi)
        M[2:, 2:] = r.inertia * np.eye(N)
        C[2:, 2:] = r.lag_damping * np.eye(N)
        K[2:, 2:] = Kz * np.eye(N)
        return M, C, K

    def rhs(t, y):
        Y = y.reshape(2 * n, 2 * n)
        M, C, K = mats(t)
        acc = -np.linalg.solve(M, C @ Y[n:] + K @ Y[:n])
        return np.concatenate([Y[n:], acc]).ravel()

    T = 2 * np.pi / Om
    sol = solve_ivp(rhs, (0.0, T), np.eye(2 * n).ravel(), method="DOP853", rtol=1e-12, atol=1e-13)
    rho = np.linalg.eigvals(sol.y[:, -1].reshape(2 * n, 2 * n))
    return float(np.max(np.log(np.abs(rho)) / T))


@pytest.mark.parametrize("N,damped", [(3, False), (3, True), (4, True)])
def test_coleman_model_matches_floquet_analysis_of_the_blade_equations(N, damped):
    """Anisotropic support: the multi-blade transformation is exact (N >= 3), the real parts
    of the Floquet exponents are those of the Coleman eigenvalues (and of the collective /
    differential lag modes, which do not move the hub)."""
    C, cl = (((200.0, 30.0), (30.0, 400.0)), 300.0) if damped else (((0, 0), (0, 0)), 0.0)
    gr = _model(M=((90.0, 5.0), (5.0, 120.0)), K=((1.3e5, 1e4), (1e4, 2.6e5)), C=C, N=N, kl=500.0, cl=cl)
    rotor = G._np(gr).rotor
    for Om in (25.0, 40.0, 60.0):
        coleman = float(G.max_real_part(Om, gr))
        Kz = rotor.lag_stiffness + rotor.offset * rotor.first_moment * Om**2
        collective = np.roots([rotor.inertia, rotor.lag_damping, Kz]).real.max()
        fl = _floquet_max_rate(gr, Om)
        print(f"N={N} damped={damped} Omega={Om}: Coleman {coleman:.9f}, collective {collective:.6f}, "
              f"Floquet {fl:.9f} 1/s")
        assert abs(max(coleman, collective) - fl) < 1e-7 * max(1.0, abs(fl))


def test_damped_boundary_is_the_zero_crossing_and_its_derivatives():
    C = ((300.0, 0.0), (0.0, 500.0))
    gr = _model(M=((90.0, 0.0), (0.0, 120.0)), K=((1.3e5, 0.0), (0.0, 2.6e5)), C=C, cl=400.0, kl=300.0)
    rng = G.unstable_range(gr)
    for Om, sign in ((float(rng.lo), 0), (float(rng.hi), 0), (float(rng.lo) - 0.01, -1), (float(rng.lo) + 0.01, 1)):
        s = float(G.max_real_part(Om, gr))
        assert abs(s) < 1e-11 if sign == 0 else np.sign(s) == sign
    for field, h in (("lag_damping", 1e-2), ("lag_stiffness", 1e-2), ("mass", 1e-5)):
        def f(x, field=field):
            r = G.unstable_range(gr._replace(rotor=gr.rotor._replace(**{field: x})))
            return r.lo, r.hi
        x0 = getattr(gr.rotor, field)
        _, d = jax.jvp(f, (x0,), (1.0,))
        fd = [(a - b) / (2 * h) for a, b in zip(f(x0 + h), f(x0 - h))]
        print(f"damped: d(lo, hi)/d{field} = {float(d[0]):.10g}, {float(d[1]):.10g}; FD {fd[0]:.10g}, {fd[1]:.10g}")
        for a, b in zip(d, fd):
            assert abs(float(a) / float(b) - 1) < 1e-6
    # reverse mode through the support damping matrix
    gC = jax.grad(lambda c: G.unstable_range(gr._replace(support=gr.support._replace(damping=c))).lo)(
        gr.support.damping)
    h = 1e-3
    E = np.zeros((2, 2))
    E[1, 1] = h
    fd = (G.unstable_range(gr._replace(support=gr.support._replace(damping=gr.support.damping + E))).lo
          - G.unstable_range(gr._replace(support=gr.support._replace(damping=gr.support.damping - E))).lo) / (2 * h)
    assert abs(float(gC[1, 1]) / float(fd) - 1) < 1e-6


def test_damping_in_both_rotor_and_support_is_needed():
    """Coleman / Deutsch: lag damping alone leaves the coalescence unstable, support damping
    alone destabilises the regressing lag mode (a negative-energy mode for nu < 1) at every
    speed below the range; enough of both removes the instability."""
    lo0 = float(G.unstable_range(_model()).lo)
    for cl in (10.0, 1e3, 1e4):
        assert float(G.max_real_part(lo0 * 1.2, _model(cl=cl))) > 0
    rng = G.unstable_range(_model(C=((500.0, 0.0), (0.0, 500.0))))
    assert float(rng.lo) == 0.0 and float(G.max_real_part(0.3 * lo0, _model(C=((500.0, 0.0), (0.0, 500.0))))) > 0
    with pytest.raises(ValueError, match="no unstable speed"):
        G.unstable_range(_model(C=((5e3, 0.0), (0.0, 5e3)), cl=3e3), Omega_max=300.0)


def test_max_real_part_derivatives_against_finite_differences():
    gr = _model(M=((90.0, 0.0), (0.0, 120.0)), K=((1.3e5, 0.0), (0.0, 2.6e5)), C=((300.0, 0.0), (0.0, 500.0)),
                cl=400.0, kl=300.0)
    Om = 40.0
    d_Om, d_c = jax.grad(lambda o, c: G.max_real_part(o, gr._replace(rotor=gr.rotor._replace(lag_damping=c))),
                         (0, 1))(Om, 400.0)
    h = 1e-4
    fd_Om = (float(G.max_real_part(Om + h, gr)) - float(G.max_real_part(Om - h, gr))) / (2 * h)
    f = lambda c: float(G.max_real_part(Om, gr._replace(rotor=gr.rotor._replace(lag_damping=c))))  # noqa: E731
    fd_c = (f(400.0 + 1e-2) - f(400.0 - 1e-2)) / 2e-2
    assert abs(float(d_Om) / fd_Om - 1) < 1e-7 and abs(float(d_c) / fd_c - 1) < 1e-7


# -- (b), (d) the windmill ---------------------------------------------------------------

@pytest.fixture(scope="module")
def windmill():
    model, params, ids = W.build_windmill("rigid", omega=0.0, perturbation=0.0)
    return model, params, ids, G.from_windmill(model, params, ids)


def test_windmill_rotor_data_from_the_model(windmill):
    _, _, _, gr = windmill
    m = W.BLADE["mass"] * W.SPAN
    ref = (3.0, m, m * W.SPAN / 2, m * W.SPAN**2 / 3 + W.BLADE["J"][1] * W.SPAN, W.HINGE_OFFSET)
    got = tuple(float(x) for x in gr.rotor[:5])
    assert np.allclose(got, ref, rtol=1e-12)


def test_windmill_unstable_range_against_time_simulation_facts(windmill):
    model, params, ids, gr = windmill
    rng = G.unstable_range(gr)
    rate30, w30 = G.unstable_frequency(30.0, gr)
    rate20, _ = G.unstable_frequency(20.0, gr)
    full = G.unstable_range(G.from_windmill(model, params, ids, reduction="none"), Omega_max=4 * rng.hi)
    print(f"windmill: hub frequencies {G.hub_frequencies(gr)} rad/s; unstable {float(rng.lo):.6f} .. "
          f"{float(rng.hi):.6f} rad/s (whole support: {float(full.lo):.6f} .. {float(full.hi):.6f}); at 30 rad/s "
          f"growth {rate30:.5f} 1/s at {w30:.4f} rad/s")
    assert float(rng.lo) < 30.0 < float(rng.hi) and float(rng.lo) > 20.0
    assert abs(rate20) < 1e-9  # neutral (the time simulation: -0.002 1/s, the integrator's dissipation)
    assert 24.0 < float(rng.lo) < 26.0  # onset bracketed by the time simulations
    # the regressing lag whirl Omega (1 - nu), nu^2 = e S / I (rigid articulated blade)
    _, _, S, I, e = (float(x) for x in gr.rotor[:5])
    assert abs(w30 / (30.0 * (1 - np.sqrt(e * S / I))) - 1) < 0.10
    # the Guyan condensation at the hub against the whole support: within 0.5 % at the onset
    assert abs(float(full.lo) / float(rng.lo) - 1) < 5e-3
    assert abs(G.unstable_frequency(30.0, G.from_windmill(model, params, ids, reduction="none"))[1] / w30 - 1) < 5e-3


def test_windmill_boundary_gradients_against_finite_differences(windmill):
    model, params, ids, gr = windmill
    tower = [b for b in model.beam_ids if b[0] == "tower"]
    ih = list(np.asarray(model.body_nodes)).index(model.node("hub"))

    def by_tower_scale(s):
        r = G.unstable_range(G.from_windmill(model, G.scale_beam_stiffness(model, params, tower, s), ids))
        return r.lo, r.hi

    def by_hub_mass(dm):
        p = params._replace(bodies=params.bodies._replace(mass=params.bodies.mass.at[ih].add(dm)))
        r = G.unstable_range(G.from_windmill(model, p, ids))
        return r.lo, r.hi

    for name, f, x0, h in (("tower stiffness scale", by_tower_scale, 1.0, 1e-4), ("hub mass", by_hub_mass, 0.0, 2e-3)):
        val, d = jax.jvp(f, (x0,), (1.0,))
        fd = [(float(a) - float(b)) / (2 * h) for a, b in zip(f(x0 + h), f(x0 - h))]
        print(f"d(lo, hi)/d({name}) = {float(d[0]):.10g}, {float(d[1]):.10g}; central FD {fd[0]:.10g}, {fd[1]:.10g}")
        for a, b in zip(d, fd):
            assert abs(float(a) / b - 1) < 1e-6
    # reverse mode through the Params pytree: the hub-mass entry
    g = jax.grad(lambda p: G.unstable_range(G.from_windmill(model, p, ids)).lo)(params)
    assert abs(float(g.bodies.mass[ih]) / float(jax.jvp(by_hub_mass, (0.0,), (1.0,))[1][0]) - 1) < 1e-9
    # similarity: all the support's beams stiffer by s -> every boundary times sqrt(s)
    allb = lambda s: G.unstable_range(G.from_windmill(model, G.scale_beam_stiffness(model, params, model.beam_ids, s),  # noqa: E731
                                                      ids)).lo
    val, d = jax.jvp(allb, (1.0,), (1.0,))
    assert abs(float(d) / (0.5 * float(val)) - 1) < 1e-9
    assert abs(float(allb(2.0)) / (np.sqrt(2.0) * float(val)) - 1) < 1e-9


# -- (c) time simulations on both sides of the boundary ------------------------------------

@pytest.mark.slow
def test_time_simulation_on_both_sides_of_the_predicted_onset(windmill):
    _, _, _, gr = windmill
    lo = float(G.unstable_range(gr).lo)
    for Om, t_end in ((lo - 0.5, 6.0), (lo + 0.5, 4.0), (30.0, 2.5)):
        rate_pred, w_pred = G.unstable_frequency(Om, gr)
        out, _, sim, _ = W.run_case("vacuum-unstable", "rigid", omega=Om, t_end=t_end)
        from jfvbeam.analyses.stability import growth_rate

        g = growth_rate(out["time"], out["hub_path"], t_start=0.3, t_stop=t_end)
        print(f"Omega {Om:.4f} rad/s: time simulation growth {g.rate:+.5f} 1/s at {abs(2 * np.pi * g.frequency):.4f} "
              f"rad/s; Coleman {rate_pred:+.5f} 1/s at {w_pred:.4f} rad/s")
        if rate_pred < 1e-9:  # neutral: the integrator's dissipation only
            assert abs(g.rate) < 5e-3
        else:
            # measured: +1.0375 vs +1.0097 1/s at lo + 0.5, 3.5033 vs 3.5016 1/s at 30 rad/s
            assert abs(g.rate / rate_pred - 1) < 0.05
            assert abs(abs(2 * np.pi * g.frequency) / w_pred - 1) < 0.005
