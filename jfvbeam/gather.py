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


# Slots with more contributions than most are summed apart (below): their share of the
# slots at most this, in the passes over all slots
RARE_SHARE = 1 / 64


def add_at(n: int, idx, values):
    """``zeros((n, ...)).at[idx].add(values)``: ``idx`` static ints (any shape, entries in
    [0, n]; n drops the entry), ``values`` of shape ``idx.shape + rest``.

    The k-th contribution of every slot is one gather over all slots, for as many k as most
    slots have contributions; the few slots with more (a junction's node, where branches
    meet) are summed apart, in the same order, and their totals taken by the first gather:
    a tree's Jacobian with 36 of 1.7 million band slots summing 4 contributions made 2
    passes instead of 4 (``benchmarks/README.md``, "Junction slots summed apart")."""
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
    source = lambda k, slots: np.where(counts[slots] > k, order[np.minimum(starts[slots] + k, order.size - 1)],  # noqa: E731
                                       m).astype(np.int32)
    passes = int(counts.max())
    while passes > 1 and np.count_nonzero(counts > passes - 1) <= RARE_SHARE * n:
        passes -= 1  # the slots with more than passes - 1 contributions are few
    rare = np.flatnonzero(counts > passes)
    v = _pad(values, m, rest)
    if rare.size:  # their totals, in index order, after the zero pad
        total = None
        for k in range(int(counts.max())):
            total = v[source(k, rare)] if total is None else total + v[source(k, rare)]
        v = jnp.concatenate([v, total])
    out = None
    everyone = np.arange(n)
    for k in range(passes):  # the k-th contribution of each slot, in index order
        src = source(k, everyone)
        if rare.size:
            src[rare] = m + 1 + np.arange(rare.size) if k == 0 else m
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
