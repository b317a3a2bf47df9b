"""optax blade frequency placement (jfvbeam.examples.blade_design).

The optimum is checked by the independent numpy eigen-solver (solve_modes, with its own
mode labels), not by the objective the optimiser saw; the run is deterministic.
"""

import numpy as np
import pytest

from jfvbeam.examples import blade_design as bd


@pytest.fixture(scope="module")
def optimum():
    f0 = bd.baseline()
    targets = f0 * np.array([1.15, 0.9, 1.1])
    return f0, targets, bd.design(targets, iterations=300)


@pytest.mark.slow  # ~2 min: 300 optimiser steps (notebook 05 runs the same optimisation by default)
def test_frequencies_reach_their_targets(optimum):
    f0, targets, d = optimum
    print("baseline", f0, "targets", targets, "optimum", d.frequencies, "mass ratio", d.mass_ratio)
    np.testing.assert_allclose(d.frequencies, targets, rtol=2e-3)
    assert d.history[-1] < 1e-2 * d.history[0]


@pytest.mark.slow  # ~2 min: 300 optimiser steps (notebook 05 runs the same optimisation by default)
def test_optimum_confirmed_by_independent_modal_analysis(optimum):
    _, targets, d = optimum
    f = bd.check(d)
    np.testing.assert_allclose(f, d.frequencies, rtol=1e-9)
    np.testing.assert_allclose(f, targets, rtol=2e-3)


@pytest.mark.slow  # ~2 min: 300 optimiser steps (notebook 05 runs the same optimisation by default)
def test_bounds_and_mass_penalty(optimum):
    _, _, d = optimum
    assert np.all(d.log_scales >= bd.BOUNDS[0] - 1e-15) and np.all(d.log_scales <= bd.BOUNDS[1] + 1e-15)
    assert d.mass_ratio < 1.0  # the penalty found a lighter blade meeting the targets


def test_reproducible():
    t = bd.baseline() * np.array([1.1, 1.0, 1.0])
    a, b = bd.design(t, iterations=5), bd.design(t, iterations=5)
    np.testing.assert_array_equal(a.log_scales, b.log_scales)
