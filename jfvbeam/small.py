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
"""

from __future__ import annotations

import contextlib

import jax.numpy as jnp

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


def skew(v):
    """``[v]x`` (..., 3, 3), built element by element."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    o = jnp.zeros_like(x)
    return jnp.stack([jnp.stack([o, -z, y], -1), jnp.stack([z, o, -x], -1), jnp.stack([-y, x, o], -1)], -2)


def cross(a, b):
    """``a x b`` (..., 3)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return jnp.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], -1)


def _c(g):
    return 4.0 / (4.0 + g[..., 0] ** 2 + g[..., 1] ** 2 + g[..., 2] ** 2)


def rotation_delta(g):
    """``R(g) - I`` of modified Gibbs-Rodriguez parameters (as
    :func:`jfvbeam.rotations.rotation_delta_from_g`)."""
    gx = skew(g)
    return _c(g)[..., None, None] * (gx + 0.5 * mm(gx, gx))


def G(g):
    """``G(g) = 4/(4 + g.g) (I + 1/2 gx)``."""
    return _c(g)[..., None, None] * (jnp.eye(3) + 0.5 * skew(g))
