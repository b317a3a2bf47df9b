"""Linear buckling: prestress under a reference load, geometric stiffness, eigenproblem.

The prestress state is the linear static solution under ``params.loads`` (the reference
load); its section forces ``theta~_0`` enter the beam kernel as a prestress.  Because the
residual is linear in the prestress, ``K_sigma = J(q=0; theta~_0) - J(q=0; 0)`` is exactly
the geometric stiffness from the linearisation of the arm matrix ``A`` and of the
rotation of the internal forces (paper, "Euler Critical Load"), plus the load stiffness
of follower / distributed loads.  Critical load factors solve
``(K_0 + lambda K_sigma) v = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from .. import assembly, programs
from ..model import Model, Params
from ..state import initial_state
from .static import _linear_system, _terms

__all__ = ["solve_buckling", "BucklingResult"]


@dataclass(frozen=True)
class BucklingResult:
    """``load_factors`` (sorted by magnitude; negative = reversed load) and ``modes``
    (k, N, 6): displacement and rotation of every node, scaled to unit largest entry."""

    load_factors: np.ndarray
    modes: np.ndarray
    node_ids: tuple

    @property
    def critical(self):
        """Smallest positive load factor."""
        pos = self.load_factors[self.load_factors > 0]
        return float(pos[0]) if pos.size else np.inf


def _matrices(model: Model):
    lin = _linear_system(model)

    def run(params: Params):
        _, _, sec, _ = lin(params)
        st = initial_state(params)
        z0 = jnp.zeros(model.n_unknowns)
        _, K0, _ = assembly.residual_and_jacobian(_terms(model, params, st, params.loads, with_loads=False), z0)
        _, Kp, _ = assembly.residual_and_jacobian(
            _terms(model, params, st, params.loads, prestress=params.beams.prestress + sec.theta_local,
                   with_loads=False), z0)
        Ks = Kp - K0
        lt = _terms(model, params, st, params.loads, with_beams=False, with_joints=False)
        if lt:
            _, KL, _ = assembly.residual_and_jacobian(lt, z0)
            Ks = Ks + KL
        return K0, Ks

    return run


def solve_buckling(model: Model, params: Params, n_modes: int | None = None) -> BucklingResult:
    """Critical load factors of the reference load ``params.loads`` and buckling modes."""
    model.require_grounded("buckling analysis")
    fn = model.cached("buckling", lambda mv: programs.jit(mv, "buckling", _matrices(mv), tiered="calls"))
    K0, Ks = (np.asarray(a) for a in fn(params))
    free = model.free_dofs
    # equilibrate K0 (rows, columns) before solving: shear-stiff sections give entries
    # spanning many decades, and the scaling keeps the eigenvalues at round-off accuracy
    K0f, Ksf = K0[np.ix_(free, free)], Ks[np.ix_(free, free)]
    r = 1.0 / np.max(np.abs(K0f), axis=1)
    c = 1.0 / np.max(np.abs(K0f * r[:, None]), axis=0)
    A = -(c[:, None] * np.linalg.solve(r[:, None] * K0f * c[None, :], r[:, None] * Ksf))
    mu, V = np.linalg.eig(A)
    scale = np.max(np.abs(mu)) if mu.size else 0.0
    keep = (np.abs(mu) > 1e-10 * scale) & (np.abs(mu.imag) <= 1e-8 * np.abs(mu))
    lam = 1.0 / mu[keep].real
    V = V[:, keep].real
    order = np.argsort(np.abs(lam))
    lam, V = lam[order], V[:, order]
    if n_modes is not None:
        lam, V = lam[:n_modes], V[:, :n_modes]
    modes = np.zeros((lam.size, model.n_unknowns))
    modes[:, free] = V.T
    modes = modes[:, : 6 * model.n_nodes]
    modes /= np.max(np.abs(modes), axis=1, keepdims=True)
    return BucklingResult(lam, modes.reshape(lam.size, model.n_nodes, 6), model.node_ids)
