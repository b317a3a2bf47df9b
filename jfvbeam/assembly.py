"""Assembly: gather nodal unknowns, run vmapped element kernels, scatter residual and Jacobian.

Each element kind present in a model is one *term*: a connectivity array (static), a
kernel (a pure function of one element's nodal unknowns and data), and the data stacked
over the elements of that kind.  Kinds absent from a model contribute no term and so no
code to the compiled function.  Element Jacobians are ``jax.jacfwd`` of the kernels,
vmapped; nothing is differentiated at the level of the assembled residual.

The residual ``r`` (N, 6) is the sum of all forces and moments (about the node) acting on
each node, global frame; equilibrium is ``r = 0``.  ``J = dr/dq``.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .elements import beam3, loads
from .model import LoadParams, Model, Params
from .state import State


class Term(NamedTuple):
    conn: np.ndarray  # (n, k) node indices, static
    kernel: Callable  # (q (k, 6), data) -> ((k, 6), aux)
    data: Any  # pytree, leading axis n


def beam_geometry(params: Params, beam_nodes):
    """``dN/ds`` at the evaluation points (E, 2, 3), from the initial geometry."""
    c = beam_nodes
    ds = jax.vmap(beam3.ds_dxi)(params.nodes.position[c], params.nodes.orientation[c], params.beams.offset)
    return jnp.asarray(beam3.DN_EVAL)[None] / ds[..., None]


def beam_term(model: Model, params: Params, state: State, prestress=None) -> Term:
    c = model.beam_nodes
    data = beam3.BeamData(
        x_ref=state.x[c],
        R_ref=state.R[c],
        offset=params.beams.offset,
        sec_R_ref=state.sec_R,
        sec_eps_ref=state.sec_eps,
        sec_kap_ref=state.sec_kap,
        dN=beam_geometry(params, c),
        D=params.beams.stiffness,
        prestress=params.beams.prestress if prestress is None else prestress,
    )
    return Term(c, beam3.residual, data)


def _no_aux(kernel):
    return lambda q, d: (kernel(q, d), None)


def load_terms(model: Model, params: Params, state: State, lp: LoadParams):
    """Terms for motion-dependent loads (follower nodal, distributed); dead ones are separate."""
    terms = []
    if len(model.follower_nodes):
        n = model.follower_nodes
        terms.append(Term(n[:, None], _no_aux(loads.follower_residual), loads.FollowerData(state.R[n], lp.follower)))
    if len(model.distributed_beams):
        b = model.distributed_beams
        c = model.beam_nodes[b]
        w = jax.vmap(loads.quad_weights)(params.nodes.position[c], params.nodes.orientation[c], params.beams.offset[b])
        data = loads.DistributedData(state.x[c], state.R[c], params.beams.offset[b], w, lp.distributed)
        terms.append(Term(c, _no_aux(loads.distributed_residual), data))
    return terms


def dead_load_vector(model: Model, lp: LoadParams):
    r = jnp.zeros((model.n_nodes, 6))
    if len(model.dead_nodes):
        r = r.at[model.dead_nodes].add(lp.dead)
    return r


def residual(model: Model, terms, q):
    """Assembled residual (N, 6) of ``terms`` and the list of their aux outputs."""
    r = jnp.zeros((model.n_nodes, 6))
    auxs = []
    for t in terms:
        out, aux = jax.vmap(t.kernel)(q[t.conn], t.data)
        r = r.at[t.conn].add(out)
        auxs.append(aux)
    return r, auxs


def _dof_rows(conn):
    return (conn[:, :, None] * 6 + np.arange(6)).reshape(conn.shape[0], -1)


def residual_and_jacobian(model: Model, terms, q):
    """Residual (N, 6), dense Jacobian (6N, 6N) and aux outputs of ``terms``."""
    n6 = 6 * model.n_nodes
    r = jnp.zeros((model.n_nodes, 6))
    J = jnp.zeros((n6, n6))
    auxs = []
    for t in terms:
        k = t.conn.shape[1]

        def flat(qf, d, kernel=t.kernel, k=k):
            out, aux = kernel(qf.reshape(k, 6), d)
            return out.reshape(-1), (out, aux)

        Je, (out, aux) = jax.vmap(jax.jacfwd(flat, has_aux=True))(q[t.conn].reshape(len(t.conn), -1), t.data)
        rows = _dof_rows(t.conn)
        r = r.at[t.conn].add(out)
        J = J.at[rows[:, :, None], rows[:, None, :]].add(Je)
        auxs.append(aux)
    return r, J, auxs
