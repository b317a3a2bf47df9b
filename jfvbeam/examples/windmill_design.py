"""Design against ground resonance: the smallest change of the windmill's tower stiffness
that makes a rotor speed stable with a margin, by gradient-based optimisation (optax), and
its check by time simulation.

**Design variable**: a scale factor ``s`` on the whole section stiffness (EA, GA, GJ, EI)
of the windmill's ``TOWER`` section, i.e. of the tower and the fairing, which share it in
:func:`~jfvbeam.examples.windmill.build_windmill` (applied to ``Params``, see
:func:`scaled_params`; ``windmill.py`` is not changed).  Scaling the bending stiffness
EI alone cannot do it: the support mode that coalesces with the regressing lag mode is the
hub's vertical motion, the tower's *axial* mode (29.0 rad/s with the blades' mass at the
hub; EA = 1e6 N), and with EI -> infinity the onset only rises from 24.2 to ~26.1 rad/s.
A lag damper alone cannot either: without support damping (the model in vacuo has none)
the coalescence stays unstable whatever the lag damping (Deutsch's criterion needs the
product of the two); and a lag spring is not a part of the jfvbeam windmill model, so it
could not be checked in the time domain.

**Problem**: minimise ``(log s)^2`` subject to the margin ``Omega_lo(s) >= margin *
omega`` (``branch="above"``: the unstable range starts above the speed) or ``Omega_hi(s) <=
omega / margin`` (``branch="below"``: it ends below), the boundary speeds from
:func:`jfvbeam.analyses.ground_resonance.unstable_range` of the Coleman model derived from
the windmill's own linearisation, with their implicit-function derivatives.  Solved by an
augmented Lagrangian (multiplier updates ``lam <- max(0, lam + rho g)``), each inner
problem by optax's L-BFGS (fixed unit step, updates clipped to 0.2 in ``log s``),
deterministic.  Because the Coleman model's equations are invariant under
``K_s -> s K_s, Omega -> sqrt(s) Omega`` (no lag spring), the optimum is also
``s = (margin omega / Omega_lo(1))^2`` exactly: an independent check (tests).

Run ``python -m jfvbeam.examples.windmill_design`` for the optimum and the time-domain
check at 30 rad/s (about a minute).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..analyses import ground_resonance as G
from . import windmill as W

__all__ = ["scaled_params", "design_model", "boundary", "DesignResult", "optimise_tower_stiffness",
           "time_domain_check"]


def design_beams(model):
    """The beams made of the ``TOWER`` section: the tower's and the fairing's."""
    return [b for b in model.beam_ids if b[0] in ("tower", "fairing")]


def scaled_params(model, params, scale):
    """``params`` with the tower and fairing section stiffness times ``scale`` (traceable)."""
    return G.scale_beam_stiffness(model, params, design_beams(model), scale)


def design_model():
    """``(model, params, ids)`` of the rigid-blade windmill at rest (the support and rotor
    data for the Coleman model do not depend on the rotor speed)."""
    return W.build_windmill("rigid", omega=0.0, perturbation=0.0)


def boundary(model, params, ids, log_scale, which="lo", n_scan=200):
    """Boundary speed (rad/s, differentiable) of the first unstable range of the windmill
    with the tower stiffness times ``exp(log_scale)``."""
    r = G.unstable_range(G.from_windmill(model, scaled_params(model, params, jnp.exp(log_scale)), ids),
                         n_scan=n_scan)
    return r.lo if which == "lo" else r.hi


class DesignResult(NamedTuple):
    """``scale`` (the optimum stiffness factor), ``lo``, ``hi`` (rad/s: the unstable range
    of the optimum), ``constraint`` (g at the optimum, <= 0 satisfied), ``multiplier``
    (Lagrange multiplier of the margin), ``evaluations`` (boundary evaluations),
    ``history`` (outer iterations: log s, g, multiplier)."""

    scale: float
    lo: float
    hi: float
    constraint: float
    multiplier: float
    evaluations: int
    history: list


def optimise_tower_stiffness(omega=30.0, margin=1.1, branch="above", rho=100.0, tol=1e-10, max_outer=40,
                             max_inner=40, n_scan=200, windmill=None) -> DesignResult:
    """Smallest ``|log s|`` with the unstable range starting above ``margin * omega``
    (``branch="above"``) or ending below ``omega / margin`` (``"below"``); ``omega`` rad/s.
    Converged when the inner gradient and the constraint violation are below ``tol``."""
    import optax

    model, params, ids = design_model() if windmill is None else windmill
    if branch == "above":
        target, which, sign = margin * omega, "lo", -1.0  # g = 1 - lo / target <= 0
    elif branch == "below":
        target, which, sign = omega / margin, "hi", 1.0  # g = hi / target - 1 <= 0
    else:
        raise ValueError(f"branch must be 'above' or 'below', got {branch!r}")
    n_eval = 0

    def g_and_slope(x):
        nonlocal n_eval
        n_eval += 1
        val, d = jax.jvp(lambda y: boundary(model, params, ids, y, which, n_scan), (jnp.asarray(x, float),),
                         (jnp.asarray(1.0),))
        return sign * (float(val) / target - 1.0), sign * float(d) / target

    x, lam = 0.0, 0.0
    history = []
    opt = optax.chain(optax.lbfgs(learning_rate=1.0, linesearch=None), optax.clip(0.2))

    @jax.jit
    def step(grad, state, x):
        upd, state = opt.update(grad, state, x)
        return optax.apply_updates(x, upd), state

    for _ in range(max_outer):
        state = opt.init(jnp.asarray(x))
        for _ in range(max_inner):
            g, dg = g_and_slope(x)
            grad = 2.0 * x + max(0.0, lam + rho * g) * dg  # d/dx of x^2 + (max(0, lam + rho g)^2 - lam^2) / (2 rho)
            if abs(grad) < tol:
                break
            xn, state = step(jnp.asarray(grad), state, jnp.asarray(x))
            x = float(xn)
        g, _ = g_and_slope(x)
        lam_new = max(0.0, lam + rho * g)
        history.append((x, g, lam_new))
        if abs(lam_new - lam) < tol * max(1.0, lam) and g <= tol:
            lam = lam_new
            break
        lam = lam_new
    else:
        raise RuntimeError(f"optimise_tower_stiffness: no convergence in {max_outer} outer iterations: {history[-3:]}")
    r = G.unstable_range(G.from_windmill(model, scaled_params(model, params, np.exp(x)), ids), n_scan=n_scan)
    return DesignResult(float(np.exp(x)), float(r.lo), float(r.hi), g, lam, n_eval, history)


def time_domain_check(scale, omega=30.0, t_end=6.0, dt=0.005, rho_inf=0.6, fit_from=0.3):
    """Growth rate (:class:`~jfvbeam.analyses.stability.GrowthRate`, 1/s) of the hub's
    in-plane whirl of the windmill with the tower stiffness times ``scale`` at ``omega``
    rad/s, in vacuo (as :func:`~jfvbeam.examples.windmill.run_case`: blade 1 perturbed by
    -0.01 rad/s, rho_inf 0.6); returns ``(GrowthRate, outputs, sim)``."""
    import jfvbeam as jf

    from ..analyses.stability import growth_rate

    model, params, ids = W.build_windmill("rigid", omega, -0.01)
    p = scaled_params(model, params, scale)
    sim = jf.simulate(model, p, t_end=t_end, dt=dt, rho_inf=rho_inf, save_every=2, raise_on_failure=False)
    out = W.windmill_outputs(sim, ids)
    return growth_rate(out["time"], out["hub_path"], t_start=fit_from), out, sim


def main():
    import time

    t0 = time.perf_counter()
    res = optimise_tower_stiffness()
    print(f"tower (and fairing) stiffness x {res.scale:.10f}: unstable range {res.lo:.8f} .. {res.hi:.6f} rad/s, "
          f"constraint {res.constraint:.2e}, multiplier {res.multiplier:.6f}, {res.evaluations} evaluations, "
          f"{time.perf_counter() - t0:.1f} s")
    g, _, sim = time_domain_check(res.scale)
    print(f"time domain at 30 rad/s: growth {g.rate:+.5f} 1/s at {abs(2 * np.pi * g.frequency):.3f} rad/s "
          f"({sim.status.name})")


if __name__ == "__main__":
    main()
