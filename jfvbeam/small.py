"""Products of small matrices and vectors (3x3 frames, a joint's few rows) written as
one broadcast multiply and a sum.

On CPU, XLA runs every matrix product (``@``, ``einsum``) as a kernel of its own, however
small, while it fuses element-wise arithmetic into a few loop kernels.  Inside a time step
of a small model, the launches are what costs: the kernels of the step (kinematics,
rigid-body inertia, joints) use these helpers, so that their residuals and ``jacfwd``
Jacobians compile to fused loops.  All act on the last axes (``(..., m)`` vectors,
``(..., n, m)`` matrices) and broadcast over the leading ones.

Kernels bound by their arithmetic rather than by launches (the consistent beam inertia, 18
tangents of 9 quadrature points per beam) run faster with XLA's dot kernels: they trace
inside ``with small.products(fused=False)``.  Set :data:`FUSED` to ``False`` (before tracing)
to get plain ``@`` products everywhere, for side-by-side measurements
(``benchmarks/probes/step_ab.py fused``).

:data:`REDUCE` (``True``) writes a product as ``sum(A[..., :, :, None] * B[..., None, :, :],
axis)``; ``False`` unrolls the sum into multiply-adds, one per inner index, as until
session 15.  The sum traces to fewer operations (the windmill's time loop: 8 700 instead
of 15 400 jaxpr equations) and XLA fuses it as well: P3-P6 steps take 0.76-0.99x the time
at N = 4 and 16 (1.07-1.08x for P4 and P6 at N = 64) and their first calls are 1-6 s
shorter (``benchmarks/probes/step_ab.py reduce``; the element-last beam kernel,
:mod:`jfvbeam.elements.beam3_batched`, does the same below 64 elements per call).

Skew matrices, cross products and ``4 / (4 + g.g)`` take components with :func:`pick`, one
gather with constant indices, instead of slices, squeezes and stacks: a third fewer
equations in the windmills' time loops (session 22, ``benchmarks/README.md``, "Fewer
equations in the time step").
"""

from __future__ import annotations

import contextlib

import jax
import jax.numpy as jnp
import numpy as np

FUSED = True
REDUCE = True


@contextlib.contextmanager
def products(fused: bool):
    """Trace the enclosed code with fused (``True``) or plain matrix products; nested
    inside ``FUSED = False`` it stays plain."""
    global FUSED
    old = FUSED
    FUSED = old and fused
    try:
        yield
    finally:
        FUSED = old


def mv(A, v):
    """``A v``: (..., n, m) times (..., m)."""
    if not FUSED:
        return (A @ v[..., None])[..., 0]
    if REDUCE:
        return jnp.sum(A * v[..., None, :], -1)
    return sum(A[..., :, k] * v[..., None, k] for k in range(A.shape[-1]))


def mtv(A, v):
    """``A^T v``: (..., m, n) transposed times (..., m)."""
    if not FUSED:
        return (jnp.swapaxes(A, -1, -2) @ v[..., None])[..., 0]
    if REDUCE:
        return jnp.sum(A * v[..., :, None], -2)
    return sum(A[..., k, :] * v[..., k, None] for k in range(A.shape[-2]))


def mm(A, B):
    """``A B``: (..., n, m) times (..., m, p)."""
    if not FUSED:
        return A @ B
    if REDUCE:
        return jnp.sum(A[..., :, :, None] * B[..., None, :, :], -2)
    return sum(A[..., :, k, None] * B[..., None, k, :] for k in range(A.shape[-1]))


def mtm(A, B):
    """``A^T B``: (..., m, n) transposed times (..., m, p)."""
    if not FUSED:
        return jnp.swapaxes(A, -1, -2) @ B
    if REDUCE:
        return jnp.sum(A[..., :, :, None] * B[..., :, None, :], -3)
    return sum(A[..., k, :, None] * B[..., k, None, :] for k in range(A.shape[-2]))


# [v]x picks from (0, v, -v); a x b picks a's and b's components in cyclic order
_SKEW_PICKS = np.array([[0, 6, 2], [3, 0, 4], [5, 1, 0]], np.int32)
_NEXT, _AFTER = np.array([1, 2, 0], np.int32), np.array([2, 0, 1], np.int32)


def pick(x, idx, axis=-1):
    """``x`` indexed along ``axis`` by a constant integer array ``idx`` (whose axes take
    its place): one gather, no index arithmetic."""
    ax = axis % x.ndim
    idx = np.asarray(idx, np.int32)
    offset = tuple(range(ax)) + tuple(range(ax + idx.ndim, x.ndim - 1 + idx.ndim))
    dims = jax.lax.GatherDimensionNumbers(offset_dims=offset, collapsed_slice_dims=(ax,), start_index_map=(ax,))
    return jax.lax.gather(x, idx[..., None], dims, x.shape[:ax] + (1,) + x.shape[ax + 1:],
                          mode=jax.lax.GatherScatterMode.PROMISE_IN_BOUNDS)


def skew(v, axis=-1):
    """``[v]x``: (..., 3, 3) of (..., 3); with ``axis``, the vector's components along it
    and the matrix's two axes in their place (the element-last kernel's (..., 3, 3, E))."""
    zero = jnp.zeros_like(jax.lax.slice_in_dim(v, 0, 1, axis=axis))
    return pick(jnp.concatenate([zero, v, -v], axis), _SKEW_PICKS, axis)


def cross(a, b, axis=-1):
    """``a x b``, the components along ``axis``."""
    return pick(a, _NEXT, axis) * pick(b, _AFTER, axis) - pick(a, _AFTER, axis) * pick(b, _NEXT, axis)


def _c(g, axis=-1):
    """``4 / (4 + g.g)``, the components of ``g`` along ``axis`` (summed in their order)."""
    g2 = g * g
    return 4.0 / (4.0 + pick(g2, 0, axis) + pick(g2, 1, axis) + pick(g2, 2, axis))


def rotation_delta(g):
    """``R(g) - I`` of modified Gibbs-Rodriguez parameters (as
    :func:`jfvbeam.rotations.rotation_delta_from_g`)."""
    gx = skew(g)
    return _c(g)[..., None, None] * (gx + 0.5 * mm(gx, gx))


def G(g):
    """``G(g) = 4/(4 + g.g) (I + 1/2 gx)``."""
    return _c(g)[..., None, None] * (jnp.eye(3) + 0.5 * skew(g))
