"""Time integrators on a linear oscillator built from the library.

Model: one massless beam element of length L along x, clamped at the root, with a point
mass M on its tip and no other inertia (the middle node is a static, massless node).
For a purely axial motion the finite-volume strain is ``eps1 = u'`` exactly (no rotation),
the massless middle node keeps the strain uniform, so the tip obeys exactly
``M x'' + (EA / L) x = 0`` -- a linear single-dof oscillator, at any amplitude.

References, independent of the library's code:

* the published definitions of the schemes (MBDyn's two-step "ms" method with the
  coefficients of Masarati, Lanz & Mantegazza 2001 as listed in shared/references.md;
  generalised-alpha of Chung & Hulbert 1993 in the Arnold & Bruls 2007 form; the
  trapezoidal rule; implicit Euler), re-implemented here in a few lines of numpy:
  their characteristic roots give the spectral radius, the numerical period and damping,
  and their recurrence gives the exact discrete solution;
* the exact solution ``x = (v0 / w) sin(w t)``.

The helpers (scheme roots, SDOF recurrences, matrix-pencil pole estimation) are also
used by ``test_dynamics_mbdyn.py``, ``test_dynamics_cantilever.py`` and
``test_dynamics_viscoelastic.py``.

Compilation: ``simulate`` compiles once per (model, integrator, save_every, number of
outputs); every run here uses ``N_OUT`` outputs with ``save_every = 1`` and changes only
``dt`` and ``rho_inf`` (traced), so each integrator compiles once.
"""

from __future__ import annotations

import numpy as np
import pytest

import jfvbeam as jf

# ----------------------------------------------------------------------------------------
# independent implementations of the schemes (numpy)
# ----------------------------------------------------------------------------------------


def ms_coefficients(rho):
    """Constant-step coefficients (a1, a2, b0, b1, b2) of MBDyn's ms method (references.md)."""
    r2 = (1.0 - rho) ** 2
    den = 4.0 - r2
    beta = (3.0 * r2 + 8.0 * rho - 4.0) / den
    delta = r2 / (2.0 * den)
    return 1.0 - beta, beta, delta + 0.5, beta / 2.0 + 0.5 - 2.0 * delta, beta / 2.0 + delta


def lmm_coefficients(kind, rho):
    if kind == "ms":
        return ms_coefficients(rho)
    if kind == "trapezoidal":
        return 1.0, 0.0, 0.5, 0.5, 0.0
    if kind == "euler":
        return 1.0, 0.0, 1.0, 0.0, 0.0
    raise ValueError(kind)


def galpha_parameters(rho):
    """Chung & Hulbert (1993): alpha_m, alpha_f, gamma, beta for a given rho_inf."""
    am = (2.0 * rho - 1.0) / (rho + 1.0)
    af = rho / (rho + 1.0)
    gamma = 0.5 - am + af
    beta = 0.25 * (gamma + 0.5) ** 2
    return am, af, gamma, beta


def galpha_amplification(rho, w, zeta, h):
    """Amplification matrix of (x, v, a, aa) for ``x'' + 2 zeta w x' + w^2 x = 0``.

    Arnold & Bruls (2007) form: Newmark formulas on the algorithmic acceleration ``aa``,
    ``(1 - am) aa_{n+1} + am aa_n = (1 - af) a_{n+1} + af a_n``, equilibrium at t_{n+1}.
    """
    am, af, g, be = galpha_parameters(rho)
    A = np.array([[1.0, 0.0, 0.0, -h * h * be],
                  [0.0, 1.0, 0.0, -h * g],
                  [0.0, 0.0, -(1.0 - af), 1.0 - am],
                  [w * w, 2.0 * zeta * w, 1.0, 0.0]])
    B = np.array([[1.0, h, 0.0, h * h * (0.5 - be)],
                  [0.0, 1.0, 0.0, h * (1.0 - g)],
                  [0.0, 0.0, af, -am],
                  [0.0, 0.0, 0.0, 0.0]])
    return np.linalg.solve(A, B)


def scheme_roots(kind, rho, w, zeta, h):
    """Characteristic roots of a scheme applied to ``x'' + 2 zeta w x' + w^2 x = 0``.

    Linear multistep methods (ms, trapezoidal, euler) act on the first-order form; they
    decouple on its eigenvalues ``lam``: ``(1 - b0 h lam) z^2 - (a1 + b1 h lam) z - (a2 +
    b2 h lam) = 0`` (one root is spurious for ms).  Generalised-alpha: eigenvalues of the
    amplification matrix (one is identically zero, since a_n is fixed by x_n and v_n).
    """
    if kind == "galpha":
        z = np.linalg.eigvals(galpha_amplification(rho, w, zeta, h))
        return z[np.abs(z) > 1e-13]
    a1, a2, b0, b1, b2 = lmm_coefficients(kind, rho)
    lams = np.roots([1.0, 2.0 * zeta * w, w * w])
    out = []
    for lam in lams:
        out.extend(np.roots([1.0 - b0 * h * lam, -(a1 + b1 * h * lam), -(a2 + b2 * h * lam)]))
    z = np.array(out)
    return z[np.abs(z) > 1e-13]


def spectral_radius(kind, rho, w, zeta, h):
    return float(np.max(np.abs(scheme_roots(kind, rho, w, zeta, h))))


def principal_root(kind, rho, w, zeta, h):
    """The root that approximates ``exp(lam h)``, ``lam = -zeta w + i w sqrt(1 - zeta^2)``."""
    lam = complex(-zeta * w, w * np.sqrt(1.0 - zeta * zeta))
    z = scheme_roots(kind, rho, w, zeta, h)
    return z[np.argmin(np.abs(z - np.exp(lam * h)))]


def numerical_frequency(kind, rho, w, h, zeta=0.0):
    """Angular frequency (rad/s) of the discrete solution of an oscillator of frequency w."""
    return abs(np.angle(principal_root(kind, rho, w, zeta, h))) / h


def true_frequency(kind, rho, w_bar, h):
    """Inverse of :func:`numerical_frequency`: the oscillator frequency whose discrete
    solution oscillates at ``w_bar`` (undoes the integrator's period error)."""
    from scipy.optimize import brentq

    return brentq(lambda w: numerical_frequency(kind, rho, w, h) - w_bar, 0.5 * w_bar, 2.0 * w_bar, xtol=1e-14,
                  rtol=1e-15)


def sdof_recurrence(kind, rho, w, zeta, h, n, x0, v0):
    """Discrete solution (x_k, v_k), k = 0..n, of ``x'' + 2 zeta w x' + w^2 x = 0``.

    ms starts with one trapezoidal step (as jfvbeam documents: same order, no start-up
    transient); generalised-alpha starts from ``aa_0 = a_0``.
    """
    acc = lambda x, v: -(w * w) * x - 2.0 * zeta * w * v
    xs, vs = [x0], [v0]
    if kind == "galpha":
        T = galpha_amplification(rho, w, zeta, h)
        s = np.array([x0, v0, acc(x0, v0), acc(x0, v0)])
        for _ in range(n):
            s = T @ s
            xs.append(s[0])
            vs.append(s[1])
        return np.array(xs), np.array(vs)

    def lmm_step(coef, xk, vk, ak, xm, vm, am_):
        # y_{k+1} = a1 y_k + a2 y_{k-1} + h (b0 y'_{k+1} + b1 y'_k + b2 y'_{k-1}) for y = (x, v),
        # y' = (v, acc(x, v)): linear in (x_{k+1}, v_{k+1}).
        a1, a2, b0, b1, b2 = coef
        rx = a1 * xk + a2 * xm + h * (b1 * vk + b2 * vm)
        rv = a1 * vk + a2 * vm + h * (b1 * ak + b2 * am_)
        # x = rx + h b0 v ;  v = rv + h b0 (-w^2 x - 2 zeta w v)
        M = np.array([[1.0, -h * b0], [h * b0 * w * w, 1.0 + h * b0 * 2.0 * zeta * w]])
        return np.linalg.solve(M, [rx, rv])

    a = [acc(x0, v0)]
    coef = lmm_coefficients(kind, rho)
    trap = lmm_coefficients("trapezoidal", 1.0)
    for k in range(n):
        c = trap if (kind == "ms" and k == 0) else coef
        xm, vm, am_ = (xs[k - 1], vs[k - 1], a[k - 1]) if k > 0 else (0.0, 0.0, 0.0)
        x1, v1 = lmm_step(c, xs[k], vs[k], a[k], xm, vm, am_)
        xs.append(x1)
        vs.append(v1)
        a.append(acc(x1, v1))
    return np.array(xs), np.array(vs)


def matrix_pencil(signals, rank_tol=1e-9, max_rank=None):
    """Poles ``z`` and amplitudes of ``sum_j c_j z_j^k`` fitted to equally spaced samples.

    Matrix-pencil method (Hua & Sarkar 1990) with a truncated SVD; several signals with
    the same poles (e.g. x and v of one oscillator) are stacked.  Returns (poles, weights)
    with the weight of each pole = its largest amplitude over the signals.
    """
    sigs = [np.asarray(s, float) for s in (signals if isinstance(signals, (list, tuple)) else [signals])]
    n = len(sigs[0])
    Lp = n // 2
    rows = []
    for s in sigs:
        s = s / max(np.max(np.abs(s)), 1e-300)
        rows.append(np.array([s[i:i + Lp + 1] for i in range(n - Lp)]))
    Y = np.vstack(rows)
    _, sv, Vt = np.linalg.svd(Y, full_matrices=False)
    M = int(np.sum(sv > rank_tol * sv[0]))
    if max_rank is not None:
        M = min(M, max_rank)
    V = Vt[:M].T
    z = np.linalg.eigvals(np.linalg.pinv(V[:-1]) @ V[1:])
    Z = np.vander(z, n, increasing=True).T
    amp = np.zeros(len(z))
    for s in sigs:
        c = np.linalg.lstsq(Z, s.astype(complex), rcond=None)[0]
        amp = np.maximum(amp, np.abs(c))
    return z, amp


def dominant_frequency(signal, h, rank_tol=1e-9):
    """Angular frequency (rad/s) and pole of the largest oscillating component of a signal."""
    z, amp = matrix_pencil(signal, rank_tol)
    osc = (np.abs(np.angle(z)) > 1e-6) & (np.abs(np.angle(z)) < np.pi / 2)  # spurious roots of ms lie near -a2
    i = np.argmax(np.where(osc, amp, -1.0))
    return abs(np.angle(z[i])) / h, z[i]


# ----------------------------------------------------------------------------------------
# the oscillator model
# ----------------------------------------------------------------------------------------
# omega = 1000 rad/s: the elastic forces stay far above Newton's absolute residual floor
# (rtol x force scale = 1e-10 x 9.81 M N, i.e. 1e-15 m of tip displacement) at every step used
L, M_TIP, K = 1.0, 1.0, 1e6  # m, kg, N/m
OMEGA = np.sqrt(K / M_TIP)
N_OUT = 512  # outputs (= steps, save_every = 1) of every run: one compilation per integrator


def build_oscillator():
    b = jf.ModelBuilder()
    # only EA matters (axial motion); the other stiffnesses carry no load
    sec = jf.Section.from_constants(K * L, 1.0, 1.0, 1.0, 1.0, 1.0)
    b.add_node("root", (0.0, 0.0, 0.0))
    b.add_node("mid", (L / 2, 0.0, 0.0))
    b.add_node("tip", (L, 0.0, 0.0))
    b.add_beam("bar", ("root", "mid", "tip"), sec)
    b.add_clamp("root")
    b.add_mass("tip", M_TIP)
    return b.build()


def with_velocity(model, params, v0):
    """Initial axial velocity v0 of the tip (v0 / 2 of the massless middle node: uniform strain rate)."""
    v = np.zeros((model.n_nodes, 3))
    v[model.node("mid"), 0] = 0.5 * v0
    v[model.node("tip"), 0] = v0
    return params._replace(nodes=params.nodes._replace(velocity=np.asarray(v)))


@pytest.fixture(scope="module")
def oscillator():
    return build_oscillator()


# the runs are compared with the published recurrences to round-off: Newton to 1e-10
# (simulate's default stops at 1e-8 of the force scale)
TIGHT_NEWTON = jf.NewtonOptions(rtol=1e-10, xtol=1e-10, max_iter=25, jacobian_reuse=4)


def run(oscillator, kind, h, rho=0.6, v0=0.1, n=N_OUT):
    model, params = oscillator
    sim = jf.simulate(model, with_velocity(model, params, v0), n * h, h, integrator=kind, rho_inf=rho,
                      newton_options=TIGHT_NEWTON)
    i = model.node("tip")
    return sim.time, sim.position[:, i, 0] - L, sim.velocity[:, i, 0], sim


# ----------------------------------------------------------------------------------------
# checks of the reference implementations against closed forms (no library involved)
# ----------------------------------------------------------------------------------------
def test_reference_schemes_closed_forms():
    # rho_inf = 0 of ms is BDF2 (references.md)
    np.testing.assert_allclose(ms_coefficients(0.0)[:3], (4 / 3, -1 / 3, 2 / 3), rtol=0, atol=1e-15)
    np.testing.assert_allclose(ms_coefficients(0.6), (2 / 3, 1 / 3, 0.5208333333333334, 0.625, 0.1875), rtol=1e-15)
    for h in (0.05, 0.3, 1.0):
        # trapezoidal: |z| = 1 and w_bar h = 2 atan(w h / 2); euler: z = 1 / (1 - i w h)
        np.testing.assert_allclose(numerical_frequency("trapezoidal", 1.0, 1.0, h) * h, 2 * np.arctan(h / 2), rtol=1e-13)
        np.testing.assert_allclose(spectral_radius("trapezoidal", 1.0, 1.0, 0.0, h), 1.0, rtol=1e-13)
        np.testing.assert_allclose(principal_root("euler", 0, 1.0, 0.0, h), 1 / (1 - 1j * h), rtol=1e-13)
        # generalised-alpha with rho_inf = 1 is the trapezoidal rule
        np.testing.assert_allclose(numerical_frequency("galpha", 1.0, 1.0, h), numerical_frequency("trapezoidal", 1, 1, h),
                                   rtol=1e-12)
    # the trapezoidal solution of x'' + w^2 x = 0 from x0 = 0, v0 is exactly
    # x_k = (v0 / w) sin(w_bar k h) with tan(w_bar h / 2) = w h / 2 (a check of the recurrence)
    for kind, rho in (("trapezoidal", 1.0), ("galpha", 1.0), ("ms", 1.0)):
        h = 0.3
        x, v = sdof_recurrence(kind, rho, 2.0, 0.0, h, 100, 0.0, 1.0)
        wb = 2 * np.arctan(2.0 * h / 2) / h
        np.testing.assert_allclose(x, 0.5 * np.sin(wb * h * np.arange(101)), rtol=0, atol=1e-13)


# ----------------------------------------------------------------------------------------
# (a) spectral radius for w h -> infinity
# ----------------------------------------------------------------------------------------
WH_INF = 1e4  # "w h -> infinity"; the roots' modulus approaches rho_inf like (w h)^-1/2


@pytest.mark.parametrize("kind", ["ms", "galpha"])
def test_spectral_radius_at_large_step(oscillator, kind):
    h = WH_INF / OMEGA
    for rho in (0.0, 0.3, 0.6, 1.0):
        # steps used: the amplitude falls like rho^k; stop at ~1e-4 of it (>= 10 samples for
        # a 4-pole fit), far above round-off
        n_fit = 16 if rho >= 0.6 else (10 if rho > 0 else 6)
        t, x, v, sim = run(oscillator, kind, h, rho=rho, v0=1.0)
        assert sim.status == jf.Status.SUCCESS
        # the library's discrete solution is the published scheme's, to round-off
        # (the linear step is solved exactly by the first Newton iteration); the step matrix
        # has condition ~ (w h)^2 = 1e8, so round-off is ~ 1e8 eps ~ 1e-8 of the amplitude
        xr, vr = sdof_recurrence(kind, rho, OMEGA, 0.0, h, n_fit, 0.0, 1.0)
        scale = np.max(np.abs(xr))
        np.testing.assert_allclose(x[: n_fit + 1], xr, rtol=0, atol=1e-8 * scale)
        rho_exact = spectral_radius(kind, rho, OMEGA, 0.0, h)
        if rho > 0:
            # measured: poles of the free response over the first steps (x and v share them)
            z, amp = matrix_pencil([x[: n_fit + 1], v[: n_fit + 1]], rank_tol=1e-8)
            rho_meas = np.max(np.abs(z[amp > 1e-6 * amp.max()]))
        else:
            # rho_inf = 0 annihilates the response within a few steps (the amplification
            # matrix is nilpotent at w h = inf), too fast for a pole fit: measure the mean
            # decay per step between two blocks of d steps (d = number of poles) after the
            # start-up, on the velocity (no round-off offset, unlike the positions L + x)
            d = 4 if kind == "ms" else 3
            rho_meas = (np.linalg.norm(v[2 + d: 2 + 2 * d]) / np.linalg.norm(v[2: 2 + d])) ** (1.0 / d)
        print(f"{kind} rho_inf={rho}: measured spectral radius at w h = {WH_INF:g}: {rho_meas:.6f} "
              f"(scheme at this w h: {rho_exact:.6f})")
        if rho > 0:
            # the measured radius is the scheme's at this w h.  The poles are a near-double
            # pair (split ~1e-2), which a fit moves by O(sqrt(data error)): with the data
            # exact to 1e-9 (checked above) that is <= 1e-4
            assert abs(rho_meas - rho_exact) < 2e-4
        # and equals rho_inf up to the finite-w h splitting of the double root at infinity,
        # O((w h)^-1/2) = 1e-2 here (for rho_inf = 0 the block estimate adds a factor
        # <= (d + 1)^(1/d) from the polynomial growth of a defective eigenvalue: allow 2e-2)
        assert abs(rho_meas - rho) < (1.0 if rho > 0 else 2.0) / np.sqrt(WH_INF)


# ----------------------------------------------------------------------------------------
# (b) order of accuracy
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind,rho,wh0,order", [
    ("ms", 0.6, 0.1, 2), ("ms", 0.0, 0.1, 2), ("galpha", 0.6, 0.1, 2), ("galpha", 0.0, 0.1, 2),
    ("trapezoidal", 1.0, 0.1, 2), ("euler", 0.0, 0.02, 1),
])
def test_order_of_accuracy(oscillator, kind, rho, wh0, order):
    v0 = 100.0  # amplitude v0 / w = 0.1 m: round-off of the positions (~1 m) stays < 1e-14 of it
    hs = wh0 / OMEGA / 2.0 ** np.arange(4)
    T = N_OUT * hs[-1]  # common window: every run covers it (all runs have N_OUT steps)
    errs = []
    for h in hs:
        t, x, v, _ = run(oscillator, kind, h, rho=rho, v0=v0)
        k = t <= T * (1 + 1e-12)
        exact = v0 / OMEGA * np.sin(OMEGA * t[k])
        e = np.max(np.abs(x[k] - exact)) / (v0 / OMEGA)
        # the error is the scheme's own (not a solver artefact): same as the numpy recurrence
        # to the round-off of the positions (eps L per step, coherent over N_OUT steps, x 10)
        xr, _ = sdof_recurrence(kind, rho, OMEGA, 0.0, h, int(k.sum()) - 1, 0.0, v0)
        e_ref = np.max(np.abs(xr - exact)) / (v0 / OMEGA)
        assert abs(e - e_ref) < 10 * N_OUT * np.finfo(float).eps * L / (v0 / OMEGA)
        errs.append(e)
    errs = np.array(errs)
    p = np.log2(errs[:-1] / errs[1:])
    print(f"{kind} rho={rho}: w h = {OMEGA * hs}, max error over t <= {T:.3g} s: {errs}, observed orders {p}")
    # the leading error term dominates; the next one is relatively O(w h) (for rho_inf < 1
    # the numerical damping, O((w h)^3), against the O((w h)^2) period error), <= 0.1 at
    # the coarsest step, which moves log2 of an error ratio by <= 0.1 / (2 ln 2) = 0.07
    assert np.all(np.abs(p - order) < 0.07)


# ----------------------------------------------------------------------------------------
# (c) period error as a function of w h
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind,rho", [("ms", 0.6), ("ms", 0.0), ("galpha", 0.6), ("galpha", 0.0),
                                      ("trapezoidal", 1.0), ("euler", 0.0)])
def test_period_error(oscillator, kind, rho):
    whs = np.array([0.05, 0.1, 0.2, 0.4, 0.8])
    rel = []
    for wh in whs:
        h = wh / OMEGA
        t, x, v, _ = run(oscillator, kind, h, rho=rho, v0=100.0)
        n = min(N_OUT, int(np.ceil(4 * np.pi / wh)) + 8)  # about two periods
        w_meas, _ = dominant_frequency([x[: n + 1], v[: n + 1]], h, rank_tol=1e-8)
        w_formula = numerical_frequency(kind, rho, OMEGA, h)
        rel.append(OMEGA / w_meas - 1.0)  # relative period error T_num / T - 1
        # measured = the scheme's characteristic root (the pencil fit is exact to ~1e-10)
        assert abs(w_meas / w_formula - 1.0) < 1e-8
        if kind == "trapezoidal":  # closed form: w_bar h = 2 atan(w h / 2)
            assert abs(w_meas * h - 2 * np.arctan(wh / 2)) < 1e-8 * wh
        if kind == "euler":  # closed form: w_bar h = atan(w h)
            assert abs(w_meas * h - np.arctan(wh)) < 1e-8 * wh
    rel = np.array(rel)
    c = rel / whs**2
    print(f"{kind} rho={rho}: w h = {whs}: relative period error {rel}, / (w h)^2 = {c}")
    # period error grows monotonically and is O((w h)^2): the ratio tends to a constant
    # (c(wh) = c0 + O((w h)^2): it changes by < 5% between w h = 0.05 and 0.1)
    assert np.all(np.diff(rel) > 0) and np.all(rel > 0)
    assert abs(c[1] / c[0] - 1.0) < 0.05
    if kind in ("trapezoidal", "euler") or (kind == "galpha" and rho == 1.0):
        # known leading coefficients: trapezoidal 1/12, implicit Euler 1/3
        c0 = 1 / 12 if kind != "euler" else 1 / 3
        assert abs(c[0] / c0 - 1.0) < 0.01


# ----------------------------------------------------------------------------------------
# energy of the discrete solution
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind,rho", [("trapezoidal", 1.0), ("galpha", 1.0), ("ms", 1.0), ("ms", 0.6), ("ms", 0.0),
                                      ("galpha", 0.6)])
def test_energy_of_linear_oscillator(oscillator, kind, rho):
    """The library's energies are M v^2 / 2 and k x^2 / 2 (massless middle node, uniform
    strain); with rho_inf = 1 the trapezoidal rule conserves them exactly on a linear
    system; ms with rho_inf <= 0.6 dissipates monotonically (its physical energy is
    non-increasing step by step, as its numpy recurrence shows); generalised-alpha's
    physical energy is not monotone for rho_inf < 1 (only its average decays)."""
    v0, wh = 100.0, 0.3
    h = wh / OMEGA
    t, x, v, sim = run(oscillator, kind, h, rho=rho, v0=v0)
    E_exact = 0.5 * M_TIP * v0**2
    # bookkeeping: kinetic from the tip mass, strain energy of the uniformly strained bar
    np.testing.assert_allclose(sim.kinetic_energy, 0.5 * M_TIP * v**2, rtol=0, atol=1e-12 * E_exact)
    np.testing.assert_allclose(sim.strain_energy, 0.5 * K * x**2, rtol=0, atol=1e-10 * E_exact)
    E = sim.total_energy
    d = np.diff(E) / E_exact
    xr, vr = sdof_recurrence(kind, rho, OMEGA, 0.0, h, N_OUT, 0.0, v0)
    dr = np.diff(0.5 * M_TIP * vr**2 + 0.5 * K * xr**2) / E_exact
    print(f"{kind} rho={rho}, w h = {wh}: energy after {N_OUT} steps {E[-1] / E_exact:.9f} E0; largest step increase "
          f"{d.max():.2e} (numpy recurrence {dr.max():.2e})")
    # round-off on energies of the 0.1 m motion of a 1 m bar: ~ eps x (L / amplitude) x N
    tol = 10 * N_OUT * np.finfo(float).eps * L / (v0 / OMEGA)
    if rho == 1.0 and kind != "ms":
        assert np.max(np.abs(E / E_exact - 1)) < tol
    if kind == "ms" and rho <= 0.6:
        assert d.max() < tol
        assert E[-1] < E[0]
    if kind == "galpha" and rho < 1:
        assert dr.max() > 0  # the scheme's own physical energy has increases
        assert E[-1] < E[0]
