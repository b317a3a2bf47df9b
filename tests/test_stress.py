"""Stress cases of the static solver: snap-through of a shallow arch past its limit load.

A clamped-clamped parabolic arch (span 1 m, rise 0.05 m, 8 elements) under a central
point load.  Under load control the path cannot turn at the limit point: beyond it the
solver must either land on the snapped (inverted) branch or stop with a clear status, never
return NaN.  Checked independently of the solver: the clamp reactions balance the load
(free-body equilibrium of the whole arch) on every converged branch.
"""

import jax.numpy as jnp
import numpy as np
import pytest

import jfvbeam as jf
from jfvbeam.errors import SolverError

L, H, N = 1.0, 0.05, 8
SEC = jf.Section.from_constants(1e7, 1e7, 1e7, 1e3, 1e2, 1e2)


@pytest.fixture(scope="module")
def arch():
    b = jf.ModelBuilder()
    ids = [b.add_node(("a", k), (x, 0.0, 4 * H * x * (L - x) / L**2))
           for k, x in enumerate(np.linspace(0.0, L, 2 * N + 1))]
    for j in range(N):
        b.add_beam(("e", j), ids[2 * j: 2 * j + 3], SEC)
    b.add_clamp(ids[0])
    b.add_clamp(ids[-1])
    b.add_force(ids[N], (0.0, 0.0, -1.0), load_id="P")
    model, params = b.build()
    return model, params, ids


@pytest.mark.parametrize("P, branch", [(300.0, "near"), (3000.0, "snapped")])
def test_arch_below_and_past_the_limit_load(arch, P, branch):
    model, params, ids = arch
    p = jf.set_load(model, params, "P", force=(0.0, 0.0, -P))
    try:
        s = jf.solve_static(model, p, steps=10)
    except SolverError as e:  # a clear stop is acceptable past the limit point, with where and why
        assert branch == "snapped" and "load factor" in str(e)
        return
    assert np.all(np.isfinite(s.position))
    w = s.displacement[N, 2]
    if branch == "near":
        assert -H < w < 0  # below the limit load the crown stays up
    else:
        assert w < -1.5 * H  # through the chord: the inverted branch
    total = sum(np.asarray(r)[:3] for r in s.reactions.values())
    np.testing.assert_allclose(total, [0.0, 0.0, P], rtol=0, atol=1e-8 * P)


# --- Newton under extreme stiffness ratios -------------------------------------------------
#
# A clamped cantilever (L = 1 m, 8 elements, EI = GJ = 1e4 N m^2) whose axial and shear
# stiffnesses are `ratio` x EI / L^2, from 10 (very soft shear) through the windmill blades'
# 1e5 (shear 1e9 N against bending 1e4 N m^2) to 1e13, under a dead tip force P with
# P L^2 / EI = 1 (tip rotation 0.5 rad) or 3.  One compiled solve serves every ratio (the
# section law is a traced parameter).  Independent reference: the inextensible, unshearable
# elastica, theta'' = -(P L^2 / EI) cos theta, theta(0) = 0, theta'(L) = 0, integrated by
# shooting (scipy); the finite-volume tip differs from it by the shear compliance P L / GA
# plus the discretisation error (4e-7 L at P L^2/EI = 1, 5e-6 L at 3, for 8 elements).
#
# Measured (iterations in all, steps = 1 | steps = 4), P L^2 / EI = 1:
#   ratio 1e1 6 | 16, 1e3 6 | 22, 1e5 7 | 23, 1e7 8 | 24, 1e9 10 | 27, 1e11 15 | 36, 1e13 24 | 57;
# and P L^2 / EI = 3: 1e5 9 | 27, 1e9 18 | 36, 1e11 173 (8 steps after cutting) | 53.
# At 1e9 in 4 steps the count moves with round-off: 36 with XLA's YNNPACK fusions, 37 without
# (session 21), hence 10 per step there.
# The count grows slowly with the ratio because the first Newton update, linear in the
# rotations, stretches the stiff axis by ~ theta^2 / 2 (a residual ~ ratio x the load); the
# next iterations remove it.  Past ~1e11 round-off sets a floor: the axial force EA (|p'| - 1)
# carries an absolute error ~ eps EA, i.e. ~ eps x ratio x the load scale, so the scaled
# residual cannot reach rtol and convergence is declared on the update (xtol, in metres and
# radians), which the stiff axis does not affect.


def elastica_tip(alpha):
    """Tip (x, y) / L of the inextensible elastica under a dead tip force, alpha = P L^2/EI."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    def shoot(k):
        s = solve_ivp(lambda s, y: [y[1], -alpha * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])], (0.0, 1.0),
                      [0.0, k, 0.0, 0.0], rtol=1e-12, atol=1e-14)
        return s.y[:, -1]

    k = brentq(lambda k: shoot(k)[1], 0.0, alpha + 1e-9)
    return shoot(k)[2:]


EI_RATIO = 1e4


@pytest.fixture(scope="module")
def stiff_cantilever():
    b = jf.ModelBuilder()
    ids = b.add_beam_line("c", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 8, jf.Section.from_constants(*[EI_RATIO] * 6))
    b.add_clamp(ids[0])
    b.add_force(ids[-1], (0.0, 1.0, 0.0), load_id="P")
    model, params = b.build()
    return model, params, ids[-1]


@pytest.mark.parametrize("alpha, steps, ratios, per_step", [
    (1.0, 1, (1e1, 1e3, 1e5, 1e7, 1e9), 10),
    (1.0, 1, (1e11, 1e13), 25),
    (3.0, 4, (1e1, 1e3, 1e5, 1e7, 1e9), 10),
])
def test_newton_iterations_bounded_under_stiffness_ratios(stiff_cantilever, alpha, steps, ratios, per_step):
    """Bounded Newton iterations per load step; below a ratio of 1e11 without any step cut.
    At 1e13 round-off sets the floor (comment above), and how fast the update settles
    depends on the code generation (24 iterations in one step with XLA's default
    optimisation, 25 without the CPU fusion emitters, 138 in 6 steps at optimisation level
    0): there the test asks for success, accuracy and <= 25 iterations per step taken."""
    model, params, tip = stiff_cantilever
    ref = elastica_tip(alpha)
    p0 = jf.set_load(model, params, "P", force=(0.0, alpha * EI_RATIO, 0.0))
    for ratio in ratios:
        K = np.diag([ratio * EI_RATIO] * 3 + [EI_RATIO] * 3)
        p = p0._replace(beams=p0.beams._replace(stiffness=jnp.broadcast_to(jnp.asarray(K), p0.beams.stiffness.shape)))
        s = jf.solve_static(model, p, steps=steps)
        print(f"P L^2/EI {alpha}, ratio {ratio:.0e}: {s.iterations} iterations in {s.load_steps} steps")
        assert s.status == jf.Status.SUCCESS
        if ratio < 1e12:
            assert s.load_steps == steps  # no step cutting
        assert s.iterations <= per_step * s.load_steps
        x = s.node_position(tip)
        shear = alpha / ratio  # P L / GA, in L
        np.testing.assert_allclose(x[:2], ref, rtol=0, atol=1.5 * shear + 1e-6 * alpha**2)
