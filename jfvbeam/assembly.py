"""Assembly: gather unknowns, run vmapped element kernels, scatter residual and Jacobian.

Each element kind present in a model is one *term*: an index array ``idx`` (n, k) into the
global unknown vector (static, numpy), a kernel (a pure function of one element's local
unknowns ``z[idx[e]]`` and data, returning its local residual), and the data stacked over
the n elements of that kind.  Kinds absent from a model contribute no term and therefore
no code to the compiled function.  Element Jacobians are ``jax.jacfwd`` of the kernels,
vmapped, or a kernel's closed form where it has one (the elastic beam); nothing is
differentiated at the level of the assembled residual.

Unknown vector ``z``: per node ``(u, g)`` (6 N entries: displacement, incremental
rotation parameters), then the Lagrange multipliers of the joints.  The residual of a node
is the sum of all forces and moments (about the node, global frame) acting on it; a joint
adds its scaled constraint equations.  Equilibrium is ``r(z) = 0``; ``J = dr/dz``.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from . import banded, gather
from .elements import beam3, beam3_batched, loads
from .model import LoadParams, Model, Params
from .state import State


# A term's element-last kernel from this many elements (benchmarks/probes/element_cost.py).
# One-off solves (static, linearisations) keep the per-element kernel below 64 beams: there
# it runs as fast and compiles 0.7-2.5 s faster.  The time loop passes ``batched_from=1``
# (``dynamic.STEP_BATCHED_MIN_ELEMENTS``): inside a step, the per-element kernel's ~100 small
# matrix products are as many kernel launches, the element-last one's a few loop fusions.
BATCHED_MIN_ELEMENTS = 64
# at most this many elements per call of an element-last kernel (intermediates stay in
# cache), in two calls at least from half of it: per element at N = 300, one call of 300
# took 1.1-1.3x the time of two of 150; at N = 10^4, chunks of 500 0.89-0.93x that of 250
# (the loop's fixed cost per chunk; benchmarks/README.md, "the element-last kernel")
BATCH_CHUNK = 512


class Term(NamedTuple):
    idx: np.ndarray  # (n, k) indices into the unknown vector, static
    kernel: Callable  # (z_loc (k,), data) -> (r_loc (k,), aux)
    data: Any  # pytree, leading axis n
    jacobian: Callable | None = None  # (z_loc, data) -> (J_loc (k, k), r_loc, aux); None: jacfwd
    batched_jacobian: Callable | None = None  # (z_loc (n, k), data) -> (J (k, k, n), r (k, n), aux), element axis last


def node_dofs(conn):
    """Unknown indices (n, 6 k) of the nodes ``conn`` (n, k)."""
    conn = np.asarray(conn)
    return (conn[:, :, None] * 6 + np.arange(6)).reshape(conn.shape[0], -1)


def node_term(conn, kernel, data, with_aux=False, jacobian=None, batched_jacobian=None):
    """A term whose kernel acts on ``q`` (k, 6) of its k nodes and returns (k, 6);
    ``jacobian`` (optional, with aux) returns ``(J (k, 6, k, 6), r (k, 6), aux)``;
    ``batched_jacobian`` (optional) maps ``q`` (n, k, 6) of n elements to ``(J (k, 6, k, 6, n),
    r (k, 6, n), aux)``, the aux leaves with the element axis last."""
    k = np.asarray(conn).shape[1]

    def flat(z, d):
        out = kernel(z.reshape(k, 6), d)
        out, aux = out if with_aux else (out, None)
        return out.reshape(-1), aux

    def flat_jacobian(z, d):
        J, out, aux = jacobian(z.reshape(k, 6), d)
        return J.reshape(6 * k, 6 * k), out.reshape(-1), aux

    def flat_batched(z, d, jacobian=True):
        J, out, aux = batched_jacobian(z.reshape(-1, k, 6), d, jacobian)
        return None if J is None else J.reshape(6 * k, 6 * k, -1), out.reshape(6 * k, -1), aux

    return Term(node_dofs(conn), flat, data, None if jacobian is None else flat_jacobian,
                None if batched_jacobian is None else flat_batched)


def beam_geometry(params: Params, beam_nodes):
    """``dN/ds`` at the evaluation points (E, 2, 3), from the initial geometry."""
    c = beam_nodes
    ds = jax.vmap(beam3.ds_dxi)(params.nodes.position[c], params.nodes.orientation[c], params.beams.offset)
    return jnp.asarray(beam3.DN_EVAL)[None] / ds[..., None]


def beam_data(model: Model, params: Params, state: State, prestress=None, dN=None) -> beam3.BeamData:
    c = model.beam_nodes
    return beam3.BeamData(
        x_ref=state.x[c],
        R_ref=state.R[c],
        offset=params.beams.offset,
        sec_R_ref=state.sec_R,
        sec_eps_ref=state.sec_eps,
        sec_kap_ref=state.sec_kap,
        dN=beam_geometry(params, c) if dN is None else dN,
        D=params.beams.stiffness,
        prestress=params.beams.prestress if prestress is None else prestress,
    )


def beam_term(model: Model, params: Params, state: State, prestress=None, data=None) -> Term:
    """The elastic beams' term (closed-form Jacobians, per element and element-last)."""
    d = beam_data(model, params, state, prestress) if data is None else data
    return node_term(model.beam_nodes, beam3.residual, d, with_aux=True, jacobian=beam3.residual_jacobian,
                     batched_jacobian=beam3_batched.residual_jacobian)


def load_terms(model: Model, params: Params, state: State, lp: LoadParams, scale=1.0, weights=None):
    """Terms for motion-dependent loads (follower nodal, distributed); dead ones are separate.

    ``scale`` multiplies the load values (a time-function amplitude in dynamics).
    """
    terms = []
    if len(model.follower_nodes):
        n = model.follower_nodes
        s = scale if np.ndim(scale) == 0 else scale[0]
        terms.append(node_term(n[:, None], loads.follower_residual, loads.FollowerData(state.R[n], s * lp.follower)))
    if len(model.distributed_beams):
        b = model.distributed_beams
        c = model.beam_nodes[b]
        w = distributed_weights(model, params) if weights is None else weights
        s = scale if np.ndim(scale) == 0 else scale[1]
        data = loads.DistributedData(state.x[c], state.R[c], params.beams.offset[b], w, s * lp.distributed)
        terms.append(node_term(c, loads.distributed_residual, data))
    return terms


def distributed_weights(model: Model, params: Params):
    b = model.distributed_beams
    c = model.beam_nodes[b]
    return jax.vmap(loads.quad_weights)(params.nodes.position[c], params.nodes.orientation[c], params.beams.offset[b])


def dead_load_vector(model: Model, lp: LoadParams, n_unknowns=None):
    """Dead nodal loads as a flat residual contribution (n_unknowns,)."""
    n = 6 * model.n_nodes if n_unknowns is None else n_unknowns
    if not len(model.dead_nodes):
        return jnp.zeros(n)
    return gather.add_at(n, node_dofs(model.dead_nodes[:, None]), lp.dead)


def residual(terms, z, batched_from: int | None = None, with_outs: bool = False):
    """Assembled residual (like ``z``) of ``terms`` and the list of their aux outputs
    (and, ``with_outs``, of their element residuals (E, k)).
    Terms of at least ``batched_from`` elements (default: none) with an element-last
    kernel take it, its Jacobian left unused (XLA drops it)."""
    outs, auxs = [], []
    for t in terms:
        if batched_from is not None and takes_batched_path(t, batched_from):
            out, _, aux = _batched_jacobian(t, z, jacobian=False)
        else:
            out, aux = jax.vmap(t.kernel)(z[t.idx], t.data)
        outs.append(out)
        auxs.append(aux)
    r = _sum_terms(terms, outs, z.shape[0])
    return (r, auxs, outs) if with_outs else (r, auxs)


def _sum_terms(terms, outs, n):
    """The assembled residual (n,) of the terms' element residuals ``outs`` (E, k)."""
    if not terms:
        return jnp.zeros(n)
    return gather.add_at(n, np.concatenate([t.idx.reshape(-1) for t in terms]),
                         jnp.concatenate([o.reshape(-1) for o in outs]))


def _dense(n, blocks):
    """The dense Jacobian (n, n) of :class:`ElementJacobians` ``blocks``: each entry's
    contributions summed in the order of the blocks (as scatters would add them), then
    placed."""
    flat = []
    for b in blocks:
        k = b.idx.shape[1]
        pos = np.arange(b.values.shape[0]) if b.pos is None else b.pos
        rows = np.where(pos >= 0, np.repeat(b.idx, k, axis=1).reshape(-1)[pos], n)
        cols = np.where(pos >= 0, np.tile(b.idx, (1, k)).reshape(-1)[pos], n)
        flat.append(np.where((rows < n) & (cols < n), rows * n + cols, n * n))
    flat = np.concatenate(flat)
    entries, slot = np.unique(flat, return_inverse=True)  # the nonzero pattern (and the drop)
    values = gather.add_at(entries.size, slot, jnp.concatenate([b.values for b in blocks]))
    keep = entries < n * n
    return gather.put(n * n, entries[keep], values[np.flatnonzero(keep)]).reshape(n, n)


class ElementJacobians(NamedTuple):
    """Element Jacobian entries in some order: ``values`` (m,) and the static positions
    ``pos`` (m,) they have in the (E, k, k) layout of the term's ``idx`` (E, k); -1: padding."""

    idx: np.ndarray
    values: jnp.ndarray
    pos: np.ndarray


def _chunks(n):
    """(number of chunks, chunk size) for n elements: chunks of at most BATCH_CHUNK, two
    from half of it."""
    m = max(-(-n // BATCH_CHUNK), 2 if 2 * n > BATCH_CHUNK else 1)
    return m, -(-n // m)


def takes_batched_path(t: Term, batched_from: int = BATCHED_MIN_ELEMENTS):
    """Whether :func:`residual_and_jacobian` (and :func:`residual` given ``batched_from``)
    evaluate ``t`` with its element-last kernel."""
    return t.batched_jacobian is not None and t.idx.shape[0] >= batched_from


def _batched_jacobian(t: Term, z, jacobian=True):
    """Residual (E, k), :class:`ElementJacobians` (``None`` without ``jacobian``) and aux
    output (element axis first) of a term's element-last kernel, run in ``lax.map`` chunks
    (the last one padded with copies of element 0, dropped)."""
    n, k = t.idx.shape
    m, c = _chunks(n)
    sel = np.concatenate([np.arange(n), np.zeros(m * c - n, int)])
    elem = np.concatenate([np.arange(n), np.full(m * c - n, -1)])
    zl, data = z[t.idx[sel]], t.data if m * c == n else jax.tree.map(lambda a: a[sel], t.data)
    if m == 1:
        J, r, aux = jax.tree.map(lambda a: a[None], t.batched_jacobian(zl, data, jacobian))
    else:
        split = lambda a: a.reshape((m, c) + a.shape[1:])
        J, r, aux = jax.lax.map(lambda a: t.batched_jacobian(*a, jacobian), (split(zl), jax.tree.map(split, data)))
    aux = jax.tree.map(lambda a: jnp.moveaxis(a, -1, 1).reshape((m * c,) + a.shape[1:-1])[:n], aux)
    r_full = jnp.swapaxes(r, 1, 2).reshape(m * c, k)[:n]
    if not jacobian:
        return r_full, None, aux
    e = elem.reshape(m, 1, 1, c)  # J (m, k, k, c): entry (i, a, b, j) of element i c + j
    pos = np.where(e >= 0, (e * k + np.arange(k)[:, None, None]) * k + np.arange(k)[:, None], -1)
    return r_full, ElementJacobians(t.idx, J.reshape(-1), pos.reshape(-1)), aux


def residual_and_jacobian(terms, z, plan=None, batched_from: int = BATCHED_MIN_ELEMENTS, with_outs: bool = False):
    """Residual (n,), Jacobian and aux outputs (and, ``with_outs``, the element residuals)
    of ``terms`` at ``z`` (n,).  The Jacobian is
    dense (n, n), or with a :class:`~jfvbeam.banded.BandedPlan` the bands (levels, 3,
    size, size) of its free-free part.  Terms of at least ``batched_from`` elements with an
    element-last kernel take it."""
    n = z.shape[0]
    outs, blocks, auxs = element_jacobians(terms, z, batched_from)
    r = _sum_terms(terms, outs, n)
    J = assemble(n, blocks, plan)
    return (r, J, auxs, outs) if with_outs else (r, J, auxs)


def assemble(n, blocks, plan=None):
    """The Jacobian of :class:`ElementJacobians` ``blocks``: dense (n, n), or with a
    :class:`~jfvbeam.banded.BandedPlan` the bands of its free-free part."""
    if plan is not None:
        return banded.assemble(plan, blocks)
    return _dense(n, blocks) if blocks else jnp.zeros((n, n))


def element_jacobians(terms, z, batched_from: int = BATCHED_MIN_ELEMENTS):
    """Element residuals (E, k), :class:`ElementJacobians` and aux outputs of ``terms`` at
    ``z`` (:func:`residual_and_jacobian` before assembly)."""
    outs, auxs, blocks = [], [], []
    for t in terms:

        def f(zl, d, kernel=t.kernel):
            out, aux = kernel(zl, d)
            return out, (out, aux)

        if takes_batched_path(t, batched_from):  # element-last closed form
            out, Je, aux = _batched_jacobian(t, z)
        else:
            if t.jacobian is not None:  # closed form
                Je, out, aux = jax.vmap(t.jacobian)(z[t.idx], t.data)
            else:
                Je, (out, aux) = jax.vmap(jax.jacfwd(f, has_aux=True))(z[t.idx], t.data)
            Je = ElementJacobians(t.idx, Je.reshape(-1), None)
        outs.append(out)
        blocks.append(Je)
        auxs.append(aux)
    return outs, blocks, auxs
