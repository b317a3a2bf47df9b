"""Batched design sweeps: ``vmap`` over a stack of parameter sets, sharded over devices.

A batch is any pytree whose leaves have a leading batch axis (e.g. ``stack([p1, p2, ...])``
or ``Params`` with one stiffness table per design).  Each member runs the same compiled
code; solvers return a per-member status, so one failed member does not affect the rest.
"""

from __future__ import annotations

from typing import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["stack", "unstack", "sweep"]


def stack(members: Sequence):
    """Stack equally shaped pytrees (e.g. ``Params``) along a new leading batch axis."""
    return jax.tree_util.tree_map(lambda *a: jnp.stack(a), *members)


def unstack(batch, n: int | None = None):
    """The list of members of a stacked pytree."""
    n = jax.tree_util.tree_leaves(batch)[0].shape[0] if n is None else n
    return [jax.tree_util.tree_map(lambda a, i=i: a[i], batch) for i in range(n)]


_COMPILED: dict = {}


def sweep(fn: Callable, batch, *, devices: Sequence | None = None):
    """``vmap(fn)`` over the leading axis of ``batch``, jitted, with the batch split across
    ``devices`` (default: all local devices) by a 1-D ``jax.sharding`` mesh.

    The batch is padded to a multiple of the device count (repeating its last member) and
    the padding dropped from the result.  ``fn`` is compiled once per batch shape.
    """
    devices = list(jax.local_devices() if devices is None else devices)
    n = jax.tree_util.tree_leaves(batch)[0].shape[0]
    nd = len(devices)
    pad = (-n) % nd
    if pad:
        batch = jax.tree_util.tree_map(lambda a: jnp.concatenate([a, jnp.repeat(a[-1:], pad, 0)]), batch)
    key = (fn, tuple(d.id for d in devices))
    f = _COMPILED.get(key)
    if f is None:
        f = _COMPILED[key] = jax.jit(jax.vmap(fn))
    if nd > 1:
        mesh = jax.sharding.Mesh(np.array(devices), ("batch",))
        spec = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("batch"))
        batch = jax.device_put(batch, spec)
    out = f(batch)
    return jax.tree_util.tree_map(lambda a: a[:n], out) if pad else out
