"""The windmill's ground-resonance design example (jfvbeam.examples.windmill_design).

Independent references: the Coleman model's similarity law (all support stiffness times
s scales every boundary speed by sqrt(s), with no lag spring), which gives the optimum
``s = (1.1 * 30 / Omega_lo(1))^2`` and its multiplier ``4 log s`` in closed form; a time
simulation of the modified windmill at 30 rad/s (slow).
"""

from __future__ import annotations

import numpy as np
import pytest

from jfvbeam.analyses import ground_resonance as G
from jfvbeam.examples import windmill_design as D


@pytest.fixture(scope="module")
def design():
    wm = D.design_model()
    return wm, D.optimise_tower_stiffness(windmill=wm)


def test_optimum_meets_the_margin_and_the_similarity_law(design):
    (model, params, ids), res = design
    lo1 = float(G.unstable_range(G.from_windmill(model, params, ids)).lo)
    s_ref = (1.1 * 30.0 / lo1) ** 2
    print(f"optimum tower stiffness x {res.scale:.12f} (similarity law {s_ref:.12f}), range {res.lo:.10f} .. "
          f"{res.hi:.6f} rad/s, multiplier {res.multiplier:.10f}, {res.evaluations} evaluations, "
          f"{len(res.history)} outer iterations")
    assert res.constraint <= 1e-10
    assert abs(res.lo / 33.0 - 1) < 1e-10
    assert abs(res.scale / s_ref - 1) < 1e-9
    # KKT: 2 log s + lam dg/dlog s = 0 with g = 1 - lo / 33, dlo/dlog s = lo / 2
    assert abs(res.multiplier / (4 * np.log(res.scale)) - 1) < 1e-8
    assert res.hi > res.lo > 33.0 * (1 - 1e-12)


def test_optimum_does_not_depend_on_the_penalty(design):
    wm, res = design
    other = D.optimise_tower_stiffness(windmill=wm, rho=1e3, n_scan=120)
    assert abs(other.scale / res.scale - 1) < 1e-10


def test_bending_stiffness_alone_cannot_give_the_margin(design):
    """The coalescing support mode is the tower's axial one: EI x 1e4 leaves the onset at
    ~26 rad/s, below 33 (the reason the design variable scales the whole section)."""
    (model, params, ids), res = design
    p = G.scale_beam_stiffness(model, params, D.design_beams(model), 1e4, entries=(4, 5))
    lo = float(G.unstable_range(G.from_windmill(model, p, ids)).lo)
    print(f"tower and fairing EI x 1e4: onset {lo:.4f} rad/s")
    assert lo < 30.0


@pytest.mark.slow
def test_time_domain_check_of_the_optimum(design):
    (model, params, ids), res = design
    g, out, sim = D.time_domain_check(res.scale, omega=30.0, t_end=6.0)
    gr = G.from_windmill(model, D.scaled_params(model, params, res.scale), ids)
    lam = G.eigenvalues(30.0, gr)
    w = abs(2 * np.pi * g.frequency)
    print(f"modified windmill at 30 rad/s: growth {g.rate:+.5f} 1/s at {w:.4f} rad/s; Coleman max Re "
          f"{lam.real.max():.2e}, frequencies {np.sort(np.abs(lam.imag))[::2]}")
    assert sim.status.name == "SUCCESS"
    assert g.rate < 5e-3  # neutral (no physical damping): the integrator's dissipation only
    assert np.min(np.abs(np.abs(lam.imag) - w)) < 0.01 * w  # the whirl is one of the Coleman modes
    r = np.linalg.norm(out["hub_path"], axis=1)
    t = out["time"]
    assert r[t > t[-1] - 1.0].max() < 1.5 * r[(t > 0.3) & (t < 1.3)].max()
