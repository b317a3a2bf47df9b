"""Batched design sweeps: ``vmap`` over a stack of parameter sets, sharded over devices.

A batch is any pytree whose leaves have a leading batch axis (e.g. ``stack([p1, p2, ...])``
or ``Params`` with one stiffness table per design).  Each member runs the same compiled
code; solvers return a per-member status, so one failed member does not affect the rest.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from . import _config

__all__ = ["stack", "unstack", "sweep"]


def stack(members: Sequence):
    """Stack equally shaped pytrees (e.g. ``Params``) along a new leading batch axis."""
    return jax.tree_util.tree_map(lambda *a: jnp.stack(a), *members)


def unstack(batch, n: int | None = None):
    """The list of members of a stacked pytree."""
    n = jax.tree_util.tree_leaves(batch)[0].shape[0] if n is None else n
    return [jax.tree_util.tree_map(lambda a, i=i: a[i], batch) for i in range(n)]


# jit(vmap(fn)) of the most recently swept functions; bounded, so closures over models are
# released (by reference counting) once they drop out
_COMPILED: OrderedDict = OrderedDict()
_KEEP = 16


def sweep(fn: Callable, batch, *, devices: Sequence | None = None):
    """``vmap(fn)`` over the leading axis of ``batch``, jitted with the library's compiler
    options (:func:`jfvbeam._config.jit`: 256 static solves of an 8-element cantilever in
    248-253 instead of 382-420 ms, ``benchmarks/bench_gradients.py --only batches``), with
    the batch split across ``devices`` (default: all local devices).

    Each device runs the compiled ``vmap(fn)`` on its own contiguous slice of the batch
    (``jax.device_put`` of the slice; the calls are dispatched asynchronously, so the
    devices work concurrently), and the results are gathered on the first device.  The
    slices are independent programs on purpose: one SPMD program (``jax.sharding`` or
    ``shard_map``) deadlocked on XLA's multi-device CPU backend when the members' Newton
    loops ran different iteration counts.  The batch is padded to a multiple of the
    device count (repeating its last member) and the padding dropped; ``fn`` compiles
    once per slice shape.
    """
    devices = list(jax.local_devices() if devices is None else devices)
    n = jax.tree_util.tree_leaves(batch)[0].shape[0]
    nd = min(len(devices), n)
    pad = (-n) % nd
    if pad:
        batch = jax.tree_util.tree_map(lambda a: jnp.concatenate([a, jnp.repeat(a[-1:], pad, 0)]), batch)
    f = _COMPILED.pop(fn, None) or _config.jit(jax.vmap(fn))
    _COMPILED[fn] = f
    while len(_COMPILED) > _KEEP:
        _COMPILED.popitem(last=False)
    if nd == 1:
        out = f(batch)
    else:
        size = (n + pad) // nd
        parts = [f(jax.device_put(jax.tree_util.tree_map(lambda a, i=i: a[i * size:(i + 1) * size], batch), d))
                 for i, d in enumerate(devices[:nd])]
        out = jax.tree_util.tree_map(lambda *a: jnp.concatenate([jax.device_put(x, devices[0]) for x in a]), *parts)
    return jax.tree_util.tree_map(lambda a: a[:n], out) if pad else out
