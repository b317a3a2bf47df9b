"""Modal analysis about a state at rest: the reference configuration or a static solution.

The element kernels are linearised with ``jax.jacfwd`` three times, with respect to the
nodal displacements/rotations, their rates and their second rates, giving
``M q'' + C q' + K q = 0`` (``K`` includes the prestress and follower-load stiffness of
the state; ``C`` the viscoelastic damping).  Clamped dofs are eliminated; joint
constraints ``B q = 0`` by projecting on an orthonormal basis of the null space of ``B``.
The finite-volume matrices are not symmetric, so the eigenproblem is solved in first-order
form and eigenvalues may be complex: ``lambda = -zeta w +- i w sqrt(1 - zeta^2)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from .. import assembly, programs
from ..model import Model, Params
from ..state import State, initial_state
from . import dynamic as dyn

__all__ = ["linearize", "solve_modes", "ModalResult"]


def _lin_terms(mode, model: Model, params: Params, st: State, dv):
    ctx = dyn._Ctx(mode, "ms", None, jnp.zeros(()))
    grav = dv.grav
    terms = []
    if model.n_beams:
        bd = assembly.beam_data(model, params, st, dN=dv.dN)
        if model.has_damping:
            terms.append(dyn._node_dyn_term(ctx, model.beam_nodes, dyn._viscoelastic, (bd, params.beams.damping), st,
                                            None, True))
        elif mode == "static":
            terms.append(assembly.beam_term(model, params, st, data=bd))
    terms += dyn.inertia_terms(ctx, model, params, st, None, dyn.inertia_nodes(model), dv.bodies, dv.vm, grav)
    if mode != "lin_a":  # aerodynamic damping (velocities) and stiffness (configuration)
        terms += dyn.aero_terms(ctx, model, params, st, None)
    if mode == "static":
        terms += assembly.load_terms(model, params, st, st.loads, weights=dv.dist_w)
        terms += dyn._joint_terms(ctx, model, params, st, None)
    return terms


def linearize(model: Model, params: Params, state: State | None = None, multipliers=None):
    """Dense ``(M, C, K)`` over the unknown vector (node dofs, then multipliers) at ``state``.

    Signs: ``M q'' + C q' + K q + B^T lambda = 0`` with ``K`` bordered by the joint rows.
    ``multipliers``: the joint multipliers of the (static) state, whose reactions add a
    geometric stiffness where a joint is offset from its nodes (a loaded hinge).
    """
    st = initial_state(params) if state is None else state
    dv = dyn.derive(model, params)
    z0 = jnp.zeros(model.n_unknowns)
    if multipliers is not None and model.n_multipliers:
        z0 = z0.at[6 * model.n_nodes:].set(multipliers)
    out = []
    for mode in ("lin_a", "lin_v", "static"):
        terms = _lin_terms(mode, model, params, st, dv)
        if terms:
            _, J, _ = assembly.residual_and_jacobian(terms, z0 if mode == "static" else jnp.zeros_like(z0))
        else:
            J = jnp.zeros((model.n_unknowns, model.n_unknowns))
        out.append(-J)
    return tuple(out)


@dataclass(frozen=True)
class ModalResult:
    """Modes sorted by frequency.

    ``frequencies`` (Hz, undamped natural ``|lambda| / 2 pi``), ``damping_ratios``,
    ``eigenvalues`` (complex, 1/s), ``shapes`` (k, N, 6) nodal displacements and rotations
    (real part, scaled to a unit largest entry), ``labels`` ("axial", "torsion",
    "bending-2" (motion along the node e2 axis), "bending-3") by dominant motion.
    """

    frequencies: np.ndarray
    damping_ratios: np.ndarray
    eigenvalues: np.ndarray
    shapes: np.ndarray
    labels: tuple
    node_ids: tuple


def _jitted_linearize(model: Model):
    """``jax.jit`` of :func:`linearize` for this model (cached on it)."""
    return model.cached("linearize", lambda mv: programs.jit(mv, "linearize", lambda p, s, m: linearize(mv, p, s, m),
                                                             tiered="calls"))


def _label(shape, R, L):
    u = np.einsum("nji,nj->ni", R, shape[:, :3])
    p = np.einsum("nji,nj->ni", R, shape[:, 3:]) * L
    e = {"axial": np.sum(u[:, 0] ** 2), "bending-2": np.sum(u[:, 1] ** 2), "bending-3": np.sum(u[:, 2] ** 2),
         "torsion": np.sum(p[:, 0] ** 2)}
    return max(e, key=e.get)


def solve_modes(model: Model, params: Params, state=None, n_modes: int | None = None) -> ModalResult:
    """Natural frequencies, damping ratios and mode shapes about ``state``: the reference
    (None), a :class:`~jfvbeam.state.State`, or a
    :class:`~jfvbeam.results.StaticSolution` (preferred for prestressed states with
    joints: its multipliers carry the joints' share of the geometric stiffness)."""
    from ..results import StaticSolution

    if not model.has_inertia:
        raise ValueError("modal analysis needs inertia: give the sections mass or add bodies")
    lam = jnp.zeros(model.n_multipliers)
    if isinstance(state, StaticSolution):
        if state.multipliers is not None:
            lam = jnp.asarray(state.multipliers)
        state = state.state
    elif state is not None and model.n_multipliers:
        import warnings

        warnings.warn("solve_modes: a State carries no joint multipliers; pass the StaticSolution so that "
                      "loaded joints contribute their geometric stiffness", stacklevel=2)
    fn = _jitted_linearize(model)
    st = initial_state(params) if state is None else state
    M, C, K = (np.asarray(a) for a in fn(params, st, lam))
    free = model.free_dofs
    n6 = 6 * model.n_nodes
    qf = free[free < n6]
    mf = free[free >= n6]
    Mq, Cq, Kq = (A[np.ix_(qf, qf)] for A in (M, C, K))
    if mf.size:  # constraints B q = 0: project on the null space of B
        B = K[np.ix_(mf, qf)]
        _, sv, Vt = np.linalg.svd(B)
        rank = int(np.sum(sv > 1e-10 * max(sv.max(), 1e-300)))
        T = Vt[rank:].T
    else:
        T = np.eye(qf.size)
    Mr, Cr, Kr = (T.T @ A @ T for A in (Mq, Cq, Kq))
    n = Mr.shape[0]
    # massless dofs (static nodes) are condensed out: M_r must be invertible on the rest
    mdiag = np.abs(np.diag(Mr))
    massive = mdiag > 1e-12 * mdiag.max()
    if not np.all(massive):
        a, b = np.flatnonzero(massive), np.flatnonzero(~massive)
        # static condensation: q_b = -K_bb^-1 K_ba q_a (no inertia or damping on b)
        Kbb_inv_Kba = np.linalg.solve(Kr[np.ix_(b, b)], Kr[np.ix_(b, a)])
        S = np.zeros((n, a.size))
        S[a, np.arange(a.size)] = 1.0
        S[b] = -Kbb_inv_Kba
        Mr, Cr, Kr = (S.T @ A @ S for A in (Mr, Cr, Kr))
        T = T @ S
        n = a.size
    if np.any(Cr):  # damped: first-order form
        Minv = np.linalg.inv(Mr)
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ Kr, -Minv @ Cr]])
        lam, V = np.linalg.eig(A)
    else:  # undamped: M^-1 K v = w^2 v (half the size, more accurate eigenvectors)
        mu, V = np.linalg.eig(np.linalg.solve(Mr, Kr))
        lam = 1j * np.sqrt(mu.astype(complex))
        lam = np.where(lam.imag < 0, -lam, lam)
    keep = lam.imag > 1e-9 * np.abs(lam).max()  # one of each conjugate pair (oscillatory modes)
    overdamped = np.abs(lam.imag) <= 1e-9 * np.abs(lam).max()
    lam_all = np.concatenate([lam[keep], lam[overdamped]])
    V_all = np.concatenate([V[:, keep], V[:, overdamped]], 1)
    order = np.argsort(np.abs(lam_all))
    lam_all, V_all = lam_all[order], V_all[:, order]
    if n_modes is not None:
        lam_all, V_all = lam_all[:n_modes], V_all[:, :n_modes]
    wn = np.abs(lam_all)
    zeta = -lam_all.real / np.where(wn > 0, wn, 1.0)
    shapes = np.zeros((lam_all.size, n6))
    phys = T @ V_all[:n]  # (nq, k)
    # rotate each complex shape so its largest entry is real, then keep the real part
    big = phys[np.argmax(np.abs(phys), axis=0), np.arange(phys.shape[1])]
    phys = (phys / np.where(np.abs(big) > 0, big, 1.0)).real
    shapes[:, qf] = phys.T
    shapes = shapes.reshape(-1, model.n_nodes, 6)
    R = np.asarray(st.R)
    labels = tuple(_label(s, R, model.length_scale) for s in shapes)
    return ModalResult(wn / (2 * np.pi), zeta, lam_all, shapes, labels, model.node_ids)


# ----------------------------------------------------------------------------------------
# differentiable eigenvalues
# ----------------------------------------------------------------------------------------
def _reduction_structure(model: Model, M, K):
    """Static (numpy) data of the reduction: free dof sets, null-space basis of the
    constraints at the linearisation point, and which reduced dofs carry mass."""
    free = model.free_dofs
    n6 = 6 * model.n_nodes
    qf, mf = free[free < n6], free[free >= n6]
    M, K = np.asarray(M), np.asarray(K)
    if mf.size:
        _, sv, Vt = np.linalg.svd(K[np.ix_(mf, qf)])
        T0 = Vt[int(np.sum(sv > 1e-10 * max(sv.max(), 1e-300))):].T
    else:
        T0 = np.eye(qf.size)
    md = np.abs(np.diag(T0.T @ M[np.ix_(qf, qf)] @ T0))
    massive = md > 1e-12 * md.max()
    return qf, mf, T0, np.flatnonzero(massive), np.flatnonzero(~massive)


def eigenvalues(model: Model, params: Params, state: State | None = None, multipliers=None, *,
                n_modes: int | None = None, structure=None, shapes: bool = False):
    """Complex eigenvalues ``lambda`` (1/s) of the linearised model, one per mode
    (``Im >= 0``), sorted by ``|lambda|``: traced, differentiable in ``params`` (and in the
    state), batchable with ``vmap``.

    Natural frequency ``|lambda| / 2 pi`` (Hz), damping ratio ``-Re lambda / |lambda|``.
    The reduction is that of :func:`solve_modes`: clamped dofs removed, joints by a basis
    of the constraints' null space (kept exact under perturbation by projecting a fixed
    basis, ``T = (I - B^+ B) T0``), massless dofs statically condensed.  Derivatives are
    the eigenvalue sensitivities of the non-symmetric pencil (left and right
    eigenvectors, through ``jnp.linalg.eigvals``); they are undefined where two
    eigenvalues coincide (e.g. equal flap and chord frequencies of a symmetric section).
    ``structure``: the static reduction data, computed once per model from concrete
    parameters (pass ``eigen_structure(model, params)`` when calling under ``jit``/``vmap``).
    CPU only (``eigvals`` has no GPU kernel in JAX).  ``shapes=True`` also returns the
    mode shapes (k, N, 6) (real parts, largest entry 1; not differentiated: for
    identifying modes, e.g. to track the first torsion mode through a design change).
    """
    if not model.has_inertia:
        raise ValueError("modal analysis needs inertia: give the sections mass or add bodies")
    st = initial_state(params) if state is None else state
    lam0 = jnp.zeros(model.n_multipliers) if multipliers is None else multipliers
    M, C, K = linearize(model, params, st, lam0)
    if structure is None:
        structure = eigen_structure(model, params, state, multipliers)
    qf, mf, T0, a, b = structure
    Mq, Cq, Kq = (A[jnp.ix_(qf, qf)] for A in (M, C, K))
    T = jnp.asarray(T0)
    if mf.size:
        B = K[jnp.ix_(mf, qf)]
        T = T - B.T @ jnp.linalg.solve(B @ B.T, B @ T)
    Mr, Cr, Kr = (T.T @ A @ T for A in (Mq, Cq, Kq))
    if b.size:  # static condensation of massless dofs
        S = jnp.zeros((Mr.shape[0], a.size)).at[a, np.arange(a.size)].set(1.0)
        S = S.at[b].set(-jnp.linalg.solve(Kr[jnp.ix_(b, b)], Kr[jnp.ix_(b, a)]))
        Mr, Cr, Kr = (S.T @ A @ S for A in (Mr, Cr, Kr))
    n = Mr.shape[0]
    # shift-invert about a small negative shift: the low modes, the ones of interest, are
    # then the largest eigenvalues and come out to full relative precision (plain M^-1 K
    # loses (w_max / w)^2 of it); the shift keeps K - sigma M regular with rigid modes
    norm = lambda A: jnp.max(jnp.sum(jnp.abs(A), 1))
    sigma = -1e-8 * jax.lax.stop_gradient(norm(Kr) / norm(Mr))
    if model.has_damping or model.has_aero or params.frame is not None:
        MiK, MiC = jnp.linalg.solve(Mr, Kr), jnp.linalg.solve(Mr, Cr)
        A = jnp.block([[jnp.zeros((n, n)), jnp.eye(n)], [-MiK, -MiC]])
        s = -jnp.sqrt(-sigma)
        inv = jnp.linalg.solve(A - s * jnp.eye(2 * n), jnp.eye(2 * n))
        lam = s + 1.0 / jnp.linalg.eigvals(inv)
    else:
        inv = jnp.linalg.solve(Kr - sigma * Mr, Mr)
        mu = sigma + 1.0 / jnp.linalg.eigvals(inv)
        lam = 1j * jnp.sqrt(mu.astype(complex))
        lam = jnp.where(lam.imag < 0, -lam, lam)
    key = jnp.where(lam.imag >= -1e-9 * jnp.max(jnp.abs(lam)), jnp.abs(lam), jnp.inf)
    order = jnp.argsort(jax.lax.stop_gradient(key))[: n if n_modes is None else n_modes]
    if not shapes:
        return lam[order]
    # eigenvectors of the same (frozen) matrix, matched to the eigenvalues by value
    mu_v, V = jnp.linalg.eig(jax.lax.stop_gradient(inv))
    ls = jax.lax.stop_gradient(lam[order])
    mu_sel = 1.0 / (ls - s) if inv.shape[0] == 2 * n else 1.0 / (ls.imag**2 - sigma)
    pick = jnp.argmin(jnp.abs(mu_v[None, :] - mu_sel[:, None]), axis=1)
    Tn = jax.lax.stop_gradient(T if not b.size else T @ S)
    phys = Tn @ V[:n, pick]
    big = jnp.take_along_axis(phys, jnp.argmax(jnp.abs(phys), axis=0)[None], 0)
    phys = (phys / jnp.where(jnp.abs(big) > 0, big, 1.0)).real
    out = jnp.zeros((phys.shape[1], 6 * model.n_nodes)).at[:, qf].set(phys.T)
    return lam[order], out.reshape(-1, model.n_nodes, 6)


def eigen_structure(model: Model, params: Params, state: State | None = None, multipliers=None):
    """The static reduction data of :func:`eigenvalues` at concrete ``params``."""
    if any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves((params, state, multipliers))):
        raise TypeError("eigenvalues() under jit/vmap/grad needs structure=eigen_structure(model, params) "
                        "computed beforehand from concrete parameters")
    fn = _jitted_linearize(model)
    st = initial_state(params) if state is None else state
    lam = jnp.zeros(model.n_multipliers) if multipliers is None else multipliers
    M, _, K = fn(params, st, lam)
    return _reduction_structure(model, M, K)


def natural_frequencies(lam):
    """Natural frequencies (Hz) and damping ratios of eigenvalues ``lam`` (1/s)."""
    wn = jnp.abs(lam)
    return wn / (2 * jnp.pi), -lam.real / jnp.where(wn > 0, wn, 1.0)
