"""Block-tridiagonal Jacobians for large models: planned in numpy, factorised in JAX.

*Plan* (numpy, from the model's topology, once): the free unknowns are grouped into
vertices, a node's free dofs plus the multipliers of the joints assigned to it (each joint
to the one of its nodes with the fewest multipliers so far, the second on ties, so that a
vertex's constraint rows act on its own dofs).  Beams and joints connect vertices.  A
breadth-first level structure from a pseudo-peripheral vertex of each connected component
(Cuthill-McKee; George & Liu 1979) orders them so that every coupling lies within one level
or between adjacent levels.  Each level is one block of ``size`` unknowns (the largest
level; consecutive narrower ones are merged while they fit, the rest padded with identity
rows), so the free-free Jacobian is block tridiagonal: ``bands`` (levels, 3, size, size) =
(lower, diagonal, upper) blocks of each block row.  Chains have levels of two nodes (12
unknowns) whatever their length; joints closing loops widen the levels they cross.

*Junctions* (trees: blades on a hub on a tower): a vertex whose removal splits the model
in three parts or more would put the branches side by side, three chains in one level of
36 unknowns and 27 times the flops per level.  Such vertices go instead to a *border*
eliminated last (one-way dissection, George 1980): each branch is a chain of 12-unknown
levels ordered from its free end toward the junction, and the border's Schur complement
``S = C - R T^-1 B`` (6 unknowns per junction) is factorised densely.  The plan takes the
border where its flops are fewer (:func:`_cost`).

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

from . import dense, gather

__all__ = ["BandedPlan", "Bordered", "plan", "choose", "assemble", "factor", "solve", "solve_free"]

AUTO_MIN_UNKNOWNS = 120  # "auto": the banded path from this many free unknowns (benchmarks/bench_scaling.py)
# ... and for a factorisation reused over many solves (the time loop's modified Newton),
# whose cost is the solves': the banded solve is a few matrix-vector products per level
# (P6 at N = 4, 59 unknowns: 0.64x the dense path's time per step; P3 at N = 8, 96
# unknowns: 0.76-0.86x; at 24 unknowns 1.04-1.13x; benchmarks/README.md, "solves without
# pivot loops")
AUTO_MIN_UNKNOWNS_REUSED = 48
# consecutive levels are merged into one block while they fit the widest level: a tree's
# single branch ahead of its three side by side takes a third of the levels
MERGE_LEVELS = True


class BandedPlan(NamedTuple):
    """Static layout (numpy): ``slot[u]`` = level * size + position of unknown ``u`` in the
    level, ``n_levels * size + k`` for the k-th border unknown, -1 for unknowns that are
    not free; ``free_slots`` = ``slot[free]``."""

    n_levels: int
    size: int
    slot: np.ndarray  # (n_unknowns,) int32
    free_slots: np.ndarray  # (n_free,) int32
    pad: np.ndarray  # (n_levels, size) bool: padding positions (identity rows)
    n_border: int = 0  # unknowns of the junction vertices, eliminated last (Schur complement)


class Bordered(NamedTuple):
    """Free-free Jacobian of a plan with a border: ``bands`` of the interior
    (levels, 3, size, size), ``col`` (levels, size, b) interior rows x border columns,
    ``row`` (levels, b, size) border rows x interior columns, ``corner`` (b, b)."""

    bands: jnp.ndarray
    col: jnp.ndarray
    row: jnp.ndarray
    corner: jnp.ndarray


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


def _junctions(n, rows, cols):
    """Vertices whose removal splits their connected component into three parts or more
    (articulation points of the vertex graph, Hopcroft-Tarjan, iterative): the hubs and
    tower tops where branches meet."""
    g = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    ptr, nbr = g.indptr, g.indices
    disc = np.full(n, -1, np.int64)
    low = np.zeros(n, np.int64)
    parts = np.zeros(n, np.int64)  # children cut off by the vertex (+1 above, unless a root)
    t = 0
    for root in range(n):
        if disc[root] >= 0:
            continue
        disc[root] = low[root] = t
        t += 1
        stack = [(root, -1, ptr[root])]
        while stack:
            v, parent, i = stack[-1]
            if i < ptr[v + 1]:
                stack[-1] = (v, parent, i + 1)
                w = nbr[i]
                if w == v or w == parent:
                    continue
                if disc[w] < 0:
                    disc[w] = low[w] = t
                    t += 1
                    stack.append((w, v, ptr[w]))
                else:
                    low[v] = min(low[v], disc[w])
            else:
                stack.pop()
                if parent >= 0:
                    low[parent] = min(low[parent], low[v])
                    if low[v] >= disc[parent]:
                        parts[parent] += 1
        parts[root] -= 1  # a root has no part above it
    parts += 1
    return np.flatnonzero(parts >= 3)


def _levels_toward(n, rows, cols, border):
    """Levels of the vertices not in ``border`` with the border's edges removed: in each
    connected component by breadth-first distance from the vertices next to the border,
    reversed, so that elimination runs from the branches' free ends toward the junctions
    (each eliminated block is then held by the part still to come, as a clamp); components
    apart from the border as :func:`_levels`.  Border vertices get -1."""
    inb = np.zeros(n, bool)
    inb[border] = True
    keep = ~inb[rows] & ~inb[cols]
    r, c = rows[keep], cols[keep]
    touch = np.unique(np.where(inb[rows] & ~inb[cols], cols, np.where(inb[cols] & ~inb[rows], rows, -1)))
    touch = touch[touch >= 0]
    # a virtual vertex n next to every vertex touching the border: one breadth-first search
    g = sp.csr_matrix((np.ones(len(r) + 2 * len(touch)), (np.concatenate([r, np.full(len(touch), n), touch]),
                                                          np.concatenate([c, touch, np.full(len(touch), n)]))),
                      shape=(n + 1, n + 1))
    order, pred = breadth_first_order(g, n, directed=False, return_predecessors=True)
    dist = np.full(n + 1, -1, np.int64)
    dist[n] = 0
    for v in order[1:]:
        dist[v] = dist[pred[v]] + 1
    ncomp, comp = connected_components(g[:n, :n], directed=False)
    level = np.full(n, -1, np.int64)
    base = 0
    for k in range(ncomp):
        members = np.flatnonzero((comp == k) & ~inb)
        if not len(members):
            continue
        if np.all(dist[members] > 0):
            d = dist[members]
            level[members] = base + d.max() - d
        else:  # not reached from the border (a component of its own)
            lv, nl = _levels(len(members), *np.nonzero(g[members][:, members]))
            level[members] = base + lv
        base = int(level[members].max()) + 1
    return level, base


def _cost(n_levels, size, n_border):
    """Flops of a factorisation (block LU, the border's columns, its Schur complement)."""
    return 6 * n_levels * size ** 3 + n_levels * (4 * size ** 2 * n_border + 2 * size * n_border ** 2) + n_border ** 3


def _layout(vertex, level_v, n_levels, border_v, nz):
    """Slots of the unknowns: interior ones by level, then vertex, then index (node dofs
    before multipliers), levels merged (:data:`MERGE_LEVELS`); the border's last."""
    in_border = np.isin(vertex, border_v) & (vertex >= 0)
    u = np.flatnonzero((vertex >= 0) & ~in_border)
    lev_u = level_v[vertex[u]]
    order = np.lexsort((u, vertex[u], lev_u))
    u, lev_u = u[order], lev_u[order]
    counts = np.bincount(lev_u, minlength=n_levels)
    size = int(counts.max())
    if MERGE_LEVELS:  # consecutive narrow levels share a block (a branch ahead of a wider part)
        group, g, fill = np.zeros(n_levels, np.int64), 0, 0
        for i, c in enumerate(counts):
            if fill + c > size:
                g, fill = g + 1, 0
            group[i], fill = g, fill + c
        lev_u, n_levels = group[lev_u], int(group[-1]) + 1
        counts = np.bincount(lev_u, minlength=n_levels)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    slot = np.full(nz, -1, np.int64)
    slot[u] = lev_u * size + np.arange(len(u)) - first[lev_u]
    ub = np.flatnonzero(in_border)
    slot[ub] = n_levels * size + np.arange(len(ub))
    pad = np.arange(size)[None, :] >= counts[:, None]
    return int(n_levels), size, slot, pad, len(ub)


def plan(model, free=None, border=None) -> BandedPlan:
    """:class:`BandedPlan` of ``model`` (over ``free``, default its free unknowns).
    ``border``: the junction vertices (:func:`_junctions`) go to a border eliminated last,
    so that each branch is a chain of narrow levels; None: where it costs fewer flops."""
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
    nv, R, C = int(used.sum()), vid[np.concatenate(rows)], vid[np.concatenate(cols)]
    real = np.flatnonzero(used)

    def layout(junction_c):
        if len(junction_c):
            level_c, n_levels = _levels_toward(nv, R, C, junction_c)
        else:
            level_c, n_levels = _levels(nv, R, C)
        level_v = np.where(used, level_c[np.clip(vid, 0, None)], -1)
        return _layout(vertex, level_v, n_levels, real[junction_c], model.n_unknowns)

    best = layout(np.zeros(0, np.int64))
    if border is not False:
        junction_c = _junctions(nv, R, C)
        if len(junction_c):
            other = layout(junction_c)
            if border or _cost(other[0], other[1], other[4]) < _cost(best[0], best[1], best[4]):
                best = other
    n_levels, size, slot, pad, n_border = best
    return BandedPlan(n_levels, size, slot.astype(np.int32), slot[free].astype(np.int32), pad, n_border)


def choose(model, linear_solver="auto", reused=False):
    """The model's :class:`BandedPlan` (cached on it) or None for the dense path:
    ``linear_solver`` "dense", "banded", or "auto" (banded from
    :data:`AUTO_MIN_UNKNOWNS` free unknowns when its block LU's flop count is under half a
    dense one's, a quarter with a border: chains and the trees of
    ``benchmarks/bench_scaling.py`` from about 120 unknowns; from
    :data:`AUTO_MIN_UNKNOWNS_REUSED` when the factors are ``reused`` for many solves)."""
    if linear_solver not in ("auto", "dense", "banded"):
        raise ValueError(f"linear_solver must be 'auto', 'dense' or 'banded', got {linear_solver!r}")
    if linear_solver == "dense":
        return None
    n = len(model.free_dofs)
    if linear_solver == "auto" and n < (AUTO_MIN_UNKNOWNS_REUSED if reused else AUTO_MIN_UNKNOWNS):
        return None
    p = model.cached("banded-plan", lambda mv: plan(mv))
    # a factor 2 margin on the flops (4 with a border: its Schur complement and extra sweeps
    # cost more than their flops; the rigid windmill, 77 unknowns, 1.39e5 of 1.52e5 flops,
    # steps 1.09x slower banded; the elastic one, 149 unknowns, 0.86x)
    margin = 6.0 if p.n_border else 3.0
    if linear_solver == "auto" and _cost(p.n_levels, p.size, p.n_border) > n ** 3 / margin:
        return None
    return p


def identity(p: BandedPlan):
    """The identity in the plan's layout (a placeholder factorisation's input)."""
    z = jnp.zeros((p.n_levels, 1, p.size, p.size))
    bands = jnp.concatenate([z, z + jnp.eye(p.size), z], 1)
    if not p.n_border:
        return bands
    b = p.n_border
    return Bordered(bands, jnp.zeros((p.n_levels, p.size, b)), jnp.zeros((p.n_levels, b, p.size)), jnp.eye(b))


def check_pattern(p: BandedPlan, idx: np.ndarray, what="term"):
    """Raise if the index array ``idx`` (E, k) couples interior unknowns more than one
    level apart (the border couples with any)."""
    s = p.slot[np.asarray(idx)]
    inner = (s >= 0) & (s < p.n_levels * p.size)
    lev = np.where(inner, s // p.size, -1)
    lo = np.where(inner, lev, np.iinfo(np.int32).max).min(axis=1)
    hi = lev.max(axis=1)
    if np.any((hi >= 0) & (hi - lo > 1)):
        raise ValueError(f"banded plan: a {what} couples unknowns more than one level apart "
                         "(its pattern is not in the model's beams and joints); use linear_solver='dense'")


def _offsets(p: BandedPlan):
    """Where the border's columns, its rows and its corner start in the flat concatenation
    of the Jacobian's parts (the bands first), and its total size."""
    n_in, b = p.n_levels * p.size, p.n_border
    o_col = p.n_levels * 3 * p.size * p.size
    return o_col, o_col + n_in * b, o_col + 2 * n_in * b, o_col + 2 * n_in * b + b * b


def _positions(p: BandedPlan, r, c):
    """Flat positions of entries (r, c) (slots) in the concatenation of the bands, the
    border's columns, its rows and its corner; the total size where not free."""
    s, b = p.size, p.n_border
    n_in = p.n_levels * s
    o_col, o_row, o_corner, total = _offsets(p)
    lr, lc = r // s, c // s
    band = ((lr * 3 + (lc - lr + 1)) * s + r % s) * s + c % s
    rin, cin = r < n_in, c < n_in
    f = np.where(rin & cin, band,
                 np.where(rin, o_col + r * b + (c - n_in),
                          np.where(cin, o_row + (lc * b + (r - n_in)) * s + c % s, o_corner + (r - n_in) * b + (c - n_in))))
    return np.where((r >= 0) & (c >= 0), f, total)


def assemble(p: BandedPlan, blocks):
    """Bands (levels, 3, size, size) of the free-free Jacobian from ``blocks`` (a
    :class:`Bordered` where the plan has a border), each with
    ``idx`` (E, k) numpy, ``values`` (m,) element Jacobian entries and ``pos`` (m,) their
    positions in the (E, k, k) layout (None: that layout; -1: padding) (an
    :class:`~jfvbeam.assembly.ElementJacobians`); unknowns not free are dropped."""
    nl, s, b = p.n_levels, p.size, p.n_border
    o_col, o_row, o_corner, total = _offsets(p)
    where = []
    for blk in blocks:
        check_pattern(p, blk.idx)
        sl = p.slot[np.asarray(blk.idx)]  # (E, k)
        f = _positions(p, sl[:, :, None], sl[:, None, :]).reshape(-1)
        if blk.pos is not None:
            f = np.where(blk.pos >= 0, f[blk.pos], total)
        where.append(f)
    flat = (gather.add_at(total, np.concatenate(where), jnp.concatenate([blk.values for blk in blocks])) if blocks
            else jnp.zeros(total))
    bands = flat[:o_col].reshape(nl, 3, s, s)
    eye = jnp.asarray(p.pad, bands.dtype)[:, :, None] * jnp.eye(s)
    bands = jnp.concatenate([bands[:, :1], (bands[:, 1] + eye)[:, None], bands[:, 2:]], 1)
    if not b:
        return bands
    return Bordered(bands, flat[o_col:o_row].reshape(nl, s, b), flat[o_row:o_corner].reshape(nl, b, s),
                    flat[o_corner:].reshape(b, b))


def _equilibrate(bands, col=None, row=None, corner=None):
    """Row and column scalings (levels, size) balancing the block-tridiagonal matrix (and
    (b,) ones of its border where ``col``, ``row``, ``corner`` are given).

    The rule of :func:`jfvbeam.newton.equilibrate` (rows by their largest entry, then
    columns), computed on the band layout."""
    inv = lambda m: jnp.where(m > 0, 1.0 / jnp.where(m > 0, m, 1.0), 1.0)  # noqa: E731
    a = jnp.abs(bands)
    m = jnp.max(a, axis=(1, 3))
    if col is not None:
        m = jnp.maximum(m, jnp.max(jnp.abs(col), axis=2))
        dr_b = inv(jnp.maximum(jnp.max(jnp.abs(row), axis=(0, 2)), jnp.max(jnp.abs(corner), axis=1)))
    dr = inv(m)
    a = a * dr[:, None, :, None]
    col_diag = jnp.max(a[:, 1], axis=1)
    z = jnp.zeros_like(col_diag[:1])
    col_up = jnp.concatenate([z, jnp.max(a[:-1, 2], axis=1)])  # rows of level l-1, columns of level l
    col_low = jnp.concatenate([jnp.max(a[1:, 0], axis=1), z])  # rows of level l+1, columns of level l
    m = jnp.maximum(col_diag, jnp.maximum(col_up, col_low))
    if col is None:
        return dr, inv(m)
    m = jnp.maximum(m, jnp.max(jnp.abs(row) * dr_b[None, :, None], axis=1))
    dc_b = inv(jnp.maximum(jnp.max(jnp.abs(col) * dr[:, :, None], axis=(0, 1)),
                           jnp.max(jnp.abs(corner) * dr_b[:, None], axis=0)))
    return dr, inv(m), dr_b, dc_b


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


class BorderedLU(NamedTuple):
    inner: BandedLU  # block LU of the equilibrated interior T
    cols: jnp.ndarray  # (levels, size, b) X = T^-1 B (equilibrated border columns)
    row: jnp.ndarray  # (levels, b, size) the equilibrated border rows R
    schur: tuple  # dense.lu_factor of the Schur complement S = C - R X
    dr: jnp.ndarray  # (levels, size) interior row scaling
    dc: jnp.ndarray  # (levels, size) interior column scaling
    dr_b: jnp.ndarray  # (b,) border row scaling
    dc_b: jnp.ndarray  # (b,) border column scaling


def factor(J):
    """Equilibrated block LU of bands: ``D_l = A_l - L_l D_{l-1}^-1 U_{l-1}``, ``G_l =
    D_l^-1 U_l``; of a :class:`Bordered` matrix (equilibrated as a whole) also the Schur
    complement of its border, ``S = C - R T^-1 B``, by a dense LU."""
    if not isinstance(J, Bordered):
        return _factor_bands(J)
    dr, dc, dr_b, dc_b = _equilibrate(*J)
    inner = _factor_bands(_scaled(J.bands, dr, dc))  # balanced again inside, without the border
    col = J.col * dr[:, :, None] * dc_b
    row = J.row * dr_b[None, :, None] * dc[:, None, :]
    X = solve(inner, col)
    S = J.corner * dr_b[:, None] * dc_b[None, :] - jnp.einsum("lbs,lsc->bc", row, X)
    return BorderedLU(inner, X, row, dense.lu_factor(S), dr, dc, dr_b, dc_b)


def identity_factors(p: BandedPlan):
    """:func:`factor` of :func:`identity` in closed form, without its elimination loop
    (a placeholder that the time step would otherwise compile a factorisation for)."""
    L, s = p.n_levels, p.size
    eye, zero, one = jnp.broadcast_to(jnp.eye(s), (L, s, s)), jnp.zeros((L, s, s)), jnp.ones((L, s))
    inner = BandedLU(eye, jnp.broadcast_to(jnp.arange(s, dtype=jnp.int32), (L, s)), zero, zero, one, one)
    if not p.n_border:
        return inner
    b = p.n_border
    return BorderedLU(inner, jnp.zeros((L, s, b)), jnp.zeros((L, b, s)), dense.identity_factors(b), one, one,
                      jnp.ones(b), jnp.ones(b))


def _scaled(bands, dr, dc):
    """``diag(dr) A diag(dc)`` on the band layout."""
    zc = jnp.zeros_like(dc[:1])
    cols = jnp.stack([jnp.concatenate([zc, dc[:-1]]), dc, jnp.concatenate([dc[1:], zc])], 1)
    return bands * dr[:, None, :, None] * cols[:, :, None, :]


def _factor_bands(bands) -> BandedLU:
    """Equilibrated block LU: ``D_l = A_l - L_l D_{l-1}^-1 U_{l-1}``, ``G_l = D_l^-1 U_l``."""
    dr, dc = _equilibrate(bands)
    A = _scaled(bands, dr, dc)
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
    """``x`` with ``A x = b``; ``b`` and ``x`` as (levels, size) arrays, or (levels,
    size, k) for k right-hand sides."""
    sc = (lambda d: d[..., None]) if b.ndim == 3 else (lambda d: d)  # noqa: E731

    def fwd(y_prev, blk):
        inv, perm, low, bl = blk
        rhs = bl - low @ y_prev
        y = inv @ rhs if INVERSE_BLOCKS else dense.lu_solve((inv, perm), rhs)
        return y, y

    _, y = jax.lax.scan(fwd, jnp.zeros_like(b[0]), (f.inv, f.perm, f.lower, sc(f.dr) * b))

    def bwd(x_next, blk):
        G, yl = blk
        x = yl - G @ x_next
        return x, x

    _, x = jax.lax.scan(bwd, jnp.zeros_like(b[0]), (f.G, y), reverse=True)
    return sc(f.dc) * x


def solve_free(p: BandedPlan, f, b):
    """``x`` (n_free,) with ``A x = b`` for a free-unknown vector ``b`` (n_free,) and the
    factors ``f`` of ``A``; the banded twin of :func:`jfvbeam.newton.solve_equilibrated`."""
    v = pack(p, b)
    n_in = p.n_levels * p.size
    if not p.n_border:
        return unpack(p, solve(f, v[:n_in].reshape(p.n_levels, p.size)))
    y = solve(f.inner, f.dr * v[:n_in].reshape(p.n_levels, p.size))
    xb = dense.lu_solve(f.schur, f.dr_b * v[n_in:] - jnp.einsum("lbs,ls->b", f.row, y))
    x = f.dc * (y - jnp.einsum("lsb,b->ls", f.cols, xb))
    return unpack(p, jnp.concatenate([x.reshape(-1), f.dc_b * xb]))


def pack(p: BandedPlan, v):
    """Slot vector (levels * size + border,) of the free-unknown vector ``v`` (n_free,)."""
    return gather.put(p.n_levels * p.size + p.n_border, p.free_slots, v)


def unpack(p: BandedPlan, x):
    """Free-unknown vector (n_free,) of a slot vector or a (levels, size) array."""
    return x.reshape(-1)[jnp.asarray(p.free_slots)]


def to_dense(p: BandedPlan, J):
    """The free-free matrix (n_free, n_free) of bands or a :class:`Bordered` ``J`` (for tests)."""
    nl, s, nb = p.n_levels, p.size, p.n_border
    n_in = nl * s
    D = np.zeros((n_in + nb, n_in + nb))
    b = np.asarray(J.bands if nb else J)
    for l in range(nl):
        for k, m in ((0, l - 1), (1, l), (2, l + 1)):
            if 0 <= m < nl:
                D[l * s:(l + 1) * s, m * s:(m + 1) * s] = b[l, k]
    if nb:
        D[:n_in, n_in:] = np.asarray(J.col).reshape(n_in, nb)
        D[n_in:, :n_in] = np.moveaxis(np.asarray(J.row), 1, 0).reshape(nb, n_in)
        D[n_in:, n_in:] = np.asarray(J.corner)
    fs = p.free_slots
    return D[np.ix_(fs, fs)]
