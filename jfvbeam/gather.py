"""Sums and placements at static indices, written as gathers instead of scatters.

XLA's CPU backend expands a scatter (``x.at[idx].add(v)``, ``.at[idx].set(v)``) into a
while loop over its updates: a loop of its own in the compiled program, which XLA compiles
(kernels for its body, copies of its carried buffers) and which runs one update at a time.
Where the indices are known when the model is built (numpy arrays), the same result is a
gather: each target slot pulls its contributions, here in the order the scatter would have
added them (a stable sort of the indices), so that the sums are bit for bit the same.  The
windmill's time loop had 20 such loops, each assembly of a term's residual or Jacobian one
(``benchmarks/README.md``, "Assembly by gathers").
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np


def _pad(values, m, rest):
    return jnp.concatenate([values.reshape((m,) + rest), jnp.zeros((1,) + rest, values.dtype)])


def add_at(n: int, idx, values):
    """``zeros((n, ...)).at[idx].add(values)``: ``idx`` static ints (any shape, entries in
    [0, n]; n drops the entry), ``values`` of shape ``idx.shape + rest``."""
    idx = np.asarray(idx)
    rest = tuple(values.shape[idx.ndim:])
    idx = idx.reshape(-1)
    m = idx.size
    keep = idx < n
    if not keep.any():
        return jnp.zeros((n,) + rest, values.dtype)
    order = np.argsort(np.where(keep, idx, n), kind="stable")[: keep.sum()]
    counts = np.bincount(idx[keep], minlength=n)
    starts = np.cumsum(counts) - counts
    v = _pad(values, m, rest)
    out = None
    for k in range(counts.max()):  # the k-th contribution of each slot, in index order
        src = np.where(counts > k, order[np.minimum(starts + k, order.size - 1)], m).astype(np.int32)
        out = v[src] if out is None else out + v[src]
    return out


def put(n: int, idx, values, base=None):
    """``base.at[idx].set(values)`` (``base`` default zeros (n, ...)) for distinct static
    ``idx`` in [0, n); ``values`` of shape ``idx.shape + rest``."""
    idx = np.asarray(idx)
    rest = tuple(values.shape[idx.ndim:])
    idx = idx.reshape(-1)
    m = idx.size
    pos = np.full(n, m, np.int32)
    pos[idx] = np.arange(m)
    out = _pad(values, m, rest)[pos]
    if base is None:
        return out
    mask = np.zeros(n, bool)
    mask[idx] = True
    return jnp.where(mask.reshape((n,) + (1,) * len(rest)), out, base)
