"""Element kernels traced once per program.

One compiled program often evaluates the same kernel several times with arguments of the
same shapes: the time step's Newton iteration in its Jacobian branch and its
residual-only branch, then once more for the converged step's section report.  Python
tracing costs ~0.1 ms per ``jax.numpy`` operation and the kernels have hundreds, so a
kernel decorated with :func:`once` is a ``jax.jit`` function: JAX traces it at the first
call of a shape, reuses that trace at the next calls (also under ``vmap`` and ``jvp``), and
lowers it once per program, which XLA then inlines (the compiled code is unchanged).  The
windmill's time loop traces and lowers in 0.65x the time (``benchmarks/README.md``,
"Kernels traced once").

The switches that change what a kernel traces (``jfvbeam.small.FUSED`` and ``REDUCE``,
``jfvbeam.elements.beam3_batched.REDUCE_BELOW``) are part of the key, so a side-by-side
experiment that flips one traces anew.
"""

from __future__ import annotations

import functools
import inspect

import jax


def _switches():
    from . import small
    from .elements import beam3_batched

    return small.FUSED, small.REDUCE, beam3_batched.REDUCE_BELOW


def once(static_argnames=()):
    """Decorator: ``fn`` jitted with the parameters ``static_argnames`` (hashable Python
    values, e.g. a joint kind or a flag) and the element switches static; called with
    positional or keyword arguments, defaults applied."""

    def deco(fn):
        sig = inspect.signature(fn)

        @functools.partial(jax.jit, static_argnames=("switches",) + tuple(static_argnames))
        def jitted(switches, **arguments):
            return fn(**arguments)

        @functools.wraps(fn)
        def call(*args, **kwargs):
            bound = sig.bind(*args, **kwargs)
            bound.apply_defaults()
            return jitted(switches=_switches(), **bound.arguments)

        return call

    return deco
