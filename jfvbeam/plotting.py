"""Matplotlib figures of models and results (each function returns the Figure; none calls
``show``).  SI units on the axes; positions and vectors in the global frame, internal
forces in the section frame.

* :func:`deformed_shape` — 3D beam lines (deformed and reference) with node triads;
* :func:`internal_forces` — N, T2, T3, Mt, M2, M3 against the arc length;
* :func:`time_history` — a node quantity against time; :func:`energies`;
* :func:`section_history` — the internal forces at one evaluation point against time;
* :func:`hub_path` — a node's path in a plane;
* :func:`mode_shape` — 3D mode shape over its reference configuration;
* :func:`campbell`, :func:`random_response` — the Campbell and PSD plots of
  :mod:`jfvbeam.analyses.campbell` / :mod:`jfvbeam.analyses.random_response`.

matplotlib is an optional dependency (``pip install matplotlib``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["deformed_shape", "internal_forces", "time_history", "section_history", "energies", "hub_path", "mode_shape", "campbell",
           "random_response", "plot_campbell", "plot_random_response"]

TRIAD_COLOURS = ("tab:red", "tab:green", "tab:blue")  # e1, e2, e3


def _plt():
    try:
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover
        raise ImportError('jfvbeam.plotting needs matplotlib: pip install matplotlib (or "jfvbeam[dev]")') from e
    return plt


def _axes3d(ax):
    plt = _plt()
    if ax is None:
        fig = plt.figure(figsize=(7, 6))
        ax = fig.add_subplot(projection="3d")
    return ax.figure, ax


def _configuration(model, obj, time_index=-1):
    """(x (N, 3), R (N, 3, 3), x0 (N, 3) or None) of a StaticSolution, Simulation (at
    ``time_index``), State or Params (reference configuration)."""
    from .analyses.dynamic import Simulation
    from .model import Params
    from .results import StaticSolution
    from .state import State

    if isinstance(obj, StaticSolution):
        x = np.asarray(obj.position)
        return x, np.asarray(obj.rotation), x - np.asarray(obj.displacement)
    if isinstance(obj, Simulation):
        return obj.position[time_index], obj.rotation[time_index], obj.position[0]
    if isinstance(obj, State):
        return np.asarray(obj.x), np.asarray(obj.R), None
    if isinstance(obj, Params):
        x = np.asarray(obj.nodes.position)
        return x, np.asarray(obj.nodes.orientation), x
    raise TypeError(f"expected a StaticSolution, Simulation, State or Params, got {type(obj).__name__}")


def _equal_3d(ax, pts):
    lo, hi = pts.min(0), pts.max(0)
    c, r = 0.5 * (lo + hi), 0.5 * max(float(np.max(hi - lo)), 1e-12)
    ax.set(xlim=(c[0] - r, c[0] + r), ylim=(c[1] - r, c[1] + r), zlim=(c[2] - r, c[2] + r))
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")


def _draw_lines(ax, model, x, **kw):
    """One line per beam through its three nodes, one marker line for nodes in no beam."""
    lines = []
    for e in range(model.n_beams):
        p = x[model.beam_nodes[e]]
        lines += ax.plot(p[:, 0], p[:, 1], p[:, 2], **kw)
    alone = np.setdiff1d(np.arange(model.n_nodes), np.asarray(model.beam_nodes).ravel())
    if alone.size:
        kw2 = {k: v for k, v in kw.items() if k not in ("ls", "linestyle", "label")}
        lines += ax.plot(x[alone, 0], x[alone, 1], x[alone, 2], "o", **kw2)
    return lines


def _draw_triads(ax, x, R, length):
    for j, col in enumerate(TRIAD_COLOURS):
        ax.quiver(x[:, 0], x[:, 1], x[:, 2], R[:, 0, j], R[:, 1, j], R[:, 2, j], length=length, color=col,
                  linewidth=0.8, normalize=False)


def deformed_shape(model, solution_or_state, ax=None, triads=True, scale=1.0, *, time_index=-1, reference=True,
                   triad_length=None, title=None):
    """3D view of the beam lines in a configuration, with the node triads.

    ``solution_or_state``: a :class:`~jfvbeam.StaticSolution`, a
    :class:`~jfvbeam.Simulation` (at ``time_index``), a :class:`~jfvbeam.State` or
    :class:`~jfvbeam.Params` (the reference configuration).  Each beam is one line through
    its three nodes (solid); nodes in no beam are markers.  ``scale`` magnifies the
    displacements from the initial configuration (not the rotations: triads are drawn
    with the actual node frames, e1 red, e2 green, e3 blue, of length ``triad_length``,
    default 5 % of the model extent); ``reference`` also draws the initial configuration
    (dashed grey) when it is known.  Returns the Figure.
    """
    x, R, x0 = _configuration(model, solution_or_state, time_index)
    if scale != 1.0:
        if x0 is None:
            raise ValueError("deformed_shape: scale != 1 needs the initial configuration (a State has none)")
        x = x0 + scale * (x - x0)
    fig, ax = _axes3d(ax)
    pts = [x]
    if reference and x0 is not None:
        _draw_lines(ax, model, x0, color="0.6", ls="--", lw=0.8)
        pts.append(x0)
    _draw_lines(ax, model, x, color="k", lw=1.5)
    if triads:
        L = 0.05 * model.length_scale if triad_length is None else triad_length
        _draw_triads(ax, x, R, L)
    _equal_3d(ax, np.concatenate(pts))
    ax.set_title(title if title is not None else ("deformed shape" + (f" (x{scale:g})" if scale != 1.0 else "")))
    return fig


_FORCE_LABELS = (("N", "N"), ("T2", "N"), ("T3", "N"), ("Mt", "N m"), ("M2", "N m"), ("M3", "N m"))


def _chains(s):
    """Split beam order into runs whose arc lengths increase (one run per line of beams)."""
    starts = [0] + [e for e in range(1, s.shape[0]) if s[e, 0] < s[e - 1, 1]]
    return [np.arange(a, b) for a, b in zip(starts, starts[1:] + [s.shape[0]])]


def internal_forces(solution, time_index=-1, *, model=None, frame="local", marker="o"):
    """Internal forces and moments at the beam evaluation points against their initial
    arc length (m): six panels N, T2, T3 (N) and Mt, M2, M3 (N m), section frame
    (``frame="global"``: x, y, z components of the force and moment instead).

    ``solution``: a :class:`~jfvbeam.StaticSolution`, or a :class:`~jfvbeam.Simulation`
    at ``time_index``.  One line per line of beams (a new line starts where the arc
    length falls back), through the points in beam order.  Returns the Figure.
    """
    from .analyses.dynamic import Simulation

    plt = _plt()
    if isinstance(solution, Simulation):
        s = np.asarray(solution.model.beam_arclength)
        k = time_index
        if frame == "local":
            F, M = solution.section_force_local[k], solution.section_moment_local[k]
        else:
            F, M = solution.section_force[k], solution.section_moment[k]
        what = f"t = {solution.time[k]:.4g} s"
    else:
        sec = solution.sections
        if sec is None:
            raise ValueError("internal_forces: the solution has no beams")
        s = np.asarray(sec.arclength)
        F, M = (sec.force_local, sec.moment_local) if frame == "local" else (sec.force, sec.moment)
        what = "static"
    if frame not in ("local", "global"):
        raise ValueError(f"frame must be 'local' or 'global', got {frame!r}")
    theta = np.concatenate([F, M], -1)  # (E, 2, 6)
    names = _FORCE_LABELS if frame == "local" else tuple(
        (f"{q}{c}", u) for q, u in (("F", "N"), ("M", "N m")) for c in "xyz")
    fig, axes = plt.subplots(3, 2, figsize=(9, 7), sharex=True)
    for j, ax in enumerate(axes.T.ravel()):  # forces in the left column, moments in the right
        for run in _chains(s):
            ax.plot(s[run].ravel(), theta[run, :, j].ravel(), marker=marker, ms=3, lw=1)
        ax.set_ylabel(f"{names[j][0]} [{names[j][1]}]")
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("arc length [m]")
    fig.suptitle(f"internal forces ({'section' if frame == 'local' else 'global'} frame, {what})")
    return fig


_QUANTITIES = {
    "position": ("position", "m", ("x", "y", "z")),
    "displacement": ("displacement", "m", ("x", "y", "z")),
    "velocity": ("velocity", "m/s", ("x", "y", "z")),
    "angular_velocity": ("angular velocity", "rad/s", ("x", "y", "z")),
    "rotation_vector": ("rotation vector from the initial frame", "rad", ("x", "y", "z")),
    "euler123": ("Euler 1-2-3 angles", "rad", ("1", "2", "3")),
}


def node_quantity(sim, node, quantity):
    """(T, 3) history of a node quantity: position, displacement (from t = 0), velocity,
    angular_velocity (global), rotation_vector (from the initial frame), euler123 (rad)."""
    i = sim.model.node(node)
    if quantity == "position":
        return sim.position[:, i]
    if quantity == "displacement":
        return sim.position[:, i] - sim.position[0, i]
    if quantity == "velocity":
        return sim.velocity[:, i]
    if quantity == "angular_velocity":
        return sim.angular_velocity[:, i]
    if quantity == "rotation_vector":
        return sim.node_rotation_vector(node)
    if quantity == "euler123":
        return sim.node_euler123(node)
    raise ValueError(f"quantity must be one of {tuple(_QUANTITIES)}, got {quantity!r}")


def time_history(sim, node, quantity="position", components=(0, 1, 2), ax=None):
    """A node quantity of a :class:`~jfvbeam.Simulation` against time (s), one line per
    component; ``quantity`` as :func:`node_quantity`.  Returns the Figure."""
    plt = _plt()
    y = node_quantity(sim, node, quantity)
    desc, unit, comp = _QUANTITIES[quantity]
    if ax is None:
        fig, ax = plt.subplots(figsize=(7, 3.5))
    fig = ax.figure
    for c in components:
        ax.plot(sim.time, y[:, c], label=comp[c])
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"{quantity} [{unit}]")
    ax.set_title(f"node {node!r}: {desc}")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def section_history(sim, beam, point=0, frame="global", title=None):
    """Internal force (N) and moment (N m) at evaluation point ``point`` (0 or 1) of beam
    ``beam`` (id) of a :class:`~jfvbeam.Simulation` against time: two panels, the x, y, z
    components (``frame="global"``) or N, T2, T3 / Mt, M2, M3 (``"local"``, section
    frame).  Returns the Figure."""
    plt = _plt()
    if frame not in ("local", "global"):
        raise ValueError(f"frame must be 'local' or 'global', got {frame!r}")
    if point not in (0, 1):
        raise ValueError(f"point must be 0 or 1 (the beam's two evaluation points), got {point!r}")
    e = sim.model.beam(beam)
    if frame == "local":
        F, M = sim.section_force_local[:, e, point], sim.section_moment_local[:, e, point]
        names = [n for n, _ in _FORCE_LABELS]
    else:
        F, M = sim.section_force[:, e, point], sim.section_moment[:, e, point]
        names = [f"{q}{c}" for q in "FM" for c in "xyz"]
    fig, ax = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for a, y, lab, unit in ((ax[0], F, names[:3], "N"), (ax[1], M, names[3:], "N m")):
        for c in range(3):
            a.plot(sim.time, y[:, c], label=lab[c])
        a.set_ylabel(f"{'force' if unit == 'N' else 'moment'} [{unit}]")
        a.legend(fontsize=8, ncol=3)
        a.grid(alpha=0.3)
    ax[1].set_xlabel("time [s]")
    s = float(np.asarray(sim.model.beam_arclength)[e, point])
    ax[0].set_title(title if title is not None else
                    f"beam {beam!r}, evaluation point {point} (s = {s:.4g} m), {frame} frame")
    return fig


def energies(sim, ax=None):
    """Kinetic, strain, potential and total energy (J) of a simulation against time."""
    plt = _plt()
    if ax is None:
        fig, ax = plt.subplots(figsize=(7, 3.5))
    fig = ax.figure
    for name, y in (("kinetic", sim.kinetic_energy), ("strain", sim.strain_energy),
                    ("potential", sim.potential_energy), ("total", sim.total_energy)):
        ax.plot(sim.time, y, label=name, lw=2 if name == "total" else 1)
    ax.set(xlabel="time [s]", ylabel="energy [J]", title="energies")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def hub_path(sim, node, axes=(1, 2), relative=True, ax=None, units="mm"):
    """Path of a node in the plane of two global axes (``axes``, 0 = x, 1 = y, 2 = z; default
    the y-z plane, a rotor plane normal to x): displacement from t = 0 (``relative``) or
    position, in ``units`` ("m" or "mm"), equal aspect.  Returns the Figure."""
    plt = _plt()
    i = sim.model.node(node)
    p = sim.position[:, i] - (sim.position[0, i] if relative else 0.0)
    f = {"m": 1.0, "mm": 1e3}[units]
    if ax is None:
        fig, ax = plt.subplots(figsize=(5, 5))
    fig = ax.figure
    a, b = axes
    ax.plot(f * p[:, a], f * p[:, b], lw=0.8)
    ax.plot(f * p[:1, a], f * p[:1, b], "ko", ms=4)  # start
    n = "xyz"
    what = "displacement" if relative else "position"
    ax.set(xlabel=f"{n[a]} {what} [{units}]", ylabel=f"{n[b]} {what} [{units}]",
           title=f"node {node!r}: path in the {n[a]}-{n[b]} plane")
    ax.set_aspect("equal", "datalim")
    ax.grid(alpha=0.3)
    return fig


def mode_shape(model, modal_result, k, reference, ax=None, scale=None, triads=False):
    """Mode ``k`` of a :class:`~jfvbeam.ModalResult` in 3D: the reference configuration
    (dashed grey; ``reference`` the Params, StaticSolution or State the modes are about)
    and ``x0 + scale u`` (solid), ``scale`` by :func:`jfvbeam.export.mode_scale` (largest
    displacement 10 % of the model extent) unless given.  Returns the Figure."""
    from .export import _configuration as ref_conf
    from .export import mode_configuration, mode_scale

    x0, R0 = ref_conf(reference)
    shape = np.asarray(modal_result.shapes[k])
    a = mode_scale(model, shape, scale)
    x, R = mode_configuration(x0, R0, shape, a)
    fig, ax = _axes3d(ax)
    _draw_lines(ax, model, x0, color="0.6", ls="--", lw=0.8)
    _draw_lines(ax, model, x, color="tab:blue", lw=1.5)
    if triads:
        _draw_triads(ax, x, R, 0.05 * model.length_scale)
    _equal_3d(ax, np.concatenate([x0, x]))
    lab = modal_result.labels[k] if k < len(modal_result.labels) else ""
    ax.set_title(f"mode {k + 1}: {modal_result.frequencies[k]:.4g} Hz {lab} (scale {a:.3g})")
    return fig


def campbell(diagram, per_rev=(1, 2, 3, 4), ax=None):
    """Campbell diagram (:func:`jfvbeam.analyses.campbell.plot_campbell`)."""
    from .analyses.campbell import plot_campbell as f

    return f(diagram, per_rev=per_rev, ax=ax)


def random_response(result, modal_frequencies=None, labels=None, ax=None):
    """Response PSD and coherence (:func:`jfvbeam.analyses.random_response.plot_random_response`)."""
    from .analyses.random_response import plot_random_response as f

    return f(result, modal_frequencies, labels, ax)


def plot_campbell(*args, **kwargs):
    """Alias of :func:`campbell`."""
    return campbell(*args, **kwargs)


def plot_random_response(*args, **kwargs):
    """Alias of :func:`random_response`."""
    return random_response(*args, **kwargs)
