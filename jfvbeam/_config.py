"""Process-wide JAX settings: float64, the persistent compilation cache, fast compiles;
per-program XLA options of the library's large programs (:func:`jit`).

Set ``JFVBEAM_NO_CACHE=1`` to leave the compilation cache (and :mod:`jfvbeam.programs`'
lowered programs) off, or ``JFVBEAM_CACHE_DIR`` to move it (default
``~/.cache/jfvbeam/jax``).

Set ``JFVBEAM_FAST_COMPILE=1`` (in the environment, before the first JAX computation of
the process) to compile with XLA's backend optimisation level 0 and without the CPU
fusion emitters process-wide: on the 2-core development machine the windmill's cold first
call takes 5.3-5.8 s instead of 7.8-9.4 s and its steps run 2-2.5 times slower.  Worth it for exploration and
tests (short runs, many models), not for long simulations or benchmarks.  The test suite
turns it on.

The library's large programs (the time loop and its consistent start, static solves,
linearisations) are compiled on CPU without XLA's fusion emitters, as a per-program
option (:func:`jit`; the rest of the process is untouched): on the 2-core development
machine the windmill loop compiles in 8.0 s instead of 11.8 s, the P5 / P6 programs in
9-11 s instead of 12-16 s, and the steps run as fast (0.17 against 0.21 s for the
windmill's 1 s).  ``JFVBEAM_FUSION_EMITTERS=1`` keeps XLA's default (unless
``JFVBEAM_FAST_COMPILE`` turns the emitters off process-wide).
"""

import functools
import os

FAST_COMPILE_FLAGS = ("--xla_backend_optimization_level=0", "--xla_cpu_use_fusion_emitters=false")

if os.environ.get("JFVBEAM_FAST_COMPILE", "0") not in ("", "0"):
    _flags = os.environ.get("XLA_FLAGS", "").split()
    _names = {f.split("=")[0] for f in _flags}
    os.environ["XLA_FLAGS"] = " ".join(_flags + [f for f in FAST_COMPILE_FLAGS if f.split("=")[0] not in _names])

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)


@functools.lru_cache(maxsize=None)
def compiler_options():
    """XLA options of the library's large programs: ``{"xla_cpu_use_fusion_emitters":
    False}`` on CPU where this jaxlib knows the option (tried once, on first use), else
    none."""
    if os.environ.get("JFVBEAM_FUSION_EMITTERS", "0") not in ("", "0") or jax.default_backend() != "cpu":
        return {}
    opts = {"xla_cpu_use_fusion_emitters": False}
    try:
        jax.jit(lambda x: x + 1.0, compiler_options=opts)(0.0)
    except Exception:  # an older or newer jaxlib without the option
        return {}
    return opts


def jit(fn, once=False, **kwargs):
    """``jax.jit`` with :func:`compiler_options`.  ``once``: a program run once per call of
    the library (the time loop's consistent start) is compiled at XLA's backend optimisation
    level 0: the windmill's start compiles in 1.1 s instead of 2.3 s and runs in 2.3
    instead of 1.7 ms (``benchmarks/README.md``, "the windmill's first call")."""
    opts = dict(compiler_options())
    if once and opts:
        opts["xla_backend_optimization_level"] = 0
    return jax.jit(fn, compiler_options=opts, **kwargs) if opts else jax.jit(fn, **kwargs)

_dir = None
if not os.environ.get("JFVBEAM_NO_CACHE"):
    _dir = os.environ.get("JFVBEAM_CACHE_DIR", os.path.join(os.path.expanduser("~"), ".cache", "jfvbeam", "jax"))
    try:
        os.makedirs(_dir, exist_ok=True)
        if jax.config.jax_compilation_cache_dir is None:
            jax.config.update("jax_compilation_cache_dir", _dir)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.2)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    except Exception:  # a read-only home must not break the library
        _dir = None


def cache_dir():
    """The persistent cache's folder (also of :mod:`jfvbeam.programs`), or ``None`` (off)."""
    return _dir

try:  # limit an already-loaded OpenBLAS too (threadpoolctl is optional)
    from threadpoolctl import threadpool_limits as _tl

    if os.environ.get("OPENBLAS_NUM_THREADS", "1") == "1":
        _tl(limits=1, user_api="blas")
except Exception:
    pass
