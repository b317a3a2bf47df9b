"""Process-wide JAX settings: float64, the persistent compilation cache, fast compiles.

Set ``JFVBEAM_NO_CACHE=1`` to leave the compilation cache off, or ``JFVBEAM_CACHE_DIR``
to move it (default ``~/.cache/jfvbeam/jax``).

Set ``JFVBEAM_FAST_COMPILE=1`` (in the environment, before the first JAX computation of
the process) to compile with XLA's backend optimisation level 0 and without the CPU
fusion emitters: on the 2-core development machine the windmill compiles in 8 s instead
of 18 s and its steps run 1.6 times slower.  Worth it for exploration and tests (short
runs, many models), not for long simulations or benchmarks.  The test suite turns it on.
"""

import os

FAST_COMPILE_FLAGS = ("--xla_backend_optimization_level=0", "--xla_cpu_use_fusion_emitters=false")

if os.environ.get("JFVBEAM_FAST_COMPILE", "0") not in ("", "0"):
    _flags = os.environ.get("XLA_FLAGS", "").split()
    _names = {f.split("=")[0] for f in _flags}
    os.environ["XLA_FLAGS"] = " ".join(_flags + [f for f in FAST_COMPILE_FLAGS if f.split("=")[0] not in _names])

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

if not os.environ.get("JFVBEAM_NO_CACHE"):
    _dir = os.environ.get("JFVBEAM_CACHE_DIR", os.path.join(os.path.expanduser("~"), ".cache", "jfvbeam", "jax"))
    try:
        os.makedirs(_dir, exist_ok=True)
        if jax.config.jax_compilation_cache_dir is None:
            jax.config.update("jax_compilation_cache_dir", _dir)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.2)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    except Exception:  # a read-only home must not break the library
        pass

try:  # limit an already-loaded OpenBLAS too (threadpoolctl is optional)
    from threadpoolctl import threadpool_limits as _tl

    if os.environ.get("OPENBLAS_NUM_THREADS", "1") == "1":
        _tl(limits=1, user_api="blas")
except Exception:
    pass
