"""Blade frequency placement with optax: spanwise flap, chord and torsion stiffness.

The cantilevered helicopter blade of :mod:`jfvbeam.examples.helicopter_blade` (its section
frames: ``e1`` spanwise, ``e2`` chordwise, ``e3`` flapwise) is redesigned so that its first
flap, chord and torsion frequencies reach given targets, at the least added mass.

Design variables: per element ``e`` three log scale factors ``(a_e, b_e, c_e)`` of the flap
bending stiffness ``EI2`` (``D[4, 4]``), the chord bending stiffness ``EI3`` (``D[5, 5]``) and
the torsion stiffness ``GJ`` (``D[3, 3]``), bounded to ``[1/3, 3]`` of the baseline (a
projected step: the variables are clipped after each update).

Sizing assumption (stated, not derived): half the section mass is structural and shared
equally by the three stiffness families, so the mass per unit length and the rotary
inertia scale by ``0.5 + (a + b + c) / 6`` (1 at the baseline).  The objective is

    sum_i (f_i / f_i* - 1)^2 + mass_weight * (m / m_0 - 1)

with ``f_i`` the first flap, chord and torsion frequencies, identified at each iterate from
the mode shapes (flapwise displacement, chordwise displacement, twist), so that a change
of mode order during the optimisation does not swap targets.  Frequencies and their
gradients come from :func:`~jfvbeam.analyses.modal.eigenvalues` (eigenvalue
sensitivities); Adam (optax) takes the steps.  :func:`check` recomputes the optimum with
the independent numpy path :func:`~jfvbeam.solve_modes` and its mode labels.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from ..analyses.modal import eigen_structure, eigenvalues, natural_frequencies
from .helicopter_blade import build_blade

FAMILIES = ("flap", "chord", "torsion")
BOUNDS = (np.log(1.0 / 3.0), np.log(3.0))


class Design(NamedTuple):
    log_scales: np.ndarray  # (E, 3): flap, chord, torsion
    frequencies: np.ndarray  # (3,) Hz at the optimum: first flap, chord, torsion
    targets: np.ndarray
    mass_ratio: float  # blade mass / baseline
    history: np.ndarray  # objective per iteration
    iterations: int


def apply(params, log_scales):
    """``params`` with the stiffness and mass of the design ``log_scales`` (E, 3)."""
    s = jnp.exp(log_scales)[:, None, :]  # (E, 1, 3) over both evaluation points
    D = params.beams.stiffness
    D = D.at[..., 4, 4].multiply(s[..., 0]).at[..., 5, 5].multiply(s[..., 1]).at[..., 3, 3].multiply(s[..., 2])
    ms = 0.5 + jnp.sum(s, -1) / 6.0  # (E, 1)
    sm = params.beams.mass
    sm = sm._replace(mass=sm.mass * ms, inertia=sm.inertia * ms[..., None, None])
    return params._replace(beams=params.beams._replace(stiffness=D, mass=sm))


def first_frequencies(model, params, structure, n_modes=12):
    """(3,) first flap, chord and torsion frequencies (Hz), identified by mode shape."""
    lam, shapes = eigenvalues(model, params, n_modes=n_modes, structure=structure, shapes=True)
    f = natural_frequencies(lam)[0]
    score = jnp.stack([jnp.sum(shapes[..., 2] ** 2, -1), jnp.sum(shapes[..., 1] ** 2, -1),
                       jnp.sum(shapes[..., 3] ** 2, -1)], -1)  # (k, 3)
    family = jnp.argmax(score, -1)
    first = jnp.stack([jnp.argmax(family == k) for k in range(3)])
    return f[first]


def blade_mass(params):
    """Blade mass (kg): section mass per unit length integrated over the beams (lumped sum)."""
    return jnp.sum(params.beams.mass.mass)


def design(targets, *, n_elements=8, iterations=400, learning_rate=0.05, mass_weight=1e-3):
    """Run the optimisation from the baseline; returns a :class:`Design`."""
    model, p0 = build_blade(n_elements=n_elements)
    structure = eigen_structure(model, p0)
    targets = jnp.asarray(targets, dtype=float)
    m0 = blade_mass(p0)

    def objective(x):
        p = apply(p0, x)
        f = first_frequencies(model, p, structure)
        return jnp.sum((f / targets - 1.0) ** 2) + mass_weight * (blade_mass(p) / m0 - 1.0)

    opt = optax.adam(learning_rate)

    @jax.jit
    def step(x, state):
        val, g = jax.value_and_grad(objective)(x)
        upd, state = opt.update(g, state, x)
        return jnp.clip(optax.apply_updates(x, upd), *BOUNDS), state, val

    x = jnp.zeros((model.n_beams, 3))
    state = opt.init(x)
    hist = []
    for _ in range(int(iterations)):
        x, state, val = step(x, state)
        hist.append(float(val))
    p = apply(p0, x)
    f = np.asarray(jax.jit(lambda p: first_frequencies(model, p, structure))(p))
    return Design(np.asarray(x), f, np.asarray(targets), float(blade_mass(p) / m0), np.asarray(hist), int(iterations))


def baseline(n_elements=8):
    """First flap, chord and torsion frequencies (Hz) of the baseline blade."""
    model, p0 = build_blade(n_elements=n_elements)
    return np.asarray(first_frequencies(model, p0, eigen_structure(model, p0)))


def check(d: Design, n_elements=8):
    """First 'bending-3' (flap), 'bending-2' (chord) and 'torsion' frequencies of the
    optimum from :func:`~jfvbeam.solve_modes` (numpy eigen-solver, labelled shapes)."""
    from ..analyses.modal import solve_modes

    model, p0 = build_blade(n_elements=n_elements)
    r = solve_modes(model, apply(p0, jnp.asarray(d.log_scales)), n_modes=12)
    lab = list(r.labels)
    return np.array([r.frequencies[lab.index(k)] for k in ("bending-3", "bending-2", "torsion")])


if __name__ == "__main__":
    f0 = baseline()
    tg = f0 * np.array([1.15, 0.9, 1.1])
    d = design(tg)
    print("baseline ", f0, "\ntargets  ", tg, "\noptimum  ", d.frequencies, "\nchecked  ", check(d),
          f"\nmass ratio {d.mass_ratio:.4f}, objective {d.history[0]:.3e} -> {d.history[-1]:.3e}")
