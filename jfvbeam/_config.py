"""Process-wide JAX settings: float64 and the persistent compilation cache.

Set ``JFVBEAM_NO_CACHE=1`` to leave the compilation cache off, or ``JFVBEAM_CACHE_DIR``
to move it (default ``~/.cache/jfvbeam/jax``).
"""

import os

import jax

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
