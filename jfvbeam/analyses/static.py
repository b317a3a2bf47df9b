"""Static analyses: nonlinear (Newton, adaptive load increments, updated Lagrangian) and linear.

Nonlinear: the loads are ramped linearly from those already applied in ``state`` to those
in ``params``.  Each accepted increment becomes the reference for the next (updated
Lagrangian), so nodal and section rotations of any size are reached through small
incremental Gibbs-Rodriguez parameters.  A failed increment is halved and retried; the
whole path runs inside one jitted ``lax.while_loop``, compiled once per model.

Linear: the paper's Eq. 14 form, ``K u = f`` with ``K = -dr/dq`` of the internal forces at
the stress-free reference configuration (no load stiffness, no prestress).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .. import assembly, banded, gather, programs
from ..errors import SolverError, Status
from ..model import LoadParams, Model, Params
from ..newton import NewtonOptions, dof_weights, newton, solve_equilibrated
from ..results import StaticSolution, relative_rotation_vectors, rotations_from_g, section_forces
from ..rotations import rotation_from_g
from ..state import State, advance, initial_state

__all__ = ["solve_static", "solve_linear_static", "evaluate", "force_scale"]


def force_scale(model: Model, lp: LoadParams):
    """Scale of the applied loads (N): largest force, or couple / length scale."""
    L = model.length_scale
    parts = [jnp.array(1e-12)]
    for a in lp:
        if a.shape[0]:
            parts.append(jnp.max(jnp.abs(a[:, :3])))
            parts.append(jnp.max(jnp.abs(a[:, 3:])) / L)
    return jnp.max(jnp.stack(parts))


def _terms(model, params, state, lp, prestress=None, with_beams=True, with_loads=True, with_joints=True):
    """Terms of the static residual: beams, motion-dependent loads, gravity and joints."""
    from .dynamic import static_terms

    terms = []
    if with_beams and model.n_beams:
        terms.append(assembly.beam_term(model, params, state, prestress))
    if with_loads:
        terms += assembly.load_terms(model, params, state, lp)
    terms += static_terms(model, params, state, with_joints=with_joints, with_gravity=with_loads)
    return terms


def _rj(model, params, state, lp, plan=None):
    terms = _terms(model, params, state, lp)
    dead = assembly.dead_load_vector(model, lp, model.n_unknowns)

    def rj(z):
        r, J, _ = assembly.residual_and_jacobian(terms, z, plan)
        return r + dead, J

    return rj


def evaluate(model: Model, params: Params, state: State, z=None):
    """Node residual (N, 6), beam section report and full residual at ``state + z``.

    ``z``: the unknown vector (node increments, then joint multipliers); default zero.
    """
    z = jnp.zeros(model.n_unknowns) if z is None else jnp.asarray(z).reshape(-1)
    if z.shape[0] == 6 * model.n_nodes and model.n_multipliers:
        z = jnp.concatenate([z, jnp.zeros(model.n_multipliers)])
    terms = _terms(model, params, state, state.loads)
    r, auxs = assembly.residual(terms, z)
    r = r + assembly.dead_load_vector(model, state.loads, model.n_unknowns)
    return r[: 6 * model.n_nodes].reshape(-1, 6), (auxs[0] if model.n_beams else None)


def joint_reactions(model: Model, params: Params, state: State, multipliers):
    """(n_joints, 6) force and moment each joint exerts on its node a (global), ``B^T lambda``
    at ``state``; joints in the order of ``model.joint_ids``."""
    from .dynamic import static_terms

    if not model.n_multipliers:
        return jnp.zeros((0, 6))
    z = jnp.concatenate([jnp.zeros(6 * model.n_nodes), multipliers])
    out = [jax.vmap(tm.kernel)(z[tm.idx], tm.data)[0][:, :6]
           for tm in static_terms(model, params, state, with_joints=True, with_gravity=False)]
    return jnp.concatenate(out, 0)


def static_force_scale(model: Model, params: Params, start: LoadParams | None = None):
    """Force scale (N) of a static problem: applied loads, weight and centrifugal loads."""
    fs = force_scale(model, params.loads)
    if start is not None:
        fs = jnp.maximum(fs, force_scale(model, start))
    if (model.has_gravity or params.frame is not None) and model.has_inertia:
        from .dynamic import node_bodies, volume_masses

        tot = jnp.sum(node_bodies(model, params)[1].mass)
        if model.beam_inertia == "consistent":
            tot = tot + jnp.sum(volume_masses(params, model).w_mass)
        if model.has_gravity:
            fs = jnp.maximum(fs, tot * jnp.linalg.norm(params.gravity))
        if params.frame is not None:  # centrifugal load scale
            fs = jnp.maximum(fs, tot * jnp.sum(params.frame.omega**2) * model.length_scale)
    return fs


class _PathResult(NamedTuple):
    state: State
    status: jnp.ndarray
    load_factor: jnp.ndarray
    steps: jnp.ndarray
    iterations: jnp.ndarray
    residual_norm: jnp.ndarray
    step_size: jnp.ndarray
    multipliers: jnp.ndarray


def _interp(a: LoadParams, b: LoadParams, lam):
    return LoadParams(*(x + lam * (y - x) for x, y in zip(a, b)))


def _static_path(model: Model, opts: NewtonOptions, max_steps: int):
    free, is_free = model.free_dofs, model.free_mask
    plan = banded.choose(model, opts.linear_solver)
    N, nz, nm = model.n_nodes, model.n_unknowns, model.n_multipliers

    def run(params: Params, state: State, dlam0, min_dlam):
        start, target = state.loads, params.loads
        fs = static_force_scale(model, params, start)
        wr, wq = dof_weights(N, fs, model.length_scale, nm)

        def cond(c):
            st, lam, dlam, status, steps, its, rn, z_prev, dlam_prev = c
            return (lam < 1.0) & (status == Status.SUCCESS) & (steps < max_steps)

        def body(c):
            st, lam, dlam, status, steps, its, rn, z_prev, dlam_prev = c
            lam_try = jnp.minimum(lam + dlam, 1.0)
            lp = _interp(start, target, lam_try)
            # secant predictor: repeat the last converged increment, scaled to this step;
            # multipliers (totals, not increments) from the last converged step
            ratio = (lam_try - lam) / jnp.where(dlam_prev > 0, dlam_prev, 1.0)
            z_sec = jnp.concatenate([z_prev[: 6 * N] * ratio, z_prev[6 * N:]])
            z_sec = jnp.where(is_free, z_sec, 0.0)
            z_zero = jnp.concatenate([jnp.zeros(6 * N), z_prev[6 * N:]])
            # start from whichever of the secant predictor and the last state balances better
            # (the secant guess overshoots on strongly curving paths such as the roll-up)
            terms = _terms(model, params, st, lp)
            dead = assembly.dead_load_vector(model, lp, model.n_unknowns)
            norm = lambda z: jnp.max(jnp.abs((assembly.residual(terms, z)[0] + dead)[free] * wr[free]))
            z0 = jnp.where(norm(z_sec) < norm(z_zero), z_sec, z_zero)
            res = newton(_rj(model, params, st, lp, plan), z0, free, wr, wq, opts, plan=plan)
            ok = res.status == Status.SUCCESS
            z_prev = jnp.where(ok, res.q, z_zero)  # failed: keep the multipliers, drop the increments
            dlam_prev = jnp.where(ok, lam_try - lam, 0.0)
            _, sec = evaluate(model, params, st._replace(loads=lp), res.q)
            new = advance(st, res.q[: 6 * N].reshape(N, 6), sec, lp)
            st = jax.tree_util.tree_map(lambda a, b: jnp.where(ok, a, b), new, st)
            lam = jnp.where(ok, lam_try, lam)
            dlam_next = jnp.where(ok, jnp.minimum(2.0 * dlam, dlam0), 0.5 * dlam)
            status = jnp.where(ok | (dlam_next >= min_dlam), Status.SUCCESS, res.status).astype(jnp.int32)
            return st, lam, dlam_next, status, steps + 1, its + res.iterations, res.residual_norm, z_prev, dlam_prev

        init = (state, jnp.float64(0.0), jnp.float64(dlam0), jnp.int32(Status.SUCCESS), jnp.int32(0), jnp.int32(0),
                jnp.float64(0.0), jnp.concatenate([jnp.zeros(6 * N), state_multipliers(state, nm)]), jnp.float64(0.0))
        st, lam, dlam, status, steps, its, rn, z_last, _ = jax.lax.while_loop(cond, body, init)
        status = jnp.where((status == Status.SUCCESS) & (lam < 1.0), Status.STEP_TOO_SMALL, status)
        return _PathResult(st, status, lam, steps, its, rn, dlam, z_last[6 * N:])

    return run


def state_multipliers(state, nm):
    return jnp.zeros(nm)


def _solution(model: Model, params: Params, state: State, status, steps=0, its=0, multipliers=None) -> StaticSolution:
    fn = model.cached("evaluate", lambda mv: programs.jit(mv, "evaluate", lambda p, s, m: (
        evaluate(mv, p, s), joint_reactions(mv, p, s, m)), tiered="calls"))
    lam = jnp.zeros(model.n_multipliers) if multipliers is None else multipliers
    (r, sec), jr = fn(params, state, lam)
    r = np.asarray(r)
    x = np.asarray(state.x)
    R = np.asarray(state.R)
    return StaticSolution(
        node_ids=model.node_ids,
        position=x,
        rotation=R,
        displacement=x - np.asarray(params.nodes.position),
        rotation_vector=relative_rotation_vectors(R, np.asarray(params.nodes.orientation)),
        reactions={model.node_ids[i]: -r[i] for i in model.clamped_nodes},
        joint_reactions=dict(zip(model.joint_ids, np.asarray(jr))),
        sections=section_forces(sec, model.beam_arclength),
        status=Status(int(status)),
        load_steps=int(steps),
        iterations=int(its),
        state=state,
        multipliers=None if multipliers is None else np.asarray(multipliers),
    )


def solve_static(model: Model, params: Params, state: State | None = None, *, steps: int = 1,
                 min_step: float = 1e-6, max_steps: int = 10_000, newton_options: NewtonOptions = NewtonOptions(),
                 raise_on_failure: bool = True) -> StaticSolution:
    """Nonlinear static equilibrium under ``params.loads``.

    Starts from ``state`` (default: the stress-free initial state) and ramps the loads
    from ``state.loads`` to ``params.loads`` in ``steps`` equal increments, halving an
    increment that fails (down to ``min_step`` of the total).  Raises
    :class:`~jfvbeam.errors.SolverError` on failure (or returns the partial solution with
    its status when ``raise_on_failure`` is false).
    """
    if int(steps) < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    model.require_grounded("static analysis")
    state = initial_state(params) if state is None else state
    key = ("static", newton_options, int(max_steps))
    fn = model.cached(key, lambda mv: programs.jit(mv, key, _static_path(mv, newton_options, int(max_steps)),
                                                         tiered="calls"))
    out = fn(params, state, jnp.float64(1.0 / steps), jnp.float64(min_step))
    status = Status(int(out.status))
    if status != Status.SUCCESS and raise_on_failure:
        raise SolverError(
            f"static solve failed at load step {int(out.steps)} (load factor {float(out.load_factor):.6g} of 1 "
            f"reached, last increment {float(out.step_size):.3g}): {status.describe()}; "
            f"scaled residual {float(out.residual_norm):.3e}"
        )
    return _solution(model, params, out.state, status, out.steps, out.iterations, out.multipliers)


def _linear_system(model: Model):
    """Jitted ``params -> (q, r_int_lin, sections_lin)`` of the linear analysis."""
    free = model.free_dofs

    def run(params: Params):
        st = initial_state(params)
        lp = params.loads
        q0 = jnp.zeros((model.n_nodes, 6))
        z0 = jnp.zeros(model.n_unknowns)
        terms_int = _terms(model, params, st, lp, with_loads=False)
        _, K, _ = assembly.residual_and_jacobian(terms_int, z0)
        r_ext, _ = assembly.residual(_terms(model, params, st, lp, with_beams=False, with_joints=False), z0)
        r_ext = r_ext + assembly.dead_load_vector(model, lp, model.n_unknowns)
        qf = solve_equilibrated(K[jnp.ix_(free, free)], -r_ext[free])
        z = gather.put(model.n_unknowns, free, qf)
        reac = -(K @ z + r_ext)[: 6 * model.n_nodes]
        q = z[: 6 * model.n_nodes]
        if model.n_beams:
            data = assembly.beam_data(model, params, st)
            f = lambda qq: jax.vmap(assembly.beam3.sections)(qq[model.beam_nodes], data)
            sec0, dsec = jax.jvp(f, (q0,), (q.reshape(-1, 6),))
            sec = sec0._replace(theta=dsec.theta, theta_local=dsec.theta_local, psi=dsec.psi,
                                position=sec0.position + dsec.position)
        else:
            sec = None
        jr = joint_reactions(model, params, st, z[6 * model.n_nodes:])
        return q.reshape(-1, 6), reac.reshape(-1, 6), sec, jr

    return run


def solve_linear_static(model: Model, params: Params) -> StaticSolution:
    """Linear static analysis about the stress-free reference (paper Eq. 14).

    Positions are ``x0 + u``; rotations ``R(phi) R0`` with the small rotation vector
    ``phi``, which is reported as ``rotation_vector``; internal forces are the
    linearised ones.
    """
    model.require_grounded("linear static analysis")
    fn = model.cached("linear", lambda mv: programs.jit(mv, "linear", _linear_system(mv), tiered="calls"))
    q, reac, sec, jr = fn(params)
    q = np.asarray(q)
    reac = np.asarray(reac)
    x0 = np.asarray(params.nodes.position)
    R = rotations_from_g(q[:, 3:]) @ np.asarray(params.nodes.orientation)
    return StaticSolution(
        node_ids=model.node_ids,
        position=x0 + q[:, :3],
        rotation=R,
        displacement=q[:, :3],
        rotation_vector=q[:, 3:],
        reactions={model.node_ids[i]: reac[i] for i in model.clamped_nodes},
        joint_reactions=dict(zip(model.joint_ids, np.asarray(jr))),
        sections=section_forces(sec, model.beam_arclength),
        status=Status.SUCCESS,
    )


# ----------------------------------------------------------------------------------------
# differentiable equilibrium
# ----------------------------------------------------------------------------------------
class Equilibrium(NamedTuple):
    """A static equilibrium as traced arrays (for ``jax.grad`` / ``jvp`` / ``vmap``).

    ``state``: the configuration; ``multipliers``: joint multipliers; ``sections``: the
    beam section report at the evaluation points (``theta`` (E, 2, 6) global internal
    forces and moments, N and N m; ``theta_local`` in the section frames; ``psi`` strains
    and curvatures), or None without beams; ``status``: a :class:`Status` code (int32, 0 on
    success; one bad member of a ``vmap`` batch does not affect the others).
    """

    state: State
    multipliers: jnp.ndarray
    sections: object
    status: jnp.ndarray


ROTATION_LIMIT = 0.9 * np.pi  # node rotations from the reference above this are refused


def _total_increment(model: Model, params: Params, st: State, multipliers):
    """Unknowns that take the stress-free reference to ``st`` in one increment."""
    from ..rotations import g_from_rotation, rotvec_from_rotation

    dR = jnp.einsum("nij,nkj->nik", st.R, params.nodes.orientation)
    q = jnp.concatenate([st.x - params.nodes.position, g_from_rotation(dR)], -1)
    angle = jnp.max(jnp.linalg.norm(rotvec_from_rotation(dR), axis=-1), initial=0.0)
    z = jnp.concatenate([q.reshape(-1), multipliers])
    return jnp.where(model.free_mask, z, 0.0), angle


def _equilibrium_root(model: Model, opts: NewtonOptions):
    """IFT-differentiable root of the total-Lagrangian residual (reference -> solution)."""
    from ..implicit import implicit_root

    N, nz, nm = model.n_nodes, model.n_unknowns, model.n_multipliers

    def reference(params):
        return initial_state(params)._replace(loads=params.loads)

    def residual(params, z):
        st0 = reference(params)
        r, _ = assembly.residual(_terms(model, params, st0, params.loads), z)
        return r + assembly.dead_load_vector(model, params.loads, nz)

    plan = banded.choose(model, opts.linear_solver)

    def jacobian(params, z):
        return _rj(model, params, reference(params), params.loads, plan)(z)[1]

    def solver(params, z0):
        wr, wq = dof_weights(N, static_force_scale(model, params), model.length_scale, nm)
        res = newton(_rj(model, params, reference(params), params.loads, plan), z0, model.free_dofs, wr, wq, opts,
                     plan=plan)
        return res.q, res.status

    return implicit_root(residual, jacobian, solver, model.free_dofs, plan), reference


def equilibrium(model: Model, params: Params, *, steps: int = 1, min_step: float = 1e-6, max_steps: int = 10_000,
                newton_options: NewtonOptions = NewtonOptions()) -> Equilibrium:
    """Nonlinear static equilibrium under ``params.loads``, differentiable in ``params``.

    A traceable counterpart of :func:`solve_static` for use inside ``jax.grad``, ``jax.jvp``,
    ``jax.vmap`` and ``jax.jit``: nothing is raised, a status is returned.  The solution is
    reached along the same incremental (updated-Lagrangian) path as :func:`solve_static`,
    then re-converged in one increment from the stress-free reference; derivatives come
    from the implicit function theorem on that total-Lagrangian residual (one extra
    linear solve), exact for every parameter, reference geometry included.  Node
    rotations must stay below 0.9 pi from the reference (status ``ROTATION_TOO_LARGE``
    otherwise).
    """
    key = ("static", newton_options, int(max_steps))
    path = model.cached(("static-path",) + key[1:], lambda mv: _static_path(mv, newton_options, int(max_steps)))
    root, reference = model.cached(("equilibrium-root", newton_options),
                                   lambda mv: _equilibrium_root(mv, newton_options))
    frozen = jax.lax.stop_gradient(params)
    out = path(frozen, initial_state(frozen), jnp.float64(1.0 / int(steps)), jnp.float64(min_step))
    z0, angle = _total_increment(model, frozen, out.state, out.multipliers)
    z, status = root(params, z0)
    status = jnp.where(out.status != Status.SUCCESS, out.status, status)
    status = jnp.where(angle > ROTATION_LIMIT, Status.ROTATION_TOO_LARGE, status).astype(jnp.int32)
    st0 = reference(params)
    N = model.n_nodes
    sec = None
    if model.n_beams:
        _, auxs = assembly.residual(_terms(model, params, st0, params.loads)[:1], z)
        sec = auxs[0]
    st = advance(st0, z[: 6 * N].reshape(N, 6), sec, params.loads)
    return Equilibrium(st, z[6 * N:], sec, status)


def check(status, what: str = "static solve"):
    """Raise :class:`SolverError` unless every entry of ``status`` (a batch) is SUCCESS."""
    s = np.atleast_1d(np.asarray(status))
    bad = np.flatnonzero(s != Status.SUCCESS)
    if bad.size:
        i = int(bad[0])
        where = f" (batch member {i}, {bad.size} of {s.size} failed)" if s.size > 1 else ""
        raise SolverError(f"{what} failed{where}: {Status(int(s[i])).describe()}")
