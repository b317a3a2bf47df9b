"""Stress cases of the static solver: snap-through of a shallow arch past its limit load.

A clamped-clamped parabolic arch (span 1 m, rise 0.05 m, 8 elements) under a central
point load.  Under load control the path cannot turn at the limit point: beyond it the
solver must either land on the snapped (inverted) branch or stop with a clear status, never
return NaN.  Checked independently of the solver: the clamp reactions balance the load
(free-body equilibrium of the whole arch) on every converged branch.
"""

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
