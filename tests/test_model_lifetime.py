"""A model and the compiled functions cached on it are freed by reference counting.

jaxlib can crash (segfault, or a corrupted interpreter) when Python's cycle collector frees
a jitted function while another jit is looking up its cache (jax-ml/jax#38281).  The default
test run met it three times: a model's cache held jitted closures over the model, so every
dropped model left a reference cycle of compiled functions for the collector.  Each analysis
below runs with the cycle collector off; the model must be gone as soon as its last name is.
"""

import gc
import weakref

import jax
import numpy as np
import pytest

import jfvbeam as jf

SEC = jf.Section.from_constants(1e7, 1e7, 1e7, 1e3, 1e3, 1e3,
                                mass=jf.MassProperties(1.0, (0.0, 0.0), np.diag([1e-4, 5e-5, 5e-5])))

ANALYSES = {
    "solve_static": lambda m, p: jf.solve_static(m, p),
    "solve_linear_static": lambda m, p: jf.solve_linear_static(m, p),
    "solve_modes": lambda m, p: jf.solve_modes(m, p, n_modes=3),
    "solve_buckling": lambda m, p: jf.solve_buckling(m, p),
    "equilibrium": lambda m, p: jf.equilibrium(m, p),
    "eigenvalues": lambda m, p: jf.eigenvalues(m, p, n_modes=3),
    "simulate": lambda m, p: jf.simulate(m, p, 0.004, 0.002),
    "trajectory": lambda m, p: jf.trajectory(m, p, 0.004, 0.002),
    "sweep": lambda m, p: jf.sweep(lambda q: jf.equilibrium(m, q).status, jf.stack([p, p])),
}


def cantilever():
    b = jf.ModelBuilder()
    ids = b.add_beam_line("b", (0, 0, 0), (1.0, 0, 0), 2, SEC)
    b.add_clamp(ids[0])
    b.add_force(ids[-1], (0.0, 0.0, 10.0))
    return b.build(beam_inertia="lumped")


@pytest.fixture
def no_cycle_collector():
    gc.collect()
    gc.disable()
    yield
    gc.enable()


SLOW = ("equilibrium", "eigenvalues", "trajectory")  # 10-25 s of compile each


@pytest.mark.parametrize("analysis", [pytest.param(a, marks=pytest.mark.slow) if a in SLOW else a for a in ANALYSES])
def test_model_is_freed_without_the_cycle_collector(analysis, no_cycle_collector):
    model, params = cantilever()
    ref = weakref.ref(model)
    jax.block_until_ready(jax.tree_util.tree_leaves(ANALYSES[analysis](model, params)))
    assert model._cache, "the analysis should have cached its compiled function on the model"
    del model
    if analysis == "sweep":  # the swept closure is kept until enough others replace it
        from jfvbeam import sweeps

        for i in range(sweeps._KEEP):
            jf.sweep(lambda q, i=i: q.nodes.position * i, jf.stack([params]))
    assert ref() is None
