"""Model builder: validated input -> static topology (:class:`Model`) + traced :class:`Params`.

The :class:`Model` holds what fixes shapes and code paths (node and element counts,
connectivity, which element kinds exist, which dofs are constrained), as plain Python and
numpy data that is never traced.  :class:`Params` holds everything one may differentiate or
batch (geometry, section laws, offsets, loads) as a pytree of arrays, so changing a value
never recompiles.  Units are SI; positions and loads are in the global frame unless stated.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from .elements.beam3 import DN_EVAL, XI, shape, shape_deriv
from .errors import ModelError
from .sections import Section

__all__ = ["ModelBuilder", "Model", "Params", "NodeParams", "BeamParams", "LoadParams"]


class NodeParams(NamedTuple):
    position: jnp.ndarray  # (N, 3) initial node positions, m
    orientation: jnp.ndarray  # (N, 3, 3) initial node frames (columns = node axes, global)


class BeamParams(NamedTuple):
    stiffness: jnp.ndarray  # (E, 2, 6, 6) section stiffness at the evaluation points
    offset: jnp.ndarray  # (E, 3, 3) node-to-reference-point offsets, node frames, m
    orientation: jnp.ndarray  # (E, 2, 3, 3) initial section frames at the evaluation points
    prestress: jnp.ndarray  # (E, 2, 6) prestress theta~_pre, section frame, N and N m


class LoadParams(NamedTuple):
    dead: jnp.ndarray  # (nd, 6) force (N) and couple (N m), global frame
    follower: jnp.ndarray  # (nf, 6) force and couple in the node frame
    distributed: jnp.ndarray  # (nq, 6) per unit initial length, global frame


class Params(NamedTuple):
    nodes: NodeParams
    beams: BeamParams
    loads: LoadParams


@dataclass(frozen=True, eq=False)
class Model:
    """Static topology of a built model (never traced).

    Index arrays refer to node / beam order as given to the builder.
    """

    node_ids: tuple
    beam_ids: tuple
    beam_nodes: np.ndarray  # (E, 3) node indices
    clamped_nodes: np.ndarray  # (nc,) node indices with all six dofs fixed
    dead_nodes: np.ndarray  # (nd,) node index of each dead nodal load
    follower_nodes: np.ndarray  # (nf,)
    distributed_beams: np.ndarray  # (nq,) beam index of each distributed load
    load_ids: dict  # name -> ("dead"|"follower"|"distributed", row)
    length_scale: float  # model extent, m (scales convergence tests)
    beam_arclength: np.ndarray  # (E, 2) arc length of the evaluation points from the beam line start
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def n_nodes(self):
        return len(self.node_ids)

    @property
    def n_beams(self):
        return len(self.beam_ids)

    @property
    def free_dofs(self):
        """Indices (into the 6 N nodal dofs) of the unknowns not fixed by clamps."""
        fixed = np.zeros((self.n_nodes, 6), bool)
        fixed[self.clamped_nodes] = True
        return np.flatnonzero(~fixed.ravel())

    def node(self, node_id):
        """Index of a node id."""
        try:
            return self.node_ids.index(node_id)
        except ValueError:
            raise KeyError(f"unknown node {node_id!r}") from None

    def beam(self, beam_id):
        try:
            return self.beam_ids.index(beam_id)
        except ValueError:
            raise KeyError(f"unknown beam {beam_id!r}") from None


def _vec(v, n, what):
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (n,):
        raise ModelError(f"{what}: expected {n} numbers, got {np.shape(v)}")
    if not np.all(np.isfinite(a)):
        raise ModelError(f"{what}: contains non-finite values {a.tolist()}")
    return a


def _rotation(R, what):
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise ModelError(f"{what}: expected a finite 3x3 rotation matrix")
    if np.max(np.abs(R.T @ R - np.eye(3))) > 1e-9 or np.linalg.det(R) < 0:
        raise ModelError(f"{what}: is not a proper orthonormal rotation matrix")
    return R


def _align_frame(R_node, t):
    """Frame obtained by the smallest rotation that carries the node's e1 onto ``t``."""
    e1 = R_node[:, 0]
    t = t / np.linalg.norm(t)
    v = np.cross(e1, t)
    c = float(e1 @ t)
    if c < -1 + 1e-12:  # opposite: rotate by pi about the node's e3
        Q = 2 * np.outer(R_node[:, 2], R_node[:, 2]) - np.eye(3)
    else:
        vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
        Q = np.eye(3) + vx + vx @ vx / (1 + c)
    return Q @ R_node


class ModelBuilder:
    """Collects nodes, beams, constraints and loads; :meth:`build` validates them.

    Every item is named by a hashable id; errors name the offending id.
    """

    def __init__(self):
        self._nodes = {}
        self._beams = {}
        self._clamps = []
        self._loads = {}

    # -- nodes ---------------------------------------------------------------------
    def add_node(self, node_id, position, orientation=None):
        """A structural node at ``position`` (m, global) with frame ``orientation`` (3x3).

        The columns of ``orientation`` are the node axes in the global frame (default I).
        """
        if node_id in self._nodes:
            raise ModelError(f"node {node_id!r}: duplicate node id")
        x = _vec(position, 3, f"node {node_id!r} position")
        R = np.eye(3) if orientation is None else _rotation(orientation, f"node {node_id!r} orientation")
        self._nodes[node_id] = (x, R)
        return node_id

    # -- beams ---------------------------------------------------------------------
    def add_beam(self, beam_id, nodes, section, section_II=None, offsets=None, orientation=None):
        """A three-node finite-volume beam.

        ``nodes``: three node ids (ends and middle, in order).  ``section``: a
        :class:`~jfvbeam.sections.Section` for both evaluation points, or for point I with
        ``section_II`` for point II.  ``offsets``: (3, 3) offsets ``f_i`` from node to
        reference point, node frames (m).  ``orientation``: section frame(s) at the
        evaluation points, a 3x3 matrix or a (2, 3, 3) array (columns ``e1 e2 e3``,
        global); default: the middle node's frame turned by the smallest rotation that
        puts its ``e1`` along the reference line's tangent.
        """
        if beam_id in self._beams:
            raise ModelError(f"beam {beam_id!r}: duplicate beam id")
        nodes = tuple(nodes)
        if len(nodes) != 3:
            raise ModelError(f"beam {beam_id!r}: needs exactly 3 nodes, got {len(nodes)}")
        if len(set(nodes)) != 3:
            raise ModelError(f"beam {beam_id!r}: nodes {nodes} are not distinct")
        secs = []
        for k, s in enumerate((section, section_II if section_II is not None else section)):
            if not isinstance(s, Section):
                s = Section(np.asarray(s, dtype=float))
            secs.append(s.validated(f"beam {beam_id!r} evaluation point {'I' if k == 0 else 'II'}"))
        f = np.zeros((3, 3)) if offsets is None else np.asarray(offsets, dtype=float)
        if f.shape != (3, 3) or not np.all(np.isfinite(f)):
            raise ModelError(f"beam {beam_id!r}: offsets must be a finite (3, 3) array")
        if orientation is not None:
            o = np.asarray(orientation, dtype=float)
            o = np.broadcast_to(o, (2, 3, 3)) if o.shape == (3, 3) else o
            if o.shape != (2, 3, 3):
                raise ModelError(f"beam {beam_id!r}: orientation must be (3, 3) or (2, 3, 3)")
            orientation = np.stack([_rotation(o[k], f"beam {beam_id!r} orientation {k}") for k in range(2)])
        self._beams[beam_id] = dict(nodes=nodes, sections=secs, offsets=f, orientation=orientation)
        return beam_id

    def add_beam_line(self, prefix, start, end, n_elements, section, first_node=None, orientation=None):
        """Straight line of ``n_elements`` equal beams from ``start`` to ``end`` (2n+1 nodes).

        Node ids are ``(prefix, k)`` for k = 0..2n, beams ``(prefix, "beam", j)``; an
        existing ``first_node`` id replaces node 0.  Returns the list of node ids.
        """
        if int(n_elements) < 1:
            raise ModelError(f"beam line {prefix!r}: n_elements must be >= 1, got {n_elements}")
        start, end = _vec(start, 3, f"beam line {prefix!r} start"), _vec(end, 3, f"beam line {prefix!r} end")
        n = 2 * int(n_elements)
        ids = []
        for k in range(n + 1):
            if k == 0 and first_node is not None:
                ids.append(first_node)
                continue
            ids.append(self.add_node((prefix, k), start + (end - start) * k / n, orientation))
        for j in range(int(n_elements)):
            self.add_beam((prefix, "beam", j), ids[2 * j : 2 * j + 3], section)
        return ids

    # -- constraints and loads -----------------------------------------------------
    def add_clamp(self, node_id):
        """Fix all six dofs of a node at its initial position and orientation."""
        if node_id in self._clamps:
            raise ModelError(f"clamp on node {node_id!r}: node is already clamped")
        self._clamps.append(node_id)
        return node_id

    def add_force(self, node_id, force=(0.0, 0.0, 0.0), couple=(0.0, 0.0, 0.0), follower=False, load_id=None):
        """Concentrated force (N) and couple (N m) on a node.

        Dead loads are in the global frame; follower loads in the node frame (they
        rotate with the node).  Returns the load id (for :meth:`Params` updates).
        """
        load_id = load_id if load_id is not None else ("force", len(self._loads))
        if load_id in self._loads:
            raise ModelError(f"load {load_id!r}: duplicate load id")
        val = np.concatenate([_vec(force, 3, f"load {load_id!r} force"), _vec(couple, 3, f"load {load_id!r} couple")])
        self._loads[load_id] = ("follower" if follower else "dead", node_id, val)
        return load_id

    def add_distributed_load(self, beam_id, force=(0.0, 0.0, 0.0), couple=(0.0, 0.0, 0.0), load_id=None):
        """Dead distributed force (N/m) and couple (N m/m) per unit initial length on a beam."""
        load_id = load_id if load_id is not None else ("distributed", len(self._loads))
        if load_id in self._loads:
            raise ModelError(f"load {load_id!r}: duplicate load id")
        val = np.concatenate([_vec(force, 3, f"load {load_id!r} force"), _vec(couple, 3, f"load {load_id!r} couple")])
        self._loads[load_id] = ("distributed", beam_id, val)
        return load_id

    # -- build ---------------------------------------------------------------------
    def build(self):
        """Validate everything and return ``(Model, Params)``."""
        if not self._nodes:
            raise ModelError("model has no nodes")
        node_ids = tuple(self._nodes)
        index = {n: i for i, n in enumerate(node_ids)}

        def idx(nid, what):
            if nid not in index:
                raise ModelError(f"{what}: unknown node {nid!r}")
            return index[nid]

        X = np.stack([self._nodes[n][0] for n in node_ids])
        Rn = np.stack([self._nodes[n][1] for n in node_ids])
        scale = float(max(np.ptp(X, axis=0).max(), 1e-300))

        beam_ids = tuple(self._beams)
        conn, D, F, O, arclen = [], [], [], [], []
        s_line = {}
        for b in beam_ids:
            spec = self._beams[b]
            c = [idx(n, f"beam {b!r}") for n in spec["nodes"]]
            x, R, f = X[c], Rn[c], spec["offsets"]
            p = x + np.einsum("kij,kj->ki", R, f)
            chord = p[2] - p[0]
            L = np.linalg.norm(chord)
            if L <= 1e-12 * scale:
                raise ModelError(f"beam {b!r}: zero length (end points coincide)")
            for i in range(3):
                for j in range(i + 1, 3):
                    if np.linalg.norm(p[i] - p[j]) <= 1e-9 * L:
                        raise ModelError(f"beam {b!r}: nodes {spec['nodes'][i]!r} and {spec['nodes'][j]!r} coincide")
            xi_chk = np.array([-1.0, XI[0], 0.0, XI[1], 1.0])
            dp = shape_deriv(xi_chk) @ p
            proj = dp @ chord / L
            jac = np.linalg.norm(dp, axis=1)
            if np.any(proj <= 0.05 * jac) or jac.max() > 10 * jac.min():
                raise ModelError(
                    f"beam {b!r}: degenerate geometry (middle node {spec['nodes'][1]!r} is not between the end "
                    f"nodes, or the element folds back on itself)"
                )
            dpe = DN_EVAL @ p
            if spec["orientation"] is None:
                o = np.stack([_align_frame(R[1], dpe[k]) for k in range(2)])
            else:
                o = spec["orientation"]
            # arc length of the evaluation points from xi=-1 (Gauss quadrature of |p'|)
            gx, gw = np.polynomial.legendre.leggauss(8)
            sJ = []
            for xe in XI:
                xx = 0.5 * (xe + 1) * gx + 0.5 * (xe - 1)
                sJ.append(0.5 * (xe + 1) * gw @ np.linalg.norm(shape_deriv(xx) @ p, axis=1))
            xx = gx
            Lb = gw @ np.linalg.norm(shape_deriv(xx) @ p, axis=1)
            s0 = s_line.get(spec["nodes"][0], 0.0)
            s_line[spec["nodes"][2]] = s0 + Lb
            arclen.append(s0 + np.array(sJ))
            conn.append(c)
            D.append(np.stack([s.stiffness for s in spec["sections"]]))
            F.append(f)
            O.append(o)

        clamped = []
        for n in self._clamps:
            clamped.append(idx(n, "clamp"))

        dead_n, dead_v, fol_n, fol_v, dist_b, dist_v, load_ids = [], [], [], [], [], [], {}
        for lid, (kind, target, val) in self._loads.items():
            if kind == "distributed":
                if target not in self._beams:
                    raise ModelError(f"load {lid!r}: unknown beam {target!r}")
                load_ids[lid] = (kind, len(dist_b))
                dist_b.append(beam_ids.index(target))
                dist_v.append(val)
            elif kind == "dead":
                load_ids[lid] = (kind, len(dead_n))
                dead_n.append(idx(target, f"load {lid!r}"))
                dead_v.append(val)
            else:
                load_ids[lid] = (kind, len(fol_n))
                fol_n.append(idx(target, f"load {lid!r}"))
                fol_v.append(val)

        # every connected piece of structure must be held by a constraint
        parent = list(range(len(node_ids)))

        def find(i):
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for c in conn:
            for k in (1, 2):
                parent[find(c[k])] = find(c[0])
        connected = np.zeros(len(node_ids), bool)
        for c in conn:
            connected[c] = True
        for i, n in enumerate(node_ids):
            if not connected[i] and i not in clamped:
                raise ModelError(f"node {n!r}: is not connected to any element or constraint")
        if not clamped:
            raise ModelError("the structure has no constraint: add a clamp (it would move freely as a rigid body)")
        held = {find(i) for i in clamped}
        for i, n in enumerate(node_ids):
            if find(i) not in held:
                raise ModelError(f"node {n!r}: belongs to a part of the structure with no constraint")

        E = len(beam_ids)
        z66 = np.zeros((0, 6))
        model = Model(
            node_ids=node_ids,
            beam_ids=beam_ids,
            beam_nodes=np.array(conn, dtype=np.int32).reshape(E, 3),
            clamped_nodes=np.array(clamped, dtype=np.int32),
            dead_nodes=np.array(dead_n, dtype=np.int32),
            follower_nodes=np.array(fol_n, dtype=np.int32),
            distributed_beams=np.array(dist_b, dtype=np.int32),
            load_ids=load_ids,
            length_scale=scale,
            beam_arclength=np.array(arclen).reshape(E, 2),
        )
        params = Params(
            nodes=NodeParams(jnp.asarray(X), jnp.asarray(Rn)),
            beams=BeamParams(
                stiffness=jnp.asarray(np.array(D).reshape(E, 2, 6, 6)),
                offset=jnp.asarray(np.array(F).reshape(E, 3, 3)),
                orientation=jnp.asarray(np.array(O).reshape(E, 2, 3, 3)),
                prestress=jnp.zeros((E, 2, 6)),
            ),
            loads=LoadParams(
                dead=jnp.asarray(np.array(dead_v).reshape(-1, 6) if dead_v else z66),
                follower=jnp.asarray(np.array(fol_v).reshape(-1, 6) if fol_v else z66),
                distributed=jnp.asarray(np.array(dist_v).reshape(-1, 6) if dist_v else z66),
            ),
        )
        return model, params


def set_load(model: Model, params: Params, load_id, force=None, couple=None) -> Params:
    """Return ``params`` with load ``load_id``'s force and/or couple replaced (traced-safe)."""
    kind, row = model.load_ids[load_id]
    arr = getattr(params.loads, kind)
    if force is not None:
        arr = arr.at[row, :3].set(jnp.asarray(force, dtype=float))
    if couple is not None:
        arr = arr.at[row, 3:].set(jnp.asarray(couple, dtype=float))
    return params._replace(loads=params.loads._replace(**{kind: arr}))


def scale_loads(params: Params, factor) -> Params:
    """All loads multiplied by ``factor``."""
    return params._replace(loads=LoadParams(*(factor * a for a in params.loads)))
