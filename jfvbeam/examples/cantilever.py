"""The paper's cantilever cases: Timoshenko tip load (exact), Euler buckling."""

from __future__ import annotations

import os

import numpy as np

from ..analyses.buckling import solve_buckling
from ..analyses.static import solve_linear_static, solve_static
from ..model import ModelBuilder
from ..sections import Section


def cantilever(n_elements=4, length=1.0, EA=1e9, GA=1e5, GJ=1e4, EI=1e4, tip_force=(0.0, 1.0, 0.0), tip_couple=(0.0, 0.0, 0.0)):
    """Clamped-free straight beam along global x; returns ``(model, params, node_ids)``."""
    b = ModelBuilder()
    sec = Section.from_constants(EA, GA, GA, GJ, EI, EI)
    ids = b.add_beam_line("beam", (0.0, 0.0, 0.0), (length, 0.0, 0.0), n_elements, sec)
    b.add_clamp(ids[0])
    b.add_force(ids[-1], force=tip_force, couple=tip_couple, load_id="tip")
    model, params = b.build()
    return model, params, ids


def run_cantilever(n_elements=4, out=None):
    """Linear and nonlinear tip-load solutions against the exact one, buckling loads."""
    L, EI, GA = 1.0, 1e4, 1e5
    model, params, ids = cantilever(n_elements, L, GA=GA, EI=EI)
    lin = solve_linear_static(model, params)
    non = solve_static(model, params)
    exact = L / GA + L**3 / (3 * EI)
    lines = [
        f"Timoshenko cantilever, {n_elements} elements, tip force 1 N:",
        f"  tip deflection linear    {lin.node_displacement(ids[-1])[1]:.12e} m",
        f"  tip deflection nonlinear {non.node_displacement(ids[-1])[1]:.12e} m",
        f"  exact (Timoshenko)       {exact:.12e} m",
    ]
    bm, bp, bids = cantilever(n_elements, L, GA=1e10, EI=EI, tip_force=(-1.0, 0.0, 0.0))
    buck = solve_buckling(bm, bp)
    lines.append(f"  Euler buckling load {buck.critical:.6f} N (exact pi^2 EI / 4 L^2 = {np.pi**2 * EI / 4 / L**2:.6f} N)")
    if out is not None:
        try:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError:  # plotting is optional
            return lines
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        x = np.asarray(params.nodes.position)[:, 0]
        ax[0].plot(x, lin.displacement[:, 1], "o-", label="jfvbeam (linear)")
        xi = 2 * x / L - 1
        ax[0].plot(x, 0.5 * (L / GA) * (xi + 1) + (L**3 / EI) / 48 * (5 + 9 * xi + 3 * xi**2 - xi**3), "k--", label="exact")
        ax[0].set(xlabel="x [m]", ylabel="deflection [m]", title="tip load")
        ax[0].legend()
        s = lin.sections
        ax[1].plot(s.arclength.ravel(), s.moment[..., 2].ravel(), "s", label="M3 at evaluation points")
        ax[1].plot(x, L - x, "k--", label="exact")
        ax[1].set(xlabel="s [m]", ylabel="bending moment [N m]")
        ax[1].legend()
        fig.tight_layout()
        fig.savefig(os.path.join(out, "cantilever.png"), dpi=100)
        plt.close(fig)
        lines.append(f"  plot written to {os.path.join(out, 'cantilever.png')}")
    return lines
