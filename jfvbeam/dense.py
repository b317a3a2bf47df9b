"""Dense LU factors that a loop can reuse cheaply: the row permutation, not LAPACK's pivots.

``jax.scipy.linalg.lu_solve`` turns the pivots into a permutation with a ``while_loop`` of
``n`` iterations at every call; inside Newton's loop, whose factors change, XLA cannot
hoist it (20 us at n = 96 on the development machine, more than the two triangular
solves).  :func:`lu_factor` computes the permutation once, with the factorisation.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl


def lu_factor(A):
    """Partial-pivoting LU of ``A`` (n, n): ``(lu, permutation)``, ``A[permutation] = L U``."""
    lu, _, perm = jax.lax.linalg.lu(A)
    return lu, perm


def identity_factors(n: int):
    """:func:`lu_factor` of the identity (n, n) in closed form (a placeholder)."""
    return jnp.eye(n), jnp.arange(n, dtype=jnp.int32)


def lu_solve(factors, b):
    """``x`` with ``A x = b`` for the :func:`lu_factor` factors of ``A``; ``b`` (n,) or (n, k)."""
    lu, perm = factors
    y = jsl.solve_triangular(lu, b[perm], lower=True, unit_diagonal=True)
    return jsl.solve_triangular(lu, y, lower=False)
