"""Block-tridiagonal Jacobians for large models: planned in numpy, factorised in JAX.

*Plan* (numpy, from the model's topology, once): the free unknowns are grouped into
vertices, a node's free dofs plus the multipliers of the joints assigned to it (each joint
to the one of its nodes with the fewest multipliers so far, the second on ties, so that a
vertex's constraint rows act on its own dofs).  Beams and joints connect vertices.  A
breadth-first level structure from a pseudo-peripheral vertex of each connected component
(Cuthill-McKee; George & Liu 1979) orders them so that every coupling lies within one level
or between adjacent levels.  Each level is one block of ``size`` unknowns (the largest
level; smaller ones are padded with identity rows), so the free-free Jacobian is block
tridiagonal: ``bands`` (levels, 3, size, size) = (lower, diagonal, upper) blocks of each
block row.  Chains have levels of two nodes (12 unknowns) whatever their length; trees
(blades on a hub on a tower) as many as branches side by side; joints closing loops widen
the levels they cross.

*Execution* (JAX): element Jacobians are scattered straight into the bands; the LU is block
Gaussian elimination in ``lax.scan`` with partial pivoting inside each diagonal block (none
across blocks) after row and column equilibration, ``O(levels size^3)`` time and
``O(levels size^2)`` memory instead of ``O(n^3)`` and ``O(n^2)``.  The eliminated diagonal
blocks are kept as inverses, so that a solve (many per factorisation under modified
Newton) is two sweeps of matrix-vector products.  Pure ``jnp``: it works
under ``vmap`` and is differentiable in the right-hand side (a linear ``scan``).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components

from . import dense

__all__ = ["BandedPlan", "plan", "choose", "assemble", "factor", "solve"]

AUTO_MIN_UNKNOWNS = 120  # "auto": the banded path from this many free unknowns (benchmarks/bench_scaling.py)
# ... and for a factorisation reused over many solves (the time loop's modified Newton),
# whose cost is the solves': the banded solve is a few matrix-vector products per level
# (P6 at N = 4, 59 unknowns: 0.64x the dense path's time per step; P3 at N = 8, 96
# unknowns: 0.76-0.86x; at 24 unknowns 1.04-1.13x; benchmarks/README.md, "solves without
# pivot loops")
AUTO_MIN_UNKNOWNS_REUSED = 48


class BandedPlan(NamedTuple):
    """Static layout (numpy): ``slot[u]`` = level * size + position of unknown ``u`` in the
    level, -1 for unknowns that are not free; ``free_slots`` = ``slot[free]``."""

    n_levels: int
    size: int
    slot: np.ndarray  # (n_unknowns,) int32
    free_slots: np.ndarray  # (n_free,) int32
    pad: np.ndarray  # (n_levels, size) bool: padding positions (identity rows)


def _vertex_of(model, free):
    """Vertex (node index) of each unknown; -1 where not free."""
    n6, nz = 6 * model.n_nodes, model.n_unknowns
    is_free = np.zeros(nz, bool)
    is_free[free] = True
    vertex = np.full(nz, -1, np.int64)
    vertex[:n6] = np.arange(n6) // 6
    count = np.zeros(model.n_nodes, np.int64)  # multipliers assigned so far
    node_free = is_free[:n6].reshape(-1, 6).any(axis=1)
    for (kind, nodes, _), off in zip(model.joint_groups, model.joint_multiplier_offsets()):
        neq = kind.n_equations
        for j, nn in enumerate(np.asarray(nodes)):
            cand = [int(a) for a in nn if node_free[a]]
            if not cand:
                raise ValueError(f"banded plan: joint {j} of a group has no node with free dofs")
            v = min(reversed(cand), key=lambda a: count[a])
            count[v] += neq
            vertex[off + j * neq: off + (j + 1) * neq] = v
    vertex[~is_free] = -1
    return vertex


def _levels(n, rows, cols):
    """BFS level of each of ``n`` vertices (levels of later components follow earlier ones)."""
    g = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    ncomp, comp = connected_components(g, directed=False)
    level = np.zeros(n, np.int64)
    deg = np.diff(g.indptr)
    base = 0
    lev = np.zeros(n, np.int64)  # scratch, reset over each BFS's own vertices only
    for c in range(ncomp):
        members = np.flatnonzero(comp == c)
        start = members[np.argmin(deg[members])]
        for _ in range(3):  # pseudo-peripheral start: restart from the far end (George-Liu)
            order, pred = breadth_first_order(g, start, directed=False, return_predecessors=True)
            lev[order] = 0
            for v in order[1:]:
                lev[v] = lev[pred[v]] + 1
            far = order[lev[order] == lev[order].max()]
            nxt = far[np.argmin(deg[far])]
            if lev[nxt] <= 0 or nxt == start:
                break
            start = nxt
        level[order] = base + lev[order]
        base += int(lev[order].max()) + 1
    return level, base


def plan(model, free=None) -> BandedPlan:
    """:class:`BandedPlan` of ``model`` (over ``free``, default its free unknowns)."""
    free = np.asarray(model.free_dofs if free is None else free)
    vertex = _vertex_of(model, free)
    n = model.n_nodes
    groups = [np.asarray(model.beam_nodes)] if model.n_beams else []
    groups += [np.asarray(nodes) for k, nodes, _ in model.joint_groups if np.asarray(nodes).shape[1] > 1]
    used = np.zeros(n, bool)
    used[vertex[vertex >= 0]] = True  # vertices with free unknowns; the others (clamped nodes) drop out
    rows, cols = [np.flatnonzero(used)], [np.flatnonzero(used)]
    for conn in groups:
        for a in range(conn.shape[1]):
            for b in range(conn.shape[1]):
                keep = used[conn[:, a]] & used[conn[:, b]]
                rows.append(conn[keep, a])
                cols.append(conn[keep, b])
    vid = np.cumsum(used) - 1  # compact vertex numbering
    level_c, n_levels = _levels(int(used.sum()), vid[np.concatenate(rows)], vid[np.concatenate(cols)])
    level_v = np.where(used, level_c[np.clip(vid, 0, None)], -1)
    # unknowns in level order, then vertex, then index (node dofs before multipliers)
    u = np.flatnonzero(vertex >= 0)
    lev_u = level_v[vertex[u]]
    order = np.lexsort((u, vertex[u], lev_u))
    u, lev_u = u[order], lev_u[order]
    counts = np.bincount(lev_u, minlength=n_levels)
    size = int(counts.max())
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    pos = np.arange(len(u)) - first[lev_u]
    slot = np.full(model.n_unknowns, -1, np.int64)
    slot[u] = lev_u * size + pos
    pad = np.arange(size)[None, :] >= counts[:, None]
    return BandedPlan(int(n_levels), size, slot.astype(np.int32), slot[free].astype(np.int32), pad)


def choose(model, linear_solver="auto", reused=False):
    """The model's :class:`BandedPlan` (cached on it) or None for the dense path:
    ``linear_solver`` "dense", "banded", or "auto" (banded from
    :data:`AUTO_MIN_UNKNOWNS` free unknowns when its block LU's flop count is under half a
    dense one's: chains from about 120 unknowns, trees of three branches from about 300, in
    ``benchmarks/bench_scaling.py``; from :data:`AUTO_MIN_UNKNOWNS_REUSED` when the
    factors are ``reused`` for many solves)."""
    if linear_solver not in ("auto", "dense", "banded"):
        raise ValueError(f"linear_solver must be 'auto', 'dense' or 'banded', got {linear_solver!r}")
    if linear_solver == "dense":
        return None
    n = len(model.free_dofs)
    if linear_solver == "auto" and n < (AUTO_MIN_UNKNOWNS_REUSED if reused else AUTO_MIN_UNKNOWNS):
        return None
    p = model.cached("banded-plan", lambda mv: plan(mv))
    if linear_solver == "auto" and 6 * p.n_levels * p.size ** 3 > n ** 3 / 3:  # a factor 2 margin
        return None
    return p


def identity(p: BandedPlan):
    """Bands of the identity (a placeholder factorisation's input)."""
    return jnp.zeros((p.n_levels, 3, p.size, p.size)).at[:, 1].set(jnp.eye(p.size))


def check_pattern(p: BandedPlan, idx: np.ndarray, what="term"):
    """Raise if the index array ``idx`` (E, k) couples unknowns more than one level apart."""
    s = p.slot[np.asarray(idx)]
    lev = np.where(s >= 0, s // p.size, -1)
    lo = np.where(lev >= 0, lev, np.iinfo(np.int32).max).min(axis=1)
    hi = lev.max(axis=1)
    if np.any((hi >= 0) & (hi - lo > 1)):
        raise ValueError(f"banded plan: a {what} couples unknowns more than one level apart "
                         "(its pattern is not in the model's beams and joints); use linear_solver='dense'")


def assemble(p: BandedPlan, blocks):
    """Bands (levels, 3, size, size) of the free-free Jacobian from ``blocks``, each with
    ``idx`` (E, k) numpy, ``values`` (m,) element Jacobian entries and ``pos`` (m,) their
    positions in the (E, k, k) layout (None: that layout; -1: padding) (an
    :class:`~jfvbeam.assembly.ElementJacobians`); unknowns not free are dropped."""
    nl, s = p.n_levels, p.size
    total = nl * 3 * s * s
    flat = jnp.zeros(total)
    for blk in blocks:
        check_pattern(p, blk.idx)
        sl = p.slot[np.asarray(blk.idx)]  # (E, k)
        r, c = sl[:, :, None], sl[:, None, :]
        lr, lc = r // s, c // s
        f = ((lr * 3 + (lc - lr + 1)) * s + r % s) * s + c % s
        f = np.where((r >= 0) & (c >= 0), f, total).reshape(-1)
        if blk.pos is not None:
            f = np.where(blk.pos >= 0, f[blk.pos], total)
        flat = flat.at[f].add(blk.values, mode="drop")
    bands = flat.reshape(nl, 3, s, s)
    eye = jnp.asarray(p.pad, bands.dtype)[:, :, None] * jnp.eye(s)
    return bands.at[:, 1].add(eye)


def _equilibrate(bands):
    """Row and column scalings (levels, size) balancing the block-tridiagonal matrix.

    The rule of :func:`jfvbeam.newton.equilibrate` (rows by their largest entry, then
    columns), computed on the band layout."""
    a = jnp.abs(bands)
    m = jnp.max(a, axis=(1, 3))
    dr = jnp.where(m > 0, 1.0 / jnp.where(m > 0, m, 1.0), 1.0)
    a = a * dr[:, None, :, None]
    col_diag = jnp.max(a[:, 1], axis=1)
    z = jnp.zeros_like(col_diag[:1])
    col_up = jnp.concatenate([z, jnp.max(a[:-1, 2], axis=1)])  # rows of level l-1, columns of level l
    col_low = jnp.concatenate([jnp.max(a[1:, 0], axis=1), z])  # rows of level l+1, columns of level l
    m = jnp.maximum(col_diag, jnp.maximum(col_up, col_low))
    dc = jnp.where(m > 0, 1.0 / jnp.where(m > 0, m, 1.0), 1.0)
    return dr, dc


# The diagonal blocks' factors are kept as explicit inverses: the solve's forward sweep is
# then a matrix-vector product per level, not a permutation and two triangular solves
# (benchmarks/README.md, "solves without pivot loops").
INVERSE_BLOCKS = True


class BandedLU(NamedTuple):
    inv: jnp.ndarray  # (levels, size, size) D_l^-1 of the eliminated diagonal blocks
    # (INVERSE_BLOCKS), else their :func:`jfvbeam.dense.lu_factor` LU
    perm: jnp.ndarray  # (levels, size) their row permutations (unused with inverses)
    lower: jnp.ndarray  # (levels, size, size) scaled lower blocks L_l
    G: jnp.ndarray  # (levels, size, size) D_l^-1 U_l
    dr: jnp.ndarray  # (levels, size) row scaling
    dc: jnp.ndarray  # (levels, size) column scaling


def factor(bands) -> BandedLU:
    """Equilibrated block LU: ``D_l = A_l - L_l D_{l-1}^-1 U_{l-1}``, ``G_l = D_l^-1 U_l``."""
    dr, dc = _equilibrate(bands)
    zc = jnp.zeros_like(dc[:1])
    dc_prev = jnp.concatenate([zc, dc[:-1]])
    dc_next = jnp.concatenate([dc[1:], zc])
    A = bands * dr[:, None, :, None] * jnp.stack([dc_prev, dc, dc_next], 1)[:, :, None, :]
    eye = jnp.eye(A.shape[-1])

    def step(G_prev, blk):
        low, diag, up = blk[0], blk[1], blk[2]
        lu = dense.lu_factor(diag - low @ G_prev)
        if INVERSE_BLOCKS:
            inv = dense.lu_solve(lu, eye)
            G = inv @ up
            return G, (inv, lu[1], G)
        G = dense.lu_solve(lu, up)
        return G, (lu[0], lu[1], G)

    _, (inv, perm, G) = jax.lax.scan(step, jnp.zeros_like(A[0, 0]), A)
    return BandedLU(inv, perm, A[:, 0], G, dr, dc)


def solve(f: BandedLU, b):
    """``x`` with ``A x = b``; ``b`` and ``x`` as (levels, size) arrays."""

    def fwd(y_prev, blk):
        inv, perm, low, bl = blk
        rhs = bl - low @ y_prev
        y = inv @ rhs if INVERSE_BLOCKS else dense.lu_solve((inv, perm), rhs)
        return y, y

    _, y = jax.lax.scan(fwd, jnp.zeros_like(b[0]), (f.inv, f.perm, f.lower, f.dr * b))

    def bwd(x_next, blk):
        G, yl = blk
        x = yl - G @ x_next
        return x, x

    _, x = jax.lax.scan(bwd, jnp.zeros_like(b[0]), (f.G, y), reverse=True)
    return f.dc * x


def solve_free(p: BandedPlan, f: BandedLU, b):
    """``x`` (n_free,) with ``A x = b`` for a free-unknown vector ``b`` (n_free,) and the
    factors ``f`` of ``A``; the banded twin of :func:`jfvbeam.newton.solve_equilibrated`."""
    return unpack(p, solve(f, pack(p, b)))


def pack(p: BandedPlan, v):
    """(levels, size) array of the free-unknown vector ``v`` (n_free,)."""
    return (jnp.zeros(p.n_levels * p.size, v.dtype).at[jnp.asarray(p.free_slots)].set(v, unique_indices=True)
            .reshape(p.n_levels, p.size))


def unpack(p: BandedPlan, x):
    """Free-unknown vector (n_free,) of a (levels, size) array."""
    return x.reshape(-1)[jnp.asarray(p.free_slots)]


def to_dense(p: BandedPlan, bands):
    """The free-free matrix (n_free, n_free) of ``bands`` (for tests)."""
    nl, s = p.n_levels, p.size
    D = np.zeros((nl * s, nl * s))
    b = np.asarray(bands)
    for l in range(nl):
        for k, m in ((0, l - 1), (1, l), (2, l + 1)):
            if 0 <= m < nl:
                D[l * s:(l + 1) * s, m * s:(m + 1) * s] = b[l, k]
    fs = p.free_slots
    return D[np.ix_(fs, fs)]
