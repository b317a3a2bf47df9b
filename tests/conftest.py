"""Shared test set-up: float64, persistent compilation cache (via jfvbeam), plotting off-screen."""

import gc
import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

# CI starts cold, so writing JAX's persistent compilation cache gains the test process
# nothing; and once (2026-12-17) a 2-core CI run died with a segfault inside JAX's cache
# writer (compilation_cache.put_executable_and_time).  Off under CI; on for developers.
if os.environ.get("CI"):
    os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
# compile fast, run slower (XLA backend optimisation level 0, no CPU fusion emitters; see
# jfvbeam/_config.py): test programs are compiled once and run briefly.  Measured cold on
# the 2-core machine (2 workers): six compile-bound files 266 -> 89 s, three run-bound
# ones 158 -> 106 s.  Set JFVBEAM_FAST_COMPILE=0 to test the optimised code.  Notebook
# kernels inherit the environment.
os.environ.setdefault("JFVBEAM_FAST_COMPILE", "1")

import jfvbeam  # noqa: E402,F401  (enables float64 and the compilation cache)

# notebooks that take minutes (measured cold on the 2-core machine: 03 280 s, 05 170 s,
# 06 145 s): executed with the slow set (`pytest -m slow`, CI's second step)
SLOW_NOTEBOOKS = {"03_windmill_ground_resonance.ipynb", "04_helicopter_blade.ipynb",
                  "05_gradients_and_blade_design.ipynb", "06_windmill_stabilisation.ipynb"}
# the slowest default cases of the fresh-clone CI run of 2026-12-17 (2 workers, 45 min in
# all), moved to the slow set; most keep a cheaper sibling in the default run, the blade
# design and the cantilever code-digest check run only in the slow set
SLOW_TESTS = {
    "tests/test_gradients.py::test_dynamic_gradient_against_finite_differences[1-body]",  # 183 s
    "tests/test_gradients.py::test_static_aeroelastic_gradient_against_finite_differences",  # 149 s
    "tests/test_blade_design.py::test_reproducible",  # 146 s
    "tests/test_skip_unused.py::test_cantilever_step_cost_unaffected_by_other_kinds",  # 130 s
    "tests/test_gradients.py::test_static_gradient_with_joints[stiffness]",  # 121 s
    "tests/test_restart.py::test_restart_is_bit_for_bit[galpha]",  # 110 s (ms stays)
    "tests/test_modal_rotating.py::test_articulated_elastic_blade_against_collocation[0.5-lumped]",  # 81 s
    # from the run of 2026-12-17 12:04 (2 workers, busy machine, 42 min): each keeps a sibling
    # in the default run (the parametrised neighbour, or the named test)
    "tests/test_gradients.py::test_static_gradient_with_joints[geometry]",  # 223 s ([loads] stays)
    "tests/test_gradients.py::test_sweep_shards_over_devices",  # 127 s (test_vmap_* stay)
    "tests/test_gradients.py::test_frequency_gradient_against_finite_differences[stiffness]",  # 116 s (homogeneity)
    "tests/test_random_response.py::test_psd_peaks_match_modal_frequencies_within_df",  # 121 s (h1 FRF)
    "tests/test_modal_rotating.py::test_articulated_elastic_blade_against_collocation[0.0-consistent]",  # 115 s
    "tests/test_ground_resonance.py::test_windmill_boundary_gradients_against_finite_differences",  # 108 s
    "tests/test_dynamics_pendulum.py::test_large_amplitude_period_second_order[rev-galpha-0.6]",  # 70 s (ms)
    "tests/test_dynamics_pendulum.py::test_large_amplitude_period_second_order[rev-trapezoidal-1.0]",  # 58 s
    "tests/test_joints.py::test_prismatic_free_fall_is_exact[galpha]",  # 64 s ([ms] stays)
    # from the fresh-clone CI run of cee7636 (2 workers, 464 tests in 31.7 min)
    "tests/test_gradients.py::test_static_gradient_with_joints[loads]",  # 111 s (no joints: [stiffness])
    "tests/test_modal_rotating.py::test_articulated_elastic_blade_against_collocation[0.5-consistent]",  # 77 s
    "tests/test_modal.py::test_consistent_inertia_converges_faster",  # 65 s (eigenpairs stays)
    "tests/test_windmill.py::test_command_line_writes_files_and_growth_line",  # 55 s (.ci/run runs the CLI)
    "tests/test_banded.py::test_static_solution_equals_the_dense_one[tree]",  # 49 s ([chain], [loop])
    "tests/test_dynamics_energy.py::test_rho_one_integrators_agree",  # 42 s
    "tests/test_dynamics_viscoelastic.py::test_decay_rate_and_history[0.05-galpha-0.6]",  # 37 s
    # session 6: two more 25 000-step runs (~80 s); the default run keeps seed "a" (H1 FRF,
    # excitation) and the generator's reproducibility (test_noise_rms_and_band_*)
    "tests/test_random_response.py::test_same_seed_same_result_one_compilation",
}


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.name in SLOW_NOTEBOOKS or item.nodeid in SLOW_TESTS:
            item.add_marker(pytest.mark.slow)


@pytest.fixture(autouse=True)
def _cycle_collection_between_tests():
    """Run each test with the cycle collector off and collect after it.

    jaxlib can crash when the cycle collector frees a jitted function during another jit's
    cache lookup (jax-ml/jax#38281); three CI runs died that way.  jfvbeam itself leaves no
    such cycles (tests/test_model_lifetime.py), but tests and third-party code may; collected
    here, between tests, no lookup is under way.
    """
    gc.disable()
    yield
    gc.enable()
    gc.collect()
