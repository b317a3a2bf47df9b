"""Dynamic analysis: implicit time integration of the multibody DAE in one jitted scan.

Per step the Newton unknowns are the nodal ``(u, g)`` increments and the joint
multipliers; the integrator (:mod:`jfvbeam.integrators`) turns them into velocities and
accelerations, and every element kernel (beams, viscoelastic beams, bodies, consistent
beam inertia, follower loads, joints) is differentiated with ``jax.jacfwd``.  The time
loop is a ``lax.scan`` over output intervals of ``save_every`` steps; each step is a
``lax.while_loop`` that halves the step after a Newton failure (variable-step
coefficients for the two-step method) and gives up with a status after ``max_cuts``
halvings.  Nothing is recompiled when parameters, the time step, ``rho_inf`` or load and
drive histories change (only their *kinds* and the model topology are static).  A
converged step's section forces, joint reactions and constraint violation are those of
Newton's last evaluation, at the converged unknowns (:func:`jfvbeam.newton.newton`'s
``report``), so the step evaluates its elements nowhere else; the differentiable loop
re-evaluates them after the solve, where they carry the solution's derivatives.

Initial conditions: positions, orientations, velocities and angular velocities come from
the model; accelerations and multipliers are made consistent with them by solving the
dynamic equilibrium together with the acceleration-level constraints (least squares, so
massless "static" nodes get zero acceleration).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .. import assembly, banded, gather, integrators, programs, small, timefunctions, traced
from ..elements import aero, beam3, inertia, joints, loads
from ..errors import SolverError, Status
from ..implicit import implicit_root, least_squares
from ..model import LoadParams, Model, Params
from ..newton import NewtonOptions, NewtonResult, dof_weights, equilibrate, newton, placeholder_factorization
from ..rotations import rotation_delta_from_g
from ..state import State, initial_state

__all__ = ["simulate", "Simulation"]

# The time loop takes the beams' element-last kernel at every size (assembly's
# ``batched_from``) for the step Jacobian, the residual-only iterations and the section
# update: one step is a few hundred small kernels, and the per-element kernel's matrix
# products were a third of them (P5 / P6 at N = 4-32: 0.71-0.93x the time per step,
# benchmarks/probes/step_ab.py element_last; benchmarks/README.md, "P5 / P6: the
# element-last kernel in the time loop").
STEP_BATCHED_MIN_ELEMENTS = 1
# The banded consistent start (_banded_start) falls back to the dense least squares where
# a block inverse or a border pivot ratio exceeds START_SINGULAR (after equilibration) or
# the equations' residual at its solution exceeds START_RESIDUAL of their terms
START_SINGULAR = 1e12
START_RESIDUAL = 1e-8
# ... taken from this many free unknowns where the model's Jacobian is banded (the dense
# least squares: ~0.03 s at 400 unknowns, 0.3 s at 768, 20 s at 3 072), with the dense
# fallback up to START_DENSE_MAX free unknowns
START_BANDED_MIN = 400
START_DENSE_MAX = 6000
# A step's outcome (the new carry or the failed one) is chosen by one ``lax.cond`` instead of
# a select per carry array: run time level, first call 0.4-1.2 s shorter on P3 / P4 / P6
# (benchmarks/probes/step_ab.py select_cond, session 11)
SELECT_BY_COND = True
# Factors kept across steps are applied co-rotated with the nodes (``newton``'s
# ``node_frames``): a spinning rotor's Jacobian turns with it (benchmarks/README.md, "the
# kept factors co-rotated")
ROTATE_KEPT_FACTORS = True


# ----------------------------------------------------------------------------------------
# model-derived traced data
# ----------------------------------------------------------------------------------------
def inertia_nodes(model: Model):
    """Static list of nodes that carry a rigid body (user bodies and lumped beam chunks)."""
    s = set(int(i) for i in model.body_nodes)
    if model.beam_inertia == "lumped":
        s |= set(int(i) for i in model.beam_nodes.ravel())
    return np.array(sorted(s), dtype=np.int32)


def volume_masses(params: Params, model: Model):
    c = model.beam_nodes
    m = params.beams.mass
    return jax.vmap(inertia.volume_mass)(params.nodes.position[c], params.nodes.orientation[c], params.beams.offset,
                                         params.beams.orientation, m.mass, m.centre, m.inertia)


def node_bodies(model: Model, params: Params):
    """RigidBody arrays over :func:`inertia_nodes` (user bodies + lumped beam inertia)."""
    nodes = inertia_nodes(model)
    N = model.n_nodes
    at, parts = [], []  # the user's bodies, then the beams' lumped inertia
    if len(model.body_nodes):
        at.append(np.asarray(model.body_nodes).reshape(-1))
        parts.append(params.bodies)
    if model.beam_inertia == "lumped":
        lb = jax.vmap(inertia.lumped_bodies)(volume_masses(params, model))
        at.append(np.asarray(model.beam_nodes).reshape(-1))
        parts.append(jax.tree.map(lambda a: a.reshape((-1,) + a.shape[2:]), lb))
    if not at:
        return nodes, inertia.RigidBody(jnp.zeros(len(nodes)), jnp.zeros((len(nodes), 3)), jnp.zeros((len(nodes), 3, 3)))
    at = np.concatenate(at)
    total = [gather.add_at(N, at, jnp.concatenate([getattr(b, f) for b in parts])) for f in ("mass", "S", "J")]
    return nodes, inertia.RigidBody(*(a[nodes] for a in total))


class Derived(NamedTuple):
    """Parameter-derived constants of a simulation, computed once outside the time loop."""

    dN: object  # (E, 2, 3) or None
    bodies: object  # RigidBody over inertia_nodes(model) or None
    vm: object  # VolumeMass (consistent inertia) or None
    dist_w: object  # distributed-load quadrature weights or None
    grav: jnp.ndarray  # (3,)


def derive(model: Model, params: Params) -> Derived:
    dN = assembly.beam_geometry(params, model.beam_nodes) if model.n_beams else None
    nodes, bodies = node_bodies(model, params)
    vm = volume_masses(params, model) if model.beam_inertia == "consistent" else None
    w = assembly.distributed_weights(model, params) if len(model.distributed_beams) else None
    grav = params.gravity if model.has_gravity else jnp.zeros(3)
    return Derived(dN, bodies if len(nodes) else None, vm, w, grav)


def load_amplitudes(model: Model, params: Params, t):
    """Applied load values at time ``t`` (LoadParams), time functions applied."""
    amp = {k: jnp.ones(getattr(params.loads, k).shape[0]) for k in ("dead", "follower", "distributed")}
    for (cat, kind, rows), p in zip(model.load_time_groups, params.load_time):
        vals = jax.vmap(lambda pp: timefunctions.evaluate(kind, pp, t))(p)
        amp[cat] = gather.put(amp[cat].shape[0], rows, vals, amp[cat])  # no scatter (a loop in the step)
    return LoadParams(*(getattr(params.loads, k) * amp[k][:, None] for k in ("dead", "follower", "distributed")))


# ----------------------------------------------------------------------------------------
# terms: kernels of the step ("step" mode) and of the initial accelerations ("accel")
# ----------------------------------------------------------------------------------------
class _Ctx(NamedTuple):
    mode: str  # "step" or "accel"
    kind: str  # integrator
    c: object  # integrators.Coefficients
    t: jnp.ndarray  # time at which equations hold


def _local(ctx: _Ctx, z, kd):
    """(configuration q (k, 6), Kinematics (k, ...)) of k nodes from local unknowns ``z``."""
    if ctx.mode == "step":
        x_ref, R_ref, hs = kd
        kin = jax.vmap(lambda q, xr, Rr, h: integrators.kinematics(ctx.kind, q, xr, Rr, h, ctx.c))(z, x_ref, R_ref, hs)
        return z, kin
    if ctx.mode in ("static", "lin_v", "lin_a"):  # about a state at rest (linearisation modes)
        x_ref, R_ref = kd[0], kd[1]
        zero = jnp.zeros_like(z[:, :3])
        if ctx.mode == "lin_v":  # unknowns are velocities
            return jnp.zeros_like(z), integrators.Kinematics(x_ref, R_ref, z[:, :3], z[:, 3:], zero, zero, z[:, 3:])
        if ctx.mode == "lin_a":  # unknowns are accelerations
            return jnp.zeros_like(z), integrators.Kinematics(x_ref, R_ref, zero, zero, z[:, :3], z[:, 3:], zero)
        R = R_ref + jax.vmap(rotation_delta_from_g)(z[:, 3:]) @ R_ref
        return z, integrators.Kinematics(x_ref + z[:, :3], R, zero, zero, zero, zero, zero)
    x0, R0, v0, w0 = kd
    return jnp.zeros_like(z), integrators.Kinematics(x0, R0, v0, w0, z[:, :3], z[:, 3:], w0)


def _kin_data(ctx: _Ctx, st: State, hist, conn):
    if ctx.mode in ("static", "lin_v", "lin_a"):
        return st.x[conn], st.R[conn]
    if ctx.mode == "step":
        return st.x[conn], st.R[conn], jax.tree_util.tree_map(lambda a: a[conn], hist)
    return st.x[conn], st.R[conn], hist.v[conn], hist.w[conn]


def _node_dyn_term(ctx, conn, fn, data, st, hist, with_aux=False, fused=True, jacobian=None):
    """Term over nodes ``conn`` whose kernel ``fn(q, kin, data)`` needs the kinematics;
    ``fn`` a module-level function with every traced input in ``data``, so that the kernel
    is traced once per program (:mod:`jfvbeam.traced`); ``fused``: the kernel's small
    products as :mod:`jfvbeam.small`'s multiply-adds.  ``jacobian(q, kin, rates, data)``
    (optional, module-level): the kernel's Jacobian in closed form from the kinematics'
    :class:`~jfvbeam.integrators.Rates`, used in the time step (else ``jax.jacfwd``)."""

    def kernel(z, d):
        return _dyn_kernel(ctx.mode, ctx.kind, fn, with_aux, fused, z, d, ctx.c, ctx.t)

    def closed_form(z, d):
        return _dyn_jacobian(ctx.kind, fn, jacobian, fused, z, d, ctx.c, ctx.t)

    use = jacobian is not None and ctx.mode == "step" and not with_aux
    return assembly.Term(assembly.node_dofs(conn), kernel, (data, _kin_data(ctx, st, hist, conn)),
                         closed_form if use else None)


@traced.once(static_argnames=("mode", "kind", "fn", "with_aux", "fused"))
def _dyn_kernel(mode, kind, fn, with_aux, fused, z, d, c, t):
    dd, kd = d
    with small.products(fused):
        q, kin = _local(_Ctx(mode, kind, c, t), z.reshape(-1, 6), kd)
        out = fn(q, kin, dd)
    out, aux = out if with_aux else (out, None)
    return out.reshape(-1), aux


@traced.once(static_argnames=("kind", "fn", "jacobian", "fused"))
def _dyn_jacobian(kind, fn, jacobian, fused, z, d, c, t):
    """``(J, r, None)`` of a step-mode node term with a closed-form ``jacobian``."""
    dd, kd = d
    with small.products(fused):
        q, kin = _local(_Ctx("step", kind, c, t), z.reshape(-1, 6), kd)
        rates = jax.vmap(lambda qq, hs: integrators.rates(kind, qq, hs, c))(q, kd[2])
        out, J = fn(q, kin, dd), jacobian(q, kin, rates, dd)
    return J, out.reshape(-1), None


def _joint_terms(ctx: _Ctx, model: Model, params: Params, st: State, hist):
    terms = []
    for (kind, nodes, ids), d, off in zip(model.joint_groups, params.joints, model.joint_multiplier_offsets()):
        nn, ne = kind.n_nodes, kind.n_equations
        n = len(ids)
        ref_nodes = nodes if nn == 2 else np.concatenate([nodes, nodes], 1)
        x_ref, R_ref = st.x[ref_nodes], st.R[ref_nodes]
        idx = np.concatenate([assembly.node_dofs(nodes), off + ne * np.arange(n)[:, None] + np.arange(ne)], 1)
        if ctx.mode in ("step", "static"):
            kernel, jacobian = joints.make_kernel(kind, ctx.t)
            terms.append(assembly.Term(idx, kernel, (x_ref, R_ref, d), jacobian))
        else:
            kernel, jacobian = _joint_accel_kernel(kind, ctx.t)
            terms.append(assembly.Term(idx, kernel, (x_ref, R_ref, d, hist.v[ref_nodes], hist.w[ref_nodes]),
                                       jacobian))
    return terms


def _joint_accel_kernel(kind, t0):
    """Joint rows at t0, linear in ``z = [accelerations, lambda]``: forces ``B^T lambda``
    and the acceleration-level constraint ``Phi'' = B a + Phi''|_(a=0)``.  Returns
    ``(kernel, jacobian)`` for an :class:`~jfvbeam.assembly.Term`: the Jacobian is
    ``[[0, B^T], [B, 0]]`` with ``B`` the constraint rows at the reference (where the
    rotation parameters' rate is the spatial one, ``G(0) = I``); only the velocity terms
    ``Phi''|_(a=0)`` come out of automatic differentiation: the rows' derivative along the
    motion ``x_ref + v s``, ``R_ref + s [w]x R_ref`` times ``(v, w)`` (the constant
    velocities' path keeps its angular velocity to first order), or, with a drive, the
    constraint's second derivative along that path and the drive's time."""

    def kernel(z, data):
        return _joint_accel_parts(kind, z, data, t0)[1], None

    def jacobian(z, data):
        J, r = _joint_accel_parts(kind, z, data, t0)
        return J, r, None

    return kernel, jacobian


@traced.once(static_argnames=("kind",))
def _joint_accel_parts(kind, z, data, t0):
    """``(J, r)`` of :func:`_joint_accel_kernel`."""
    nn = kind.n_nodes
    x_ref, R_ref, d, v, w = data
    acc, lam = z[: 6 * nn], z[6 * nn :]
    WR = small.mm(small.skew(w), R_ref)  # R' = [w]x R, per node
    if kind.drive:  # Phi(x, R, t): its second derivative along the motion, by forward mode
        B = joints.constraint_and_rows(kind, x_ref[0], R_ref[0], x_ref[1], R_ref[1], d, t0)[1]
        WWR = small.mm(small.skew(w), WR)

        def phi(s):
            # the motion at constant velocities to second order in s, x + v s and
            # R + s [w]x R + s^2/2 [w]x^2 R, as R(g = w s) R is (only the second
            # derivative at s = 0 is taken), without the rotation map's rational function
            x = x_ref + v * s
            R = R_ref + s * WR + (0.5 * s * s) * WWR
            return joints.constraint(kind, x[0], R[0], x[1], R[1], d, t0 + s)

        d1 = lambda s: jax.jvp(phi, (s,), (jnp.ones(()),))[1]  # noqa: E731
        phidd0 = jax.jvp(d1, (jnp.zeros(()),), (jnp.ones(()),))[1]
    else:  # Phi(x, R): Phi' = B(x, R) (v, w), so Phi''|_(a=0) = (dB/ds) (v, w), one jvp of the rows
        def rows(s):
            x = x_ref + v * s
            R = R_ref + s * WR
            return joints.constraint_and_rows(kind, x[0], R[0], x[1], R[1], d, t0)[1]

        B, dB = jax.jvp(rows, (jnp.zeros(()),), (jnp.ones(()),))
        phidd0 = dB @ jnp.concatenate([v, w], -1).reshape(-1)[: 6 * nn]
    r = jnp.concatenate([B.T @ lam, B @ acc + phidd0])
    k = r.shape[0]
    J = jnp.block([[jnp.zeros((6 * nn, 6 * nn)), B.T], [B, jnp.zeros((k - 6 * nn, k - 6 * nn))]])
    return J, r


def _local_error(q, q_pred, w):
    """Local error estimate of a step: the difference between the converged node increments
    ``q`` and the Taylor predictor's, relative to the increments, both in the 2-norm over
    the nodes, weighted by the unknowns' scaling ``w`` (positions divided by the model
    size, rotation parameters as they are).  Both are accurate to O(h^2), so the difference is the step's O(h^3) local error
    up to a constant (the predictor-corrector estimate of multistep codes).  The 2-norm,
    not the largest component: a few stiff dofs that no step resolves (their predictor
    error does not fall with h) would otherwise stop the run with ERROR_TOO_LARGE (on the
    windmill, 10 of 30 large-step runs with the largest component, 5 with the 2-norm)."""
    return jnp.sqrt(jnp.sum((w * (q - q_pred)) ** 2)) / jnp.maximum(jnp.sqrt(jnp.sum((w * q) ** 2)), 1e-14)


def _diverged(st: State, L):
    """A converged state that has blown up: non-finite, or strains no structure survives."""
    bad = ~jnp.all(jnp.isfinite(st.x)) | ~jnp.all(jnp.isfinite(st.R))
    if st.sec_eps.size:
        bad = bad | (jnp.max(jnp.abs(st.sec_eps)) > 10.0) | (jnp.max(jnp.abs(st.sec_kap)) * L > 1e3)
    return bad


def _absolute(kin, frame):
    """Kinematics -> absolute kinematics: as they are, or out of the rotating ``frame``."""
    return kin if frame is None else inertia.to_inertial(kin, frame)


def _each(n, *shared):
    """Values shared by a term's ``n`` elements, repeated along a leading axis (the kernel
    is vmapped over its data)."""
    return jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (n,) + jnp.shape(a)), shared)


def _first(kin):
    return jax.tree_util.tree_map(lambda a: a[0], kin)


def _body_inertia(q, kin, d):
    bodies, (grav, frame) = d
    return inertia.body_forces(_absolute(_first(kin), frame), bodies, grav)[None, :]


def _body_inertia_jacobian(q, kin, rates, d):
    bodies, (grav, frame) = d
    return inertia.body_forces_jacobian(_first(kin), _first(rates), bodies, grav)


def _consistent_inertia(q, kin, d):
    offset, vm, (grav, frame) = d
    return inertia.consistent_forces(_absolute(kin, frame), offset, vm, grav)


def _beam_aero(q, kin, d):
    beams, (wind, induced, frame) = d
    k = _absolute(kin, frame)
    return aero.beam_loads(k.x, k.R, k.v, k.w, beams, wind, induced)


def _body_aero(q, kin, d):
    bodies, (wind, induced, frame) = d
    k = _absolute(_first(kin), frame)
    return aero.body_loads(k.x, k.R, k.v, k.w, bodies, wind, induced)[None, :]


def _viscoelastic(q, kin, d):
    bd, damping = d
    return beam3.viscoelastic_residual(q, jnp.concatenate([kin.v, kin.g_dot], -1), bd, damping)


def _elastic(q, kin, d):
    return beam3.residual(q, d)


def inertia_terms(ctx, model: Model, params: Params, st: State, hist, nodes, bodies, vm, grav):
    """Inertia (and gravity) terms of rigid bodies on ``nodes`` and of consistent beam
    inertia; in a rotating frame (``params.frame``) the kinematics are made absolute."""
    terms = []
    if len(nodes):
        terms.append(_node_dyn_term(ctx, nodes[:, None], _body_inertia, (bodies, _each(len(nodes), grav, params.frame)),
                                    st, hist, jacobian=_body_inertia_jacobian if params.frame is None else None))
    if model.beam_inertia == "consistent":
        terms.append(_node_dyn_term(ctx, model.beam_nodes, _consistent_inertia,
                                    (params.beams.offset, vm, _each(model.n_beams, grav, params.frame)), st, hist,
                                    fused=False))
    return terms


def wind_at(model: Model, params: Params, t):
    """Free-stream velocity (3,) m/s at time ``t``."""
    a = params.aero
    return a.wind * timefunctions.evaluate(model.wind_time_kind, a.wind_time, t)


def aero_terms(ctx, model: Model, params: Params, st: State, hist):
    """Strip-theory loads of the aerodynamic beams and bodies at the step's kinematics
    (absolute kinematics in a rotating frame); empty when the model has none."""
    if not model.has_aero:
        return []
    wind = wind_at(model, params, ctx.t)
    induced, frame = params.aero.induced, params.frame
    terms = []
    if len(model.aero_beams):
        conn = model.beam_nodes[model.aero_beams]
        terms.append(_node_dyn_term(ctx, conn, _beam_aero, (params.aero.beams, _each(len(conn), wind, induced, frame)),
                                    st, hist))
    if len(model.aero_nodes):
        terms.append(_node_dyn_term(ctx, model.aero_nodes[:, None], _body_aero,
                                    (params.aero.bodies, _each(len(model.aero_nodes), wind, induced, frame)), st,
                                    hist))
    return terms


def static_terms(model: Model, params: Params, st: State, with_joints=True, with_gravity=True):
    """Joint and gravity terms of a static analysis (no inertia: zero accelerations)."""
    ctx = _Ctx("static", "ms", None, jnp.zeros(()))
    terms = []
    if with_gravity and (model.has_gravity or params.frame is not None) and model.has_inertia:
        grav = params.gravity if model.has_gravity else jnp.zeros(3)
        nodes, bodies = node_bodies(model, params)
        vm = volume_masses(params, model) if model.beam_inertia == "consistent" else None
        terms += inertia_terms(ctx, model, params, st, None, nodes, bodies, vm, grav)
    if with_gravity:  # "with_gravity" means "with the applied loads": aerodynamics too
        terms += aero_terms(ctx, model, params, st, None)
    if with_joints:
        terms += _joint_terms(ctx, model, params, st, None)
    return terms


def _terms(ctx: _Ctx, model: Model, params: Params, st: State, hist, lp: LoadParams, dv: Derived):
    terms = []
    grav = dv.grav
    if model.n_beams:
        bd = assembly.beam_data(model, params, st, dN=dv.dN)
        if model.has_damping:
            terms.append(_node_dyn_term(ctx, model.beam_nodes, _viscoelastic, (bd, params.beams.damping), st, hist,
                                        True))
        else:
            if ctx.mode == "step":
                terms.append(assembly.beam_term(model, params, st, data=bd))
            else:  # configuration fixed: elastic forces do not depend on the accelerations
                terms.append(_node_dyn_term(ctx, model.beam_nodes, _elastic, bd, st, hist, True))
    terms += inertia_terms(ctx, model, params, st, hist, inertia_nodes(model), dv.bodies, dv.vm, grav)
    terms += aero_terms(ctx, model, params, st, hist)
    if ctx.mode == "step":
        terms += assembly.load_terms(model, params, st, lp, weights=dv.dist_w)
    else:
        for t in assembly.load_terms(model, params, st, lp, weights=dv.dist_w):  # at the initial configuration
            terms.append(assembly.Term(t.idx, lambda z, d, ker=t.kernel: ker(jnp.zeros_like(z), d), t.data))
    terms += _joint_terms(ctx, model, params, st, hist)
    return terms


# ----------------------------------------------------------------------------------------
# the time loop
# ----------------------------------------------------------------------------------------
class _Carry(NamedTuple):
    st: State
    hist: integrators.History
    z: jnp.ndarray  # last converged unknowns (multipliers in the tail)
    t: jnp.ndarray
    h_prev: jnp.ndarray
    first: jnp.ndarray
    status: jnp.ndarray
    iters: jnp.ndarray
    steps: jnp.ndarray
    cuts: jnp.ndarray
    resnorm: jnp.ndarray
    theta: jnp.ndarray  # outputs of the last converged step
    theta_local: jnp.ndarray
    reactions: jnp.ndarray
    violation: jnp.ndarray
    h_next: jnp.ndarray  # step to try next (error control: kept across output steps)
    jacobians: jnp.ndarray  # Newton Jacobians evaluated so far
    jac: tuple | None = None  # (factors, age, valid, coefficients): the Newton factorisation
    # carried from step to step (``NewtonOptions.keep_across_steps``), else None


class Outputs(NamedTuple):
    t: jnp.ndarray
    x: jnp.ndarray
    R: jnp.ndarray
    v: jnp.ndarray
    w: jnp.ndarray
    theta: jnp.ndarray  # (E, 2, 6) global
    theta_local: jnp.ndarray
    reactions: jnp.ndarray  # (n_joints, 6) on node a, global
    kinetic: jnp.ndarray
    strain: jnp.ndarray
    potential: jnp.ndarray
    violation: jnp.ndarray
    iterations: jnp.ndarray


def _energy(model, params, st, kin_all, sec_psi, dv: Derived):
    nodes, bodies = inertia_nodes(model), dv.bodies
    grav = dv.grav if model.has_gravity else None
    ke = jnp.zeros(())
    pe = jnp.zeros(())
    take = lambda idx: jax.tree_util.tree_map(lambda a: a[idx], kin_all)
    if len(nodes):
        kn = take(nodes)
        ke = ke + jnp.sum(jax.vmap(inertia.body_kinetic_energy)(kn, bodies))
        if grav is not None:
            cm = bodies.mass[:, None] * kn.x + jnp.einsum("nij,nj->ni", kn.R, bodies.S)
            pe = pe - jnp.sum(cm @ grav)
    if model.beam_inertia == "consistent":
        vm = dv.vm
        kb = take(model.beam_nodes)
        ke = ke + jnp.sum(jax.vmap(inertia.consistent_kinetic_energy)(kb, params.beams.offset, vm))
        if grav is not None:
            def pot(kin, off, v):
                p = jnp.einsum("vqk,ki->vqi", jnp.asarray(loads.QUAD_N), kin.x + jnp.einsum("kij,kj->ki", kin.R, off))
                cg = jnp.einsum("vij,vqj->vqi", kin.R, v.c_node)
                return -jnp.sum(v.w_mass[..., None] * (p + cg) @ grav)
            pe = pe + jnp.sum(jax.vmap(pot)(kb, params.beams.offset, vm))
    se = jnp.zeros(())
    if model.n_beams:
        c = model.beam_nodes
        ds = jax.vmap(beam3.ds_dxi)(params.nodes.position[c], params.nodes.orientation[c], params.beams.offset)
        se = jnp.sum(jax.vmap(beam3.strain_energy)(sec_psi, params.beams.stiffness, ds))
    return ke, se, pe


def _build_run(model: Model, kind: str, opts: NewtonOptions, save_every: int, n_out: int, n_steps: int, max_cuts: int,
               progress: bool, differentiable: bool = False, checkpoint: bool = True, error_control: bool = False):
    """The jitted time loop.  ``differentiable``: fixed steps (no step cuts, whose
    ``while_loop`` reverse mode cannot cross) and each output interval rematerialised in
    the backward pass (``jax.checkpoint``), so reverse-mode memory grows with the number of
    outputs, not of steps.  Each step's Newton solve is differentiated by the implicit
    function theorem in both cases.  ``error_control``: reject steps whose local error
    estimate (:func:`_local_error`) exceeds the traced ``tol`` of ``run`` (off: no code)."""
    free = model.free_dofs
    N, nm = model.n_nodes, model.n_multipliers
    nz = model.n_unknowns
    L = model.length_scale
    njoints = sum(len(ids) for _, _, ids in model.joint_groups)

    def equations(bundle, st, hist, c, t):
        params, dv = bundle
        ctx = _Ctx("step", kind, c, t)
        lp = load_amplitudes(model, params, t)
        terms = _terms(ctx, model, params, st, hist, lp, dv)
        dead = assembly.dead_load_vector(model, lp, nz)
        return terms, dead

    plan = _plan(model, opts)

    nj = len(model.joint_groups)

    def report(auxs, outs):
        """Section report, joint reactions and violation, from the evaluation of the terms
        (the beams' first, the joints' last)."""
        reac, viol = [], [jnp.zeros(())]
        for (jk, _, _), out in zip(model.joint_groups, outs[len(outs) - nj:] if nj else []):
            reac.append(out[:, :6])
            viol.append(jnp.max(jnp.abs(out[:, 6 * jk.n_nodes:])))
        reac = jnp.concatenate(reac, 0) if reac else jnp.zeros((0, 6))
        return auxs[0] if model.n_beams else None, reac, jnp.max(jnp.stack(viol))

    def rj_of(terms, dead, with_report=False):
        def rj(z):
            r, J, auxs, outs = assembly.residual_and_jacobian(terms, z, plan, STEP_BATCHED_MIN_ELEMENTS, with_outs=True)
            return (r + dead, J, report(auxs, outs)) if with_report else (r + dead, J)

        def r_only(z):
            r, auxs, outs = assembly.residual(terms, z, STEP_BATCHED_MIN_ELEMENTS, with_outs=True)
            return (r + dead, report(auxs, outs)) if with_report else r + dead

        return rj, r_only

    def configuration(st, hist, c, z):
        q = z[: 6 * N].reshape(N, 6)
        return q, jax.vmap(lambda qq, xr, Rr, h: integrators.kinematics(kind, qq, xr, Rr, h, c))(q, st.x, st.R, hist)

    def post(params, st, hist, c, t, z):
        """Kinematics, section report, joint reactions and violation of converged ``z``
        (the differentiable loop's: the report of Newton's last evaluation carries no
        derivatives)."""
        terms, _ = equations(params, st, hist, c, t)
        beams = terms[:1] if model.n_beams else []
        _, auxs = assembly.residual(beams, z, STEP_BATCHED_MIN_ELEMENTS) if beams else (None, [None])
        outs = [jax.vmap(tm.kernel)(z[tm.idx], tm.data)[0] for tm in (terms[len(terms) - nj:] if nj else [])]
        return (*configuration(st, hist, c, z), *report(auxs, outs))

    def _residual(theta, z):
        terms, dead = equations(*theta)
        return assembly.residual(terms, z)[0] + dead

    def _jacobian(theta, z):
        terms, dead = equations(*theta)
        return rj_of(terms, dead)[0](z)[1]

    def _solve(theta, z0_start):
        bundle, st, _, _, t = theta
        z0, start = z0_start
        rj, r_only = rj_of(*equations(*theta), with_report=not differentiable)
        F = jnp.maximum(force_scale_dyn(bundle, t), 1e-12)
        wr, wq = dof_weights(N, F, L, nm)
        wm = jnp.concatenate([wq[:6 * N], jnp.full(nm, 1.0 / F)])  # multipliers (N, N m) in the reused-factor error
        frames = st.R if start is not None and ROTATE_KEPT_FACTORS else None
        res = newton(rj, z0, free, wr, wq, opts, r_only, plan, start, wm, frames, report=not differentiable)
        return res.q, (res.status, res.iterations, res.residual_norm, res.factorization, res.jacobians, res.report)

    solve_step = implicit_root(_residual, _jacobian, _solve, free, plan)
    error_weights = np.tile(np.r_[np.full(3, 1.0 / L), np.ones(3)], N)  # Newton's unknown scaling (x / L, g)

    def step(params, carry: _Carry, h, rho, t_stop, tol):
        """Advance by at most ``h`` (cut on failure) until ``t_stop``."""
        if differentiable:  # a call past t_stop (a short last interval) takes a dummy full
            # step, discarded below: a zero step would divide by zero, and its NaN would
            # reach the gradients through the selection
            active = t_stop - carry.t > 1e-6 * h
            t_stop = jnp.where(active, t_stop, carry.t + h)

        def cond(s):
            cr, h_try = s
            return (t_stop - cr.t > 1e-6 * h) & (cr.status == Status.SUCCESS)

        def body(s):
            cr, h_try = s
            remaining = t_stop - cr.t
            last = h_try >= remaining * (1.0 - 1e-6)  # absorb round-off remainders into this step
            hh = jnp.where(last, remaining, h_try)
            c = integrators.coefficients(kind, rho, hh, cr.h_prev, cr.first)
            t_new = jnp.where(last, t_stop, cr.t + hh)
            # predictor: Taylor expansion of the motion, multipliers from the last step
            hs = cr.hist
            z0 = jnp.concatenate([jnp.concatenate([hh * hs.v + 0.5 * hh * hh * hs.a,
                                                   hh * hs.w + 0.5 * hh * hh * hs.wd], -1).reshape(-1),
                                  cr.z[6 * N:]])
            z0 = gather.put(nz, free, z0[free])
            start, cv = None, None
            if cr.jac is not None:  # the last step's factors serve while the coefficients match
                fac, age, valid, c_old = cr.jac
                cv = _coefficient_vector(c)
                start = (fac, age, valid & jnp.all(jnp.abs(cv - c_old) <= 1e-6 * jnp.abs(cv)))
            zq, (r_status, r_iters, r_norm, fac_new, n_jac, rep) = solve_step((params, cr.st, cr.hist, c, t_new),
                                                                       jax.lax.stop_gradient((z0, start)))
            res = NewtonResult(zq, r_iters, r_status, r_norm, jnp.zeros(()))
            ok = res.status == Status.SUCCESS
            if error_control:
                err = _local_error(res.q[: 6 * N], z0[: 6 * N], error_weights)
                accurate = err <= tol
                res = res._replace(status=jnp.where(ok & ~accurate, Status.ERROR_TOO_LARGE, res.status))
                ok = ok & accurate
            if differentiable:
                q, kin, sec, reac, viol = post(params, cr.st, cr.hist, c, t_new, res.q)
            else:  # Newton's last evaluation was at res.q
                (q, kin), (sec, reac, viol) = configuration(cr.st, cr.hist, c, res.q), rep
            new_st = State(
                x=kin.x,  # the configuration the converged iteration's kernels saw
                R=kin.R,
                sec_R=sec.R if sec is not None else cr.st.sec_R,
                sec_eps=sec.psi[..., :3] if sec is not None else cr.st.sec_eps,
                sec_kap=sec.psi[..., 3:] if sec is not None else cr.st.sec_kap,
                loads=cr.st.loads,
            )
            new_hist = integrators.advance_history(kind, q, cr.hist, kin, c)
            new = _Carry(new_st, new_hist, res.q, t_new, hh, jnp.bool_(False), cr.status,
                         cr.iters + res.iterations, cr.steps + 1, cr.cuts, res.residual_norm,
                         sec.theta if sec is not None else cr.theta,
                         sec.theta_local if sec is not None else cr.theta_local, reac, viol, cr.h_next,
                         cr.jacobians + n_jac, None if cr.jac is None else (*fac_new, cv))
            failed = cr._replace(iters=cr.iters + res.iterations, cuts=cr.cuts + 1, resnorm=res.residual_norm,
                                 jacobians=cr.jacobians + n_jac)
            if cr.jac is not None:  # the retry starts from fresh factors
                failed = failed._replace(jac=(*cr.jac[:2], jnp.bool_(False), cr.jac[3]))
            if SELECT_BY_COND:
                cr2 = jax.lax.cond(ok, lambda: new, lambda: failed)
            else:
                cr2 = jax.tree_util.tree_map(lambda a, b: jnp.where(ok, a, b), new, failed)
            grow = 2.0 * h_try
            if error_control:  # the estimate scales with h^3: double only when 8 err fits
                grow = jnp.where(8.0 * err <= tol, grow, h_try)
            h_next = jnp.where(ok, jnp.minimum(grow, h), 0.5 * h_try)
            if error_control:  # the next output interval starts from the size that worked
                cr2 = cr2._replace(h_next=jnp.where(ok, h_next, cr2.h_next))
            give_up = (~ok) & (h_next < h * 0.5**max_cuts)
            cr2 = cr2._replace(status=jnp.where(give_up, res.status, cr2.status).astype(jnp.int32))
            cr2 = cr2._replace(status=jnp.where(ok & _diverged(new_st, L), Status.DIVERGED,
                                                cr2.status).astype(jnp.int32))
            return cr2, h_next

        if differentiable:  # one attempt; a failure stops the run with its status
            new, _ = body((carry, h))
            return jax.tree_util.tree_map(lambda a, b: jnp.where(active, a, b), new, carry)
        carry, _ = jax.lax.while_loop(cond, body, (carry, carry.h_next if error_control else h))
        return carry

    def force_scale_dyn(bundle, t):
        params, dv = bundle
        lp = load_amplitudes(model, params, t)
        parts = [jnp.zeros(())]
        for a in lp:
            if a.shape[0]:
                parts += [jnp.max(jnp.abs(a[:, :3])), jnp.max(jnp.abs(a[:, 3:])) / L]
        if model.has_inertia:
            # inertia forces of a unit-g acceleration as a floor
            tot = jnp.sum(dv.bodies.mass) if dv.bodies is not None else 0.0
            if dv.vm is not None:
                tot = tot + jnp.sum(dv.vm.w_mass)
            parts.append(9.81 * tot)
        return jnp.max(jnp.stack(parts))

    def record(bundle, carry: _Carry, its):
        params, dv = bundle
        st, hist = carry.st, carry.hist
        kin = integrators.Kinematics(st.x, st.R, hist.v, hist.w, hist.a, hist.wd, hist.w)
        psi = jnp.concatenate([st.sec_eps, st.sec_kap], -1)
        ke, se, pe = _energy(model, params, st, kin, psi, dv)
        return Outputs(carry.t, st.x, st.R, hist.v, hist.w, carry.theta, carry.theta_local, carry.reactions,
                       ke, se, pe, carry.violation, its)

    def run(params, carry0: _Carry, h, rho, k0=0, tol=jnp.inf, steps=n_steps):
        """``k0``: index of the step ``carry0`` ends (a restart); step ``j``'s target time is
        always ``j h``, so a restarted run repeats the uninterrupted one bit for bit.
        ``steps`` (traced, at most ``n_steps``): steps to take; output intervals past them
        record the final state again (the caller drops them), so one program serves
        every run length up to ``n_out`` outputs."""
        params = (params, derive(model, params))

        def chunk(carry, k):
            it0 = carry.iters
            t_stop = (k0 + jnp.minimum((k + 1) * save_every, steps)) * h  # the last chunk may be short

            def one(i, cr):
                return step(params, cr, h, rho, jnp.minimum((k0 + k * save_every + i + 1) * h, t_stop), tol)

            carry = jax.lax.fori_loop(0, save_every, one, carry)
            if progress and not differentiable:
                jax.debug.callback(_progress, k + 1, (steps + save_every - 1) // save_every, carry.t, carry.status)
            return carry, record(params, carry, carry.iters - it0)

        carry, outs = jax.lax.scan(jax.checkpoint(chunk) if differentiable and checkpoint else chunk, carry0, jnp.arange(n_out))
        first = record(params, carry0, jnp.int32(0))
        outs = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a[None], b]), first, outs)
        return carry, outs

    return run


# (output intervals before the loop's call, the run's output intervals): set by _run_loop
# for each call, so that the progress bar of a run in segments spans the whole run
_progress_span = [0, None]


def _progress(k, n, t, status):
    import sys

    k, n = int(k), int(n)
    if k > n:  # output intervals of the bucket past the call's end
        return
    if _progress_span[1] is not None:
        k, n = k + _progress_span[0], _progress_span[1]
    if k == n or k % max(1, n // 50) == 0:
        bar = "#" * int(40 * k / n)
        sys.stderr.write(f"\r[{bar:<40}] {100 * k / n:5.1f}%  t = {float(t):.4g} s")
        if k == n or int(status):
            sys.stderr.write("\n")
        sys.stderr.flush()


# ----------------------------------------------------------------------------------------
# initial conditions
# ----------------------------------------------------------------------------------------
def _massless_rows(model: Model, params: Params, st: State, J, rhs):
    """Replace the (empty) acceleration equations of massless node dofs by the time
    derivative of their equilibrium, ``C_b q'' = -K_b q'`` (damped: viscoelastic rows),
    or ``K_b q'' = 0`` (undamped), with the Jacobians ``K``, ``C`` at ``t = 0``.  Without
    this the least-squares start gives them zero acceleration, and generalised-alpha's
    algorithmic-acceleration history starts inconsistent (a start-up transient).
    Terms quadratic in the velocities (``dK/dt q'``) and multiplier rates are neglected."""
    from .modal import linearize

    n6 = 6 * model.n_nodes
    M, C, K = linearize(model, params, st)
    qd = jnp.concatenate([params.nodes.velocity, params.nodes.angular_velocity], -1).reshape(-1)
    rowmax = lambda A: jnp.max(jnp.abs(A[:n6, :n6]), axis=1)
    mM, mC = rowmax(M), rowmax(C)
    massless = mM <= 1e-12 * jnp.max(mM)
    damped = mC > 1e-12 * jnp.maximum(jnp.max(mC), 1e-300)
    alt = jnp.where(damped[:, None], C[:n6], K[:n6])  # rows over all unknowns
    alt_rhs = jnp.where(damped, -K[:n6, :n6] @ qd, 0.0)
    # in the residual's sign convention (J = -M on the inertial rows): -alt y = -alt_rhs
    J = jnp.concatenate([jnp.where(massless[:, None], -alt, J[:n6]), J[n6:]])
    rhs = jnp.concatenate([jnp.where(massless, -alt_rhs, rhs[:n6]), rhs[n6:]])
    return J, rhs


def _start_plan(model: Model, kind: str, linear_solver: str = "auto"):
    """The banded plan of the consistent start (:func:`_banded_start`), or ``None``: the
    dense least squares (generalised-alpha's massless rows; ``linear_solver`` "dense", or
    "auto" below :data:`START_BANDED_MIN` free unknowns).  ``linear_solver`` is the run's
    ``NewtonOptions.linear_solver``: "banded" takes the LU at every size (its dense
    fallback stays)."""
    if kind == "galpha" or linear_solver == "dense":
        return None
    if linear_solver == "auto" and len(model.free_dofs) < START_BANDED_MIN:
        return None
    return banded.choose(model, linear_solver)


def _banded_solution(terms, r0, J, dead, free, nz, plan):
    """``(sol, ok)``: the consistent start's free unknowns by the banded LU of its (affine)
    equations (residual ``r0`` (nz,) at zero, bands ``J``), and whether that LU is sound:
    finite, no diagonal block inverse and no border pivot ratio beyond
    :data:`START_SINGULAR` (after equilibration), and the equations' residual at ``sol``
    within :data:`START_RESIDUAL` of their terms."""
    r0 = r0[free]
    f = banded.factor(J)
    sol = banded.solve_free(plan, f, -r0)
    r1 = (assembly.residual(terms, gather.put(nz, free, sol), batched_from=1)[0] + dead)[free]
    scale = jnp.maximum(jnp.max(jnp.abs(r0)), jnp.max(jnp.abs(r1 - r0)))
    inner = f.inner if isinstance(f, banded.BorderedLU) else f
    ok = (jnp.all(jnp.isfinite(sol)) & (jnp.max(jnp.abs(inner.inv)) < START_SINGULAR)
          & (jnp.max(jnp.abs(r1)) <= START_RESIDUAL * jnp.maximum(scale, 1e-300)))
    if isinstance(f, banded.BorderedLU):
        u = jnp.abs(jnp.diagonal(f.schur[0]))
        ok = ok & (jnp.min(u) * START_SINGULAR > jnp.max(u))
    return sol, ok


def _banded_start(terms, r0, J, dead, free, nz, plan, dense_start):
    """The consistent start of a large model: :func:`_banded_solution`, ``O(n)`` like a
    time step instead of the dense least squares' ``O(n^3)`` (P5 with 256 elements: 20 s
    per call).  Where that LU is not sound (a dof without mass or constraint, redundant
    constraints), the dense minimum-norm least squares (``dense_start``) instead, up to
    :data:`START_DENSE_MAX` free unknowns; beyond, a non-finite start (the run stops at
    its first step)."""
    sol, ok = _banded_solution(terms, r0, J, dead, free, nz, plan)
    if len(free) > START_DENSE_MAX:  # no dense fallback: its matrix alone would take > 0.3 GB
        return jnp.where(ok, sol, jnp.nan)
    return jax.lax.cond(ok, lambda: sol, dense_start)


def _initial(model: Model, kind: str, params: Params, st: State, linear_solver: str = "auto"):
    """Consistent initial accelerations and multipliers: least squares over free dofs, or
    on large models a banded LU (:func:`_banded_start`; ``linear_solver`` as in
    :func:`_start_plan`)."""
    N, nz = model.n_nodes, model.n_unknowns
    v0 = params.nodes.velocity
    w0 = params.nodes.angular_velocity
    zero_hist = integrators.initial_history(v0, w0, jnp.zeros_like(v0), jnp.zeros_like(v0))
    c = integrators.coefficients(kind, 0.5, 1.0, 1.0, True)
    ctx = _Ctx("accel", kind, c, jnp.zeros(()))
    lp = load_amplitudes(model, params, jnp.zeros(()))
    terms = _terms(ctx, model, params, st, zero_hist, lp, derive(model, params))
    dead = assembly.dead_load_vector(model, lp, nz)
    free = model.free_dofs

    plan = _start_plan(model, kind, linear_solver)
    outs, blocks, auxs = assembly.element_jacobians(terms, jnp.zeros(nz))
    r = assembly._sum_terms(terms, outs, nz) + dead

    def dense_start():
        J = assembly.assemble(nz, blocks)
        rhs = -r
        if kind == "galpha":  # its algorithmic accelerations need those of massless dofs too
            J, rhs = _massless_rows(model, params, st, J, rhs)
        A = J[jnp.ix_(free, free)]
        dr, dc = equilibrate(A)
        return least_squares(A * dr[:, None] * dc[None, :], dr * rhs[free]) * dc

    sol = dense_start() if plan is None else _banded_start(terms, r, assembly.assemble(nz, blocks, plan), dead, free,
                                                                nz, plan, dense_start)
    y = gather.put(nz, free, sol)
    acc = y[: 6 * N].reshape(N, 6)
    hist = integrators.initial_history(v0, w0, acc[:, :3], acc[:, 3:])
    z = jnp.concatenate([jnp.zeros(6 * N), y[6 * N:]])
    # outputs at t = 0: section forces (the beams' first term does not depend on the
    # accelerations: its aux at zero), joint reactions (B^T lambda) and violation
    E = model.n_beams
    sec = auxs[0] if E else None
    theta = sec.theta if E else jnp.zeros((0, 2, 6))
    theta_local = sec.theta_local if E else jnp.zeros((0, 2, 6))
    reac, viol = [jnp.zeros((0, 6))], [jnp.zeros(())]
    nj = len(model.joint_groups)
    if nj:
        sterms = _joint_terms(_Ctx("static", kind, None, jnp.zeros(())), model, params, st, None)
        for (jk, _, _), tm, blk, sm in zip(model.joint_groups, terms[len(terms) - nj:], blocks[len(terms) - nj:],
                                           sterms):
            k = tm.idx.shape[1]  # the rows are linear in y: the reactions B^T lambda from the Jacobian
            assert blk.pos is None  # in the (E, k, k) layout
            reac.append(jnp.einsum("eij,ej->ei", blk.values.reshape(-1, k, k)[:, :6], y[tm.idx]))
            phi, _ = jax.vmap(sm.kernel)(z[sm.idx], sm.data)
            viol.append(jnp.max(jnp.abs(phi[:, 6 * jk.n_nodes:])))
    return st, hist, z, (theta, theta_local, jnp.concatenate(reac, 0), jnp.max(jnp.stack(viol)))


# ----------------------------------------------------------------------------------------
# public entry point
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Simulation:
    """Time histories of a dynamic analysis (numpy arrays, first axis = output time).

    ``position`` (T, N, 3), ``rotation`` (T, N, 3, 3), ``velocity``, ``angular_velocity``
    (global frame); ``section_force`` / ``section_moment`` (T, E, 2, 3) global and
    ``section_force_local`` / ``section_moment_local`` in the section frames;
    ``reactions`` (T, n_joints, 6): force and moment each joint exerts on its node a;
    ``kinetic_energy``, ``strain_energy``, ``potential_energy`` (J); ``violation``: largest
    constraint residual; ``iterations``: Newton iterations per output interval;
    ``jacobians``: Newton Jacobians evaluated and factorised in the whole run (fewer than the
    steps when the factorisation is kept across steps).
    """

    model: Model
    time: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    section_force: np.ndarray
    section_moment: np.ndarray
    section_force_local: np.ndarray
    section_moment_local: np.ndarray
    reactions: np.ndarray
    kinetic_energy: np.ndarray
    strain_energy: np.ndarray
    potential_energy: np.ndarray
    violation: np.ndarray
    iterations: np.ndarray
    status: Status
    steps: int
    cuts: int
    joint_ids: tuple
    jacobians: int = 0
    restart: Restart | None = None  # the final integration state, to continue the run

    def node(self, node_id):
        """(position (T, 3), rotation (T, 3, 3)) history of one node."""
        i = self.model.node(node_id)
        return self.position[:, i], self.rotation[:, i]

    def reaction(self, joint_id):
        """(T, 6) force and moment the joint exerts on its node a (global frame)."""
        try:
            return self.reactions[:, self.joint_ids.index(joint_id)]
        except ValueError:
            raise KeyError(f"unknown joint {joint_id!r}") from None

    def node_euler123(self, node_id):
        """(T, 3) Euler 1-2-3 angles (rad) of a node frame, MBDyn's output convention."""
        from ..results import _euler

        return np.asarray(_euler(self.rotation[:, self.model.node(node_id)]))

    def node_rotation_vector(self, node_id):
        """(T, 3) rotation vector of the node's rotation from its initial frame (angle <= pi)."""
        from ..results import _rotvec

        R = self.rotation[:, self.model.node(node_id)]
        return np.asarray(_rotvec(np.einsum("tij,kj->tik", R, R[0])))

    @property
    def total_energy(self):
        return self.kinetic_energy + self.strain_energy + self.potential_energy

    def to_xarray(self, params=None):
        """xarray Dataset with MBDyn-style names (see :mod:`jfvbeam.export`)."""
        from ..export import to_xarray

        return to_xarray(self, params=params)

    def to_netcdf(self, path, params=None):
        from ..export import to_netcdf

        return to_netcdf(self, path, params=params)

    def to_csv(self, folder):
        from ..export import to_csv

        return to_csv(self, folder)

    def to_vtk(self, folder, every=1):
        """ParaView time series (.pvd + one .vtu per output) of the beam lines and triads."""
        from ..export import to_vtk

        return to_vtk(self, folder, every=every)


def _check_run(integrator, dt, rho_inf, t_end, save_every):
    """Validate run settings; returns (number of steps, number of outputs after t = 0)."""
    if integrator not in integrators.KINDS:
        raise ValueError(f"integrator must be one of {integrators.KINDS}, got {integrator!r}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"time step dt must be > 0, got {dt}")
    if not (np.isfinite(rho_inf) and 0.0 <= rho_inf <= 1.0):
        raise ValueError(f"rho_inf must be in [0, 1], got {rho_inf}")
    if not (np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end must be > 0, got {t_end}")
    if int(save_every) < 1:
        raise ValueError(f"save_every must be >= 1, got {save_every}")
    n_steps = int(round(t_end / dt))
    if abs(n_steps * dt - t_end) > 1e-9 * t_end:
        raise ValueError(f"t_end = {t_end} is not a whole number of steps dt = {dt}")
    return n_steps, -(-n_steps // int(save_every))


def _coefficient_vector(c: integrators.Coefficients):
    return jnp.stack([jnp.asarray(x, jnp.float64) for x in c])


def kept_factorization(model: Model, opts: NewtonOptions) -> str:
    """Which Newton factorisation the time loop carries from step to step: "" (none: full
    Newton, or ``keep_across_steps`` off), "dense" or "banded"."""
    if not (opts.keep_across_steps and opts.jacobian_reuse > 1):
        return ""
    return "dense" if _plan(model, opts) is None else "banded"


def _plan(model: Model, opts: NewtonOptions):
    """The time loop's linear solver: :func:`jfvbeam.banded.choose`, with the threshold of
    reused factors under modified Newton."""
    return banded.choose(model, opts.linear_solver, reused=opts.jacobian_reuse > 1)


def _jac_start(model: Model, kept: str):
    """The carried factorisation before the first step: placeholder factors, not valid."""
    if not kept:
        return None
    plan = banded.choose(model, kept)
    n_coef = len(integrators.Coefficients._fields)
    frames = jnp.broadcast_to(jnp.eye(3), (model.n_nodes, 3, 3)) if ROTATE_KEPT_FACTORS else None
    return placeholder_factorization(len(model.free_dofs), plan, frames), jnp.int32(0), jnp.bool_(False), \
        jnp.zeros(n_coef)


def _first_carry(model, st, hist, z, out0, h, kept):
    return _Carry(st, hist, z, jnp.zeros(()), h, jnp.bool_(True), jnp.int32(0), jnp.int32(0),
                  jnp.int32(0), jnp.int32(0), jnp.zeros(()), *out0, h, jnp.int32(0), _jac_start(model, kept))


def _initial_carry(model, integrator, params, st0, h, kept="", linear_solver="auto"):
    return _first_carry(model, *_initial(model, integrator, params, st0, linear_solver), h, kept)


def _carry_shape(model, integrator, params, st0, h, kept=""):
    """The shapes and dtypes of :func:`_initial_carry`'s result (``jax.ShapeDtypeStruct``
    leaves), without tracing the consistent start: zeros in place of its solution."""

    def placeholder(params, st0, h):
        v0 = params.nodes.velocity
        hist = integrators.initial_history(v0, params.nodes.angular_velocity, jnp.zeros_like(v0), jnp.zeros_like(v0))
        E, n_joints = model.n_beams, sum(len(ids) for _, _, ids in model.joint_groups)
        out0 = (jnp.zeros((E, 2, 6)), jnp.zeros((E, 2, 6)), jnp.zeros((n_joints, 6)), jnp.zeros(()))
        return _first_carry(model, st0, hist, jnp.zeros(model.n_unknowns), out0, h, kept)

    return jax.eval_shape(placeholder, params, st0, h)


@dataclass(frozen=True)
class Restart:
    """Everything a time integration carries from step to step (configuration, kinematic
    history, multipliers, last step size, outputs), at the end of a run: pass it as
    ``simulate(..., restart=r)`` to continue, bit for bit the same as an uninterrupted run
    with the same settings.  ``step``: index of the last completed step (time
    ``step * dt`` s).  :meth:`save` / :meth:`load` write and read a ``.npz`` file."""

    carry: _Carry
    step: int
    dt: float
    integrator: str
    rho_inf: float
    factorization: str = ""  # the carried Newton factorisation (:func:`kept_factorization`)

    @property
    def time(self):
        return float(self.carry.t)

    def save(self, path):
        leaves = jax.tree_util.tree_flatten_with_path(self.carry)[0]
        arrays = {f"carry{jax.tree_util.keystr(k)}": np.asarray(v) for k, v in leaves}
        np.savez(path, **arrays, _step=self.step, _dt=self.dt, _integrator=self.integrator, _rho_inf=self.rho_inf,
                 _factorization=self.factorization)

    @classmethod
    def load(cls, path, model: Model, params: Params):
        """Read a saved restart of ``model`` (``params`` only give the array shapes)."""
        with np.load(path) as f:
            data = dict(f)
        integ = str(data.pop("_integrator"))
        kept = str(data.pop("_factorization", ""))
        template = jax.eval_shape(lambda p: _initial_carry(model, integ, p, initial_state(p), jnp.float64(1.0), kept),
                                  params)
        paths, treedef = jax.tree_util.tree_flatten_with_path(template)
        leaves = []
        for k, spec in paths:
            name = f"carry{jax.tree_util.keystr(k)}"
            if name not in data or data[name].shape != spec.shape:
                raise ValueError(f"restart file {path}: {name} missing or of the wrong shape for this model")
            leaves.append(jnp.asarray(data[name], dtype=spec.dtype))
        carry = jax.tree_util.tree_unflatten(treedef, leaves)
        return cls(carry, int(data["_step"]), float(data["_dt"]), integ, float(data["_rho_inf"]), kept)


def output_bucket(n_out: int) -> int:
    """The output count a time loop is compiled for: the smallest ``m 2^k`` (``m`` in 5..8)
    not below ``n_out``, so runs of nearby lengths share one program and at most a fifth
    of the outputs recorded are dropped."""
    if n_out <= 8:
        return max(int(n_out), 1)
    k = int(n_out - 1).bit_length() - 3
    return -(-int(n_out) // 2**k) * 2**k


def _runner(model, integrator, newton_options, save_every, n_out, n_steps, max_cuts, progress, differentiable,
            checkpoint=True, error_control=False):
    """``(params, state0, h, rho) -> (final carry, Outputs)``: consistent start, then the loop."""
    run = _build_run(model, integrator, newton_options, save_every, n_out, n_steps, max_cuts, progress,
                     differentiable, checkpoint, error_control)

    kept = kept_factorization(model, newton_options)

    def go(params, st0, h, rho):
        return run(params, _initial_carry(model, integrator, params, st0, h, kept, newton_options.linear_solver),
                   h, rho)

    go.resume = run  # (params, carry, h, rho, k0): continue from a saved carry
    return go


def trajectory(model: Model, params: Params, t_end: float, dt: float, *, integrator: str = "ms",
               rho_inf: float = 0.6, save_every: int = 1,
               newton_options: NewtonOptions = NewtonOptions(xtol=1e-10, max_iter=25, jacobian_reuse=1),
               state: State | None = None, checkpoint: bool = True):
    """Time history as traced arrays, differentiable in ``params``: ``(Outputs, status)``.

    The counterpart of :func:`simulate` for ``jax.grad`` / ``jax.jvp`` / ``jax.vmap`` /
    ``jax.jit`` of a functional of the response (e.g. the RMS of a root moment).  Each
    step's Newton solution is differentiated by the implicit function theorem; reverse mode
    runs backwards through the steps, recomputing each output interval from its stored
    start (``jax.checkpoint``), so memory grows with the number of outputs
    (``n_steps / save_every``) plus ``save_every`` steps, never with the Newton iterations.
    Steps are fixed (no step cutting); a failed step freezes the state and sets ``status``
    (int32 :class:`Status`; 0 = success).  ``Outputs`` fields: ``t`` (T,), ``x`` (T, N, 3),
    ``R`` (T, N, 3, 3), ``v``, ``w`` (global), ``theta`` (T, E, 2, 6) section forces and
    moments (global), ``theta_local``, ``reactions`` (T, n_joints, 6), ``kinetic``,
    ``strain``, ``potential`` energies (J), ``violation``, ``iterations``; T includes t = 0.
    ``checkpoint=False`` stores every step for the backward pass instead (faster, memory
    growing with the number of steps).  The Newton default is full Newton (``jacobian_reuse=1``): a reused Jacobian converges to
    the same solution, but full Newton keeps the tolerance reached per step tighter.
    """
    n_steps, n_out = _check_run(integrator, dt, rho_inf, t_end, save_every)
    key = ("trajectory", integrator, newton_options, int(save_every), n_out, n_steps, bool(checkpoint))
    go = model.cached(key, lambda mv: _runner(mv, integrator, newton_options, int(save_every), n_out, n_steps, 0,
                                              False, True, bool(checkpoint)))
    st0 = initial_state(params) if state is None else state._replace(loads=initial_state(params).loads)
    carry, outs = go(params, st0, jnp.float64(dt), jnp.float64(rho_inf))
    return outs, carry.status


# a time loop on its quick executable (programs.Tiers) has its optimised one compiled once
# the time spent running the quick one, this run's remainder included, reaches this many
# times the quick one's compile time (the quick code's steps take 2-4x as long)
UPGRADE_AFTER = 1.0
SEGMENT_S = 0.5  # seconds of a segment run on the quick executable while the optimised compiles


def _run_loop(loop, params, carry0, tail, save_every):
    """``loop(params, carry0, *tail)``, or, while a tiered loop runs its quick executable,
    the same in segments that continue one another as restarts do (bit for bit the
    uninterrupted run), switching to the optimised executable as soon as it is ready:
    ``(final carry, outputs)``, the outputs of the valid intervals only."""
    h, rho, k0, tol, n = tail
    n, k0 = int(n), int(k0)
    _progress_span[:] = [0, -(-n // save_every)]
    tiers = loop.tiers(params, carry0, *tail)
    if tiers.optimized_ready():
        return tiers(params, carry0, *tail)
    pieces, carry, done, rate = [], carry0, 0, None
    while True:
        optimized = tiers.optimized_ready()
        if optimized or rate is None and n <= 2 * save_every:
            seg = n - done
        elif rate is None:  # a first segment measures the quick code's rate
            seg = max(1, n // (16 * save_every)) * save_every
        else:
            seg = max(1, int(SEGMENT_S / max(rate, 1e-9)) // save_every) * save_every
        seg = min(seg, n - done)
        if not optimized:
            tiers.quick.result()  # compiled (the rate counts the run alone)
        _progress_span[0] = done // save_every
        t = time.perf_counter()
        carry, outs = jax.block_until_ready(tiers(params, carry, h, rho, np.int32(k0 + done), tol, np.int32(seg)))
        if not optimized:
            took = time.perf_counter() - t
            tiers.quick_run_s += took
            rate = took / seg
        m = -(-seg // save_every)
        pieces.append(jax.tree_util.tree_map(lambda a: np.asarray(a)[(0 if done == 0 else 1): m + 1], outs))
        done += seg
        if done >= n or int(carry.status) != Status.SUCCESS:
            break
        if not optimized and tiers.quick_run_s + rate * (n - done) >= UPGRADE_AFTER * (tiers.quick_compile_s or 0.0):
            tiers.upgrade()
    if len(pieces) == 1:
        return carry, pieces[0]
    return carry, jax.tree_util.tree_map(lambda *a: np.concatenate(a), *pieces)


def simulate(model: Model, params: Params, t_end: float, dt: float, *, integrator: str = "ms", rho_inf: float = 0.6,
             save_every: int = 1, max_cuts: int = 6,
             newton_options: NewtonOptions = NewtonOptions(rtol=1e-8, xtol=1e-8, max_iter=25, jacobian_reuse=30,
                                                           keep_across_steps=True),
             progress: bool = False, raise_on_failure: bool = True, state: State | None = None,
             restart: Restart | None = None, error_tol: float | None = None) -> Simulation:
    """Integrate the model from its initial state to ``t_end`` (s) with step ``dt`` (s).

    ``integrator``: "ms" (MBDyn's two-step method, default), "galpha" (generalised-alpha,
    Arnold-Bruls), "trapezoidal" or "euler"; ``rho_inf`` in [0, 1] the asymptotic spectral
    radius (ms, galpha).  Outputs every ``save_every`` steps.

    Newton (default: modified Newton, as MBDyn's): the factorised Jacobian is carried from
    step to step (``keep_across_steps``) and refreshed after ``jacobian_reuse`` = 30
    iterations with it, after an iteration that contracted by less than half, when the
    step size changes, or when the last step contracted slowly; ``Simulation.jacobians``
    counts them (``jacobian_reuse=1``: full Newton).  A step has converged when its scaled
    residual (forces over the larger of the applied loads and the weight of the model's
    mass under 1 g) is below ``rtol`` = 1e-8, or when the error left in the unknowns is
    below ``xtol`` = 1e-8: after a fresh Jacobian, the scaled update itself (displacements
    over the model size, rotation parameters); after reused factors, the update (with the
    multipliers over the force scale) times theta / (1 - theta), theta its contraction
    (``benchmarks/README.md``, "the Jacobian kept across steps"; MBDyn's P5 / P6 decks stop
    at 1e-4 N).  ``linear_solver`` decides the consistent start's solve too ("auto": a
    banded LU from 400 free unknowns, else the dense least squares).  On a
    Newton failure the step is halved up to ``max_cuts`` times; then :class:`SolverError`
    states the time and step (or, with ``raise_on_failure=False``, the partial history is
    returned).

    ``error_tol`` (e.g. 1e-2; default ``None``: off): also reject and halve a converged
    step whose local error estimate (corrector minus Taylor predictor, relative to the
    step's node increments, 2-norms) exceeds it, and double the step back only while eight
    times the estimate fits.  It catches steps too large for the motion (a fast rotor at a
    few steps per revolution), where a converged run can otherwise drift or grow without
    an error; status ``ERROR_TOO_LARGE`` after ``max_cuts`` cuts.  One compiled loop
    serves every tolerance (turning the control on compiles another).

    A new time loop starts on a quickly compiled executable (the windmill's first call
    takes about 4.5 s instead of 6.5 s on the 2-core development machine; its steps run
    2-4x slower) and switches, between segments of the run, to the optimised one, compiled
    in the background once the time spent on the quick one reaches that compile time: the
    results are the same bit for bit (:func:`jfvbeam._config.tiered`;
    ``JFVBEAM_TIERED=0`` compiles the optimised loop at once).

    ``restart``: continue from ``previous.restart`` (a :class:`Restart`, also
    :meth:`Restart.load` from a file) to the absolute time ``t_end``, with the same
    integrator, ``dt`` and ``rho_inf``; the result repeats the uninterrupted run bit for
    bit (its first output is the restart time).

    ``state``: start from a given configuration (e.g. ``solve_static(...).state``,
    a pre-deformed structure) instead of the built geometry; initial velocities are
    ``params.nodes.velocity`` / ``angular_velocity``.  Outputs include ``t = 0``.
    """
    t0 = 0.0
    if restart is not None:
        if restart.integrator != integrator or restart.dt != dt or restart.rho_inf != rho_inf:
            raise ValueError(f"restart: written with integrator {restart.integrator!r}, dt = {restart.dt}, "
                             f"rho_inf = {restart.rho_inf}; continue with the same settings "
                             f"(got {integrator!r}, {dt}, {rho_inf})")
        t0 = restart.step * dt
        if not t_end > t0:
            raise ValueError(f"restart at t = {t0} s: t_end = {t_end} must be later")
    n_steps, n_out = _check_run(integrator, dt, rho_inf, t_end - t0, save_every)
    if error_tol is not None and not (np.isfinite(error_tol) and error_tol > 0):
        raise ValueError(f"error_tol must be > 0 or None, got {error_tol}")
    control = error_tol is not None
    # the loop is compiled for a bucket of output counts (steps traced): a new run length
    # in the same bucket reuses it
    n_out_b = output_bucket(n_out)
    key = ("dynamic", integrator, newton_options, int(save_every), n_out_b, int(max_cuts), bool(progress), control)

    # two programs: the consistent start (initial accelerations and multipliers), compiled
    # once per model and integrator whatever the run's length, and the stepping loop
    kept = kept_factorization(model, newton_options)
    # (kept on disk as lowered programs, jfvbeam.programs, except with a progress callback)
    solver = newton_options.linear_solver
    init_key = ("dynamic-initial", integrator, kept, solver)
    init = model.cached(init_key, lambda mv: programs.jit(
        mv, init_key, lambda p, s, h: _initial_carry(mv, integrator, p, s, h, kept, solver), once=True))

    def build(mv):
        go = _runner(mv, integrator, newton_options, int(save_every), n_out_b, n_out_b * int(save_every),
                     int(max_cuts), bool(progress), False, error_control=control)
        return init, programs.jit(mv, key, go.resume, tiered=True, disk=not progress)  # a callback: not on disk

    fns = model.cached(key, build)
    tol = np.float64(error_tol if control else np.inf)  # numpy scalars: no eager conversion programs
    k0 = 0 if restart is None else restart.step
    tail = (np.float64(dt), np.float64(rho_inf), np.int32(k0), tol, np.int32(n_steps))
    with programs.writes_after():  # new executables go into the compilation cache after the run
        if restart is None:
            st0 = initial_state(params) if state is None else state._replace(loads=initial_state(params).loads)
            # a new loop compiles while the consistent start traces and runs
            fns[1].prefetch(params, _carry_shape(model, integrator, params, st0, np.float64(dt), kept), *tail)
            carry0 = fns[0](params, st0, np.float64(dt))
        else:
            carry0 = restart.carry
            if restart.factorization != kept:  # another linear solver or Newton method: fresh factors
                carry0 = carry0._replace(jac=_jac_start(model, kept))
        carry, outs = _run_loop(fns[1], params, carry0, tail, int(save_every))
    outs = jax.tree_util.tree_map(lambda a: np.asarray(a)[: n_out + 1], outs)
    status = Status(int(carry.status))
    if status != Status.SUCCESS and raise_on_failure:
        raise SolverError(
            f"dynamic analysis failed at t = {float(carry.t):.6g} s after {int(carry.steps)} steps "
            f"(step cut {int(max_cuts)} times from dt = {dt:g} s): {status.describe()}; "
            f"largest scaled residual {float(carry.resnorm):.3e}"
        )
    o = jax.tree_util.tree_map(np.asarray, outs)
    th, tl = o.theta, o.theta_local
    jids = model.joint_ids
    keep = slice(None)
    if status != Status.SUCCESS:  # the scan kept recording the frozen state: drop repeats
        keep = np.concatenate([[True], np.diff(o.t) > 0])
    return Simulation(
        model=model, time=o.t[keep], position=o.x[keep], rotation=o.R[keep], velocity=o.v[keep],
        angular_velocity=o.w[keep], section_force=th[keep][..., :3], section_moment=th[keep][..., 3:],
        section_force_local=tl[keep][..., :3], section_moment_local=tl[keep][..., 3:], reactions=o.reactions[keep],
        kinetic_energy=o.kinetic[keep], strain_energy=o.strain[keep], potential_energy=o.potential[keep],
        violation=o.violation[keep], iterations=o.iterations[keep], status=status, steps=int(carry.steps),
        cuts=int(carry.cuts), joint_ids=jids, jacobians=int(carry.jacobians),
        restart=Restart(jax.tree_util.tree_map(np.asarray, carry), int(round(float(carry.t) / dt)), float(dt),
                        integrator, float(rho_inf), kept),
    )
