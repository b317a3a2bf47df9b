"""Independent reference solutions with diffrax (validation only).

For models without joints (clamps are eliminated) whose free dofs all carry inertia, the
same element kernels give an ODE in total coordinates: node positions ``x``, rotation
parameters ``g`` of ``R = R(g) R_0`` (relative to the *initial* frames, so rotations must
stay well below pi), velocities and angular velocities.  Accelerations follow from the
dynamic equilibrium, which is affine in them: ``M(q) acc = -r(q, v, w, 0)`` with ``M``
from ``jax.jacfwd``.  diffrax integrates it with an implicit Runge-Kutta method
(Kvaerno5) and adaptive steps, an integrator independent of :func:`jfvbeam.simulate`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from . import assembly, integrators
from .analyses import dynamic as dyn
from .elements import beam3, inertia
from .errors import ModelError
from .model import Model, Params
from .rotations import G_from_g, rotation_from_g
from .state import initial_state

__all__ = ["diffrax_reference"]


def _rhs(model: Model, params: Params):
    N = model.n_nodes
    st = initial_state(params)
    free = model.free_dofs
    grav = params.gravity if model.has_gravity else jnp.zeros(3)
    dv = dyn.derive(model, params)
    bd = assembly.beam_data(model, params, st, dN=dv.dN) if model.n_beams else None
    nodes, bodies = dyn.inertia_nodes(model), dv.bodies
    vm = dv.vm

    def forces(q, v, w, acc, t):
        x = st.x + q[:, :3]
        R = rotation_from_g(q[:, 3:]) @ st.R
        g_dot = jnp.einsum("nij,nj->ni", integrators.G_inverse(q[:, 3:]), w)
        kin = integrators.Kinematics(x, R, v, w, acc[:, :3], acc[:, 3:], g_dot)
        take = lambda idx: jax.tree_util.tree_map(lambda a: a[idx], kin)
        r = jnp.zeros((N, 6))
        c = model.beam_nodes
        if model.n_beams:
            if model.has_damping:
                out, _ = jax.vmap(beam3.viscoelastic_residual)(q[c], jnp.concatenate([v, g_dot], -1)[c], bd,
                                                               params.beams.damping)
            else:
                out, _ = jax.vmap(beam3.residual)(q[c], bd)
            r = r.at[c].add(out)
        if len(nodes):
            r = r.at[nodes].add(jax.vmap(lambda k, b: inertia.body_forces(k, b, grav))(take(nodes), bodies))
        if vm is not None:
            r = r.at[c].add(jax.vmap(lambda k, f, m: inertia.consistent_forces(k, f, m, grav))(
                take(c), params.beams.offset, vm))
        lp = dyn.load_amplitudes(model, params, t)
        dummy = st._replace(x=x, R=R)  # loads act on the current configuration (q = 0 relative to it)
        lt = assembly.load_terms(model, params, dummy, lp, weights=dv.dist_w)
        rl, _ = assembly.residual(lt, jnp.zeros(6 * N))
        return (r.reshape(-1) + rl + assembly.dead_load_vector(model, lp))

    def rhs(t, y, args):
        q, v, w = y
        r0 = forces(q, v, w, jnp.zeros((N, 6)), t)
        M = jax.jacfwd(lambda a: forces(q, v, w, a.reshape(N, 6), t))(jnp.zeros(6 * N))
        acc = jnp.zeros(6 * N).at[free].set(jnp.linalg.solve(M[jnp.ix_(free, free)], -r0[free])).reshape(N, 6)
        qd = jnp.concatenate([v, jnp.einsum("nij,nj->ni", integrators.G_inverse(q[:, 3:]), w)], -1)
        mask = jnp.zeros(6 * N).at[free].set(1.0).reshape(N, 6)
        return qd * mask, acc[:, :3], acc[:, 3:]

    return rhs


def diffrax_reference(model: Model, params: Params, t_end: float, ts, rtol=1e-8, atol=1e-10, max_steps=1_000_000,
                      solver=None):
    """Positions (len(ts), N, 3) and rotation matrices (len(ts), N, 3, 3) from diffrax."""
    import diffrax

    if model.joint_groups:
        raise ModelError("diffrax_reference: models with joints are not supported (use clamps)")
    N = model.n_nodes
    rhs = _rhs(model, params)
    y0 = (jnp.zeros((N, 6)), params.nodes.velocity, params.nodes.angular_velocity)
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(rhs), solver if solver is not None else diffrax.Kvaerno5(), t0=0.0, t1=float(t_end),
        dt0=None, y0=y0, saveat=diffrax.SaveAt(ts=jnp.asarray(ts)),
        stepsize_controller=diffrax.PIDController(rtol=rtol, atol=atol), max_steps=max_steps,
    )
    q = sol.ys[0]
    x = params.nodes.position + q[..., :3]
    R = jnp.einsum("tnij,njk->tnik", rotation_from_g(q[..., 3:]), params.nodes.orientation)
    return np.asarray(x), np.asarray(R)
