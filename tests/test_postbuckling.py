"""Post-buckling of a cantilever column (paper, "Euler Critical Load", Fig. 2).

A dead axial compression P = 1.5 and 2 times the critical load pi^2 EI / (4 L^2) is ramped up
together with a small transverse tip load (1% of P); a second solve, continuing from that
state, removes the transverse load.  Above the critical load the beam stays bent, on the
exact inextensible elastica of a cantilever column (e.g. Timoshenko & Gere, Theory of
Elastic Stability, sec. 2.7): with alpha the tip rotation and k = sin(alpha/2),

    L sqrt(P/EI) = K(k),   x_tip = L (2 E(k)/K(k) - 1),   y_tip = 2 k L / K(k)

(complete elliptic integrals with parameter m = k^2).  The closed form is checked here against
a direct shooting solution of the elastica ODE, which also gives the exact extensible,
shearable answer for the EA, GA used, to show that their effect is below the discretisation
error.  Below the critical load the beam returns to the straight configuration.

The meshes are independent cantilevers, N = 4 and 8 together in one model (one compile,
block-diagonal system), N = 16 in a second one (the dense Newton solve grows like the cube of
the model size, so the finest mesh is kept apart).
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

import jfvbeam as jf

L, EI = 1.0, 1.0
EA = GA = 1e8 * EI / L**2  # extensibility / shear: P/EA ~ 5e-8, below the N = 16 error (~5e-7)
NS = (4, 8, 16)
GROUPS = ((4, 8), (16,))
PCR = np.pi**2 * EI / (4 * L**2)
STEPS = 20


def elastica(P):
    """Exact inextensible elastica: (x_tip, y_tip, alpha) for the column under P > P_cr."""
    K = L * np.sqrt(P / EI)
    m = brentq(lambda mm: ellipk(mm) - K, 1e-15, 1 - 1e-15, xtol=1e-15, rtol=1e-15)
    k = np.sqrt(m)
    return L * (2 * ellipe(m) / ellipk(m) - 1), 2 * k * L / ellipk(m), 2 * np.arcsin(k)


def shooting(P, EA=np.inf, GA=np.inf):
    """Elastica ODE, clamped at s = 0, dead force -P e_x at the tip; bent branch.

    theta' = M/EI with M(s) = P (y_tip - y(s)); x' = (1+eps) cos th - gam sin th,
    y' = (1+eps) sin th + gam cos th with eps = -P cos(th)/EA, gam = P sin(th)/GA.
    Unknown: the root curvature kappa0 (then y_tip = EI kappa0 / P); condition y(L) = y_tip."""

    def run(k0):
        yt = EI * k0 / P

        def rhs(s, z):
            x, y, th = z
            e, g = -P * np.cos(th) / EA, P * np.sin(th) / GA
            return [(1 + e) * np.cos(th) - g * np.sin(th), (1 + e) * np.sin(th) + g * np.cos(th),
                    P * (yt - y) / EI]

        z = solve_ivp(rhs, (0, L), [0.0, 0.0, 0.0], method="DOP853", rtol=1e-13, atol=1e-15).y[:, -1]
        return z, yt

    x0, y0, _ = elastica(P)
    k_guess = P * y0 / EI
    k0 = brentq(lambda k: run(k)[0][1] - run(k)[1], 0.7 * k_guess, 1.3 * k_guess, xtol=1e-15, rtol=1e-15)
    z, yt = run(k0)
    return z[0], z[1], z[2]


class Cantilevers:
    """Independent cantilevers (N elements each) in a few models; solves run on every model."""

    def __init__(self, groups):
        sec = jf.Section.from_constants(EA, GA, GA, EI, EI, EI)
        self.models = []
        for group in groups:
            b = jf.ModelBuilder()
            ids = {}
            for k, n in enumerate(group):
                z = 0.2 * k
                ids[n] = b.add_beam_line(("c", n), (0, 0, z), (L, 0, z), n, sec)
                b.add_clamp(ids[n][0])
                b.add_force(ids[n][-1], load_id=("tip", n))
            self.models.append((b.build(), ids))

    def solve(self, F, states=None, steps=1):
        """{n: StaticSolution}, the tip force F on every cantilever, continuing from ``states``."""
        out = {}
        for k, ((m, p), ids) in enumerate(self.models):
            for n in ids:
                p = jf.set_load(m, p, ("tip", n), force=F)
            st = None if states is None else states[k]
            sol = jf.solve_static(m, p, state=st, steps=steps)
            out.update({n: (sol, ids[n]) for n in ids})
            out[("state", k)] = sol.state
        return out

    def states(self, sols):
        return [sols[("state", k)] for k in range(len(self.models))]


@pytest.fixture(scope="module")
def model():
    return Cantilevers(GROUPS)


def load_path(c, factor, steps=STEPS):
    """Ramp to (-P, 0.01 P), then remove the transverse load from that state."""
    P = factor * PCR
    s1 = c.solve((-P, 0.01 * P, 0.0), steps=steps)
    s2 = c.solve((-P, 0.0, 0.0), states=c.states(s1), steps=5)
    return s1, s2


def test_elastica_formula_against_shooting():
    for f in (1.5, 2.0):
        P = f * PCR
        e = np.array(elastica(P))
        s = np.array(shooting(P))
        np.testing.assert_allclose(s, e, rtol=0, atol=1e-10)


@pytest.mark.parametrize("factor", [1.5, 2.0])
def test_postbuckled_tip_converges_to_elastica(model, factor):
    s1, s2 = load_path(model, factor)
    P = factor * PCR
    xe, ye, alpha = elastica(P)
    xs, ys, _ = shooting(P, EA, GA)
    ext = np.hypot(xs - xe, ys - ye) / L  # effect of finite EA, GA
    errs, rot_errs = [], []
    print(f"\nP = {factor} P_cr: elastica x_tip = {xe:.10f}, y_tip = {ye:.10f}, alpha = {alpha:.10f} rad; "
          f"extensible-shearable shift {ext:.1e} L")
    for n in NS:
        (a, ids), (b, _) = s1[n], s2[n]
        tip = ids[-1]
        x = b.node_position(tip)
        assert x[1] > 0.5 * ye  # stays bent, towards the side pushed by the removed load
        e = np.hypot(x[0] - xe, x[1] - ye) / L
        ea = abs(b.node_rotation_vector(tip)[2] - alpha)
        errs.append(e)
        rot_errs.append(ea)
        # before removal the transverse load bent it further
        assert a.node_position(tip)[1] > x[1]
        print(f"  N = {n:2d}: tip position error {e:.3e} L, tip rotation error {ea:.3e} rad "
              f"({a.load_steps} + {b.load_steps} load steps, {a.iterations} + {b.iterations} Newton iterations)")
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    rrates = np.log2(np.array(rot_errs[:-1]) / np.array(rot_errs[1:]))
    print(f"  observed rates (per halving of the element length): position {np.round(rates, 2)}, "
          f"rotation {np.round(rrates, 2)}")
    assert errs[0] < 5e-4
    assert ext < 0.2 * errs[-1]  # EA, GA effect well below the discretisation error measured
    assert np.all(rates > 3.5) and np.all(rrates > 3.5)  # observed ~4 (fourth order)


def test_below_critical_load_returns_straight(model):
    s1, s2 = load_path(model, 0.9, steps=8)
    for n in NS:
        (a, ids), (b, _) = s1[n], s2[n]
        tip = ids[-1]
        assert a.node_displacement(tip)[1] > 1e-3 * L  # the transverse load did bend it
        # straight to the Newton tolerance: residual ~1e-10 P against the transverse stiffness,
        # which is reduced near the critical load (~(1 - 0.9) 3 EI/L^3): ~1e-9 L
        np.testing.assert_allclose(b.node_displacement(tip)[1:], 0.0, atol=1e-8 * L)
        # axial shortening of the straight column P L / EA
        np.testing.assert_allclose(b.node_displacement(tip)[0], -0.9 * PCR * L / EA, rtol=1e-4)
