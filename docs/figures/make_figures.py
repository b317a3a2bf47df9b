"""Figures of the Conventions page: ``python docs/figures/make_figures.py`` (matplotlib).

Writes into this folder:

* ``beam_element.png`` -- a curved three-node beam: nodes ``x_i`` at ``xi = -1, 0, 1`` with
  their frames, offsets ``R_i f_i`` to the reference points ``p_i``, the parabolic reference
  line through them, the evaluation points I, II at ``xi = -+1/sqrt(3)`` with their section
  frames (``e1`` along the tangent), and the three finite volumes (cut at I and II);
* ``section.png`` -- a section seen from the tip (``e1`` towards the viewer): ``e2``, ``e3``,
  the reference line, the elastic (tension) centre, the shear centre and the centre of
  mass with their ``(y, z)`` offsets, as given to ``Section.from_constants`` and
  ``MassProperties``;
* ``components.png`` -- the six internal-force components on a cut face, in the section
  frame: ``T1`` axial, ``T2``, ``T3`` shear, ``M1`` torsion, ``M2``, ``M3`` bending.

The geometry uses jfvbeam's own shape functions and evaluation points
(``jfvbeam.elements.beam3``) and the default section frame rule of ``ModelBuilder.add_beam``
(the middle node's frame turned by the smallest rotation that puts ``e1`` on the tangent).
"""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import FancyArrowPatch, Polygon  # noqa: E402

try:  # the real element definitions (falls back to the same formulas without jfvbeam)
    from jfvbeam.elements.beam3 import XI, shape, shape_deriv
except ImportError:  # pragma: no cover
    XI = np.array([-1.0, 1.0]) / np.sqrt(3.0)

    def shape(xi):
        xi = np.asarray(xi, dtype=float)
        return np.stack([0.5 * xi * (xi - 1.0), 1.0 - xi * xi, 0.5 * xi * (xi + 1.0)], -1)

    def shape_deriv(xi):
        xi = np.asarray(xi, dtype=float)
        return np.stack([xi - 0.5, -2.0 * xi, xi + 0.5], -1)

HERE = os.path.dirname(os.path.abspath(__file__))
C1, C2, C3 = "tab:red", "tab:green", "tab:blue"  # e1, e2, e3 (as jfvbeam.plotting's triads)
NODE = "0.25"


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def arrow(ax, p, d, color, lw=1.8, label=None, off=(0.0, 0.0), ha="center", va="center", fs=11, ms=14):
    q = np.asarray(p[:2]) + np.asarray(d[:2])
    ax.add_patch(FancyArrowPatch(p[:2], q, arrowstyle="-|>", mutation_scale=ms, color=color, lw=lw,
                                 shrinkA=0, shrinkB=0, zorder=4))
    if label:
        ax.text(q[0] + off[0], q[1] + off[1], label, color=color, fontsize=fs, ha=ha, va=va, zorder=5)


def out_of_page(ax, p, r, color, label=None, off=(0.0, 0.0), fs=11):
    """The symbol of a vector pointing towards the viewer (a dot in a circle)."""
    ax.add_patch(plt.Circle(p[:2], r, fill=False, color=color, lw=1.5, zorder=4))
    ax.add_patch(plt.Circle(p[:2], r * 0.3, color=color, zorder=4))
    if label:
        ax.text(p[0] + off[0], p[1] + off[1], label, color=color, fontsize=fs, ha="center", va="center")


def beam_element():
    """A planar (x-y) curved element; z (and e3) points towards the viewer."""
    # node positions and frames (node frames turned about z, close to the beam direction)
    x = np.array([[0.0, 0.0, 0.0], [1.5, 0.55, 0.0], [3.0, 0.2, 0.0]])
    R = np.stack([rot_z(a) for a in (0.45, 0.05, -0.4)])
    f = np.array([[0.0, -0.32, 0.0], [0.05, -0.32, 0.0], [0.0, -0.32, 0.0]])  # offsets f_i, node frames
    p = x + np.einsum("kij,kj->ki", R, f)  # reference points p_i = x_i + R_i f_i

    xi = np.linspace(-1, 1, 201)
    line = shape(xi) @ p
    nodes_line = shape(xi) @ x
    pe = shape(XI) @ p  # evaluation points (2, 3)
    tang = shape_deriv(XI) @ p
    R2 = R[1]

    def normal(s):
        t = shape_deriv(np.atleast_1d(s)) @ p
        n = np.stack([-t[:, 1], t[:, 0]], -1)
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    fig, ax = plt.subplots(figsize=(10.0, 5.6))
    # finite volumes: node 1 owns [-1, xi_I], node 2 [xi_I, xi_II], node 3 [xi_II, 1]
    for (a, b), col in zip(((-1.0, XI[0]), (XI[0], XI[1]), (XI[1], 1.0)), ("#f3e6d0", "#dcebf7", "#f3e6d0")):
        s = np.linspace(a, b, 60)
        c = shape(s) @ p
        n = normal(s)
        w = 0.1
        poly = np.concatenate([c[:, :2] + w * n, (c[:, :2] - w * n)[::-1]])
        ax.add_patch(Polygon(poly, closed=True, color=col, zorder=0))
    ax.plot(line[:, 0], line[:, 1], color="k", lw=2.2, zorder=2, label="reference line, parabolic through the $p_i$")
    ax.plot(nodes_line[:, 0], nodes_line[:, 1], color=NODE, lw=1, ls=":", zorder=1)
    for s, txt, col, ha in ((-0.8, "volume of node 1", "#a07a40", "center"),
                            (0.0, "volume of node 2", "#3a78a8", "center"),
                            (0.8, "volume of node 3", "#a07a40", "center")):
        c = (shape(np.array([s])) @ p)[0, :2] - (0.13 if s == 0.0 else 0.3) * normal(s)[0]
        ax.text(*c, txt, fontsize=9, color=col, ha=ha, va="top")

    for i in range(3):
        ax.plot(*x[i, :2], "o", color=NODE, ms=9, zorder=5)
        ax.text(*(x[i, :2] + 0.25 * R[i][:2, 1] + np.array([0.0, 0.04])), f"node {i + 1}: $x_{i + 1}$, $\\xi = {(-1, 0, 1)[i]}$",
                fontsize=10, ha="center", va="bottom", color=NODE)
        arrow(ax, x[i], 0.32 * R[i][:, 0], C1, lw=1.0, ms=9)
        arrow(ax, x[i], 0.22 * R[i][:, 1], C2, lw=1.0, ms=9)
        ax.text(*(x[i, :2] + 0.36 * R[i][:2, 0]), f"$R_{i + 1}$", fontsize=9, color=NODE, va="center")
        arrow(ax, x[i], p[i] - x[i], "tab:purple", lw=1.4, ms=10)
        side = 1.0 if i == 2 else -1.0
        ax.text(*(0.5 * (x[i, :2] + p[i, :2]) + side * R[i][:2, 0] * 0.05), f"$R_{i + 1} f_{i + 1}$",
                fontsize=10, color="tab:purple", ha="left" if i == 2 else "right", va="center")
        ax.plot(*p[i, :2], "s", color="k", ms=5, zorder=5)
        ax.text(*(p[i, :2] + np.array([0.06, -0.04])), f"$p_{i + 1}$", fontsize=11, ha="left", va="top")

    for j, name in enumerate(("I", "II")):
        t = tang[j] / np.linalg.norm(tang[j])
        # default section frame: smallest rotation taking R2's e1 onto t (planar here: about z)
        a = np.arctan2(t[1], t[0]) - np.arctan2(R2[1, 0], R2[0, 0])
        S = rot_z(a) @ R2
        ax.plot(*pe[j, :2], "X", color="k", ms=10, zorder=6)
        lab = pe[j, :2] - 0.62 * S[:2, 1]
        ax.text(*lab, f"point {name}, $\\xi = {'-' if j == 0 else '+'}1/\\sqrt{{3}}$", fontsize=10,
                ha="center", va="top")
        arrow(ax, pe[j], 0.5 * S[:, 0], C1, lw=2.2, label="$e_1$", off=(0.0, 0.06), va="bottom")
        arrow(ax, pe[j], 0.4 * S[:, 1], C2, lw=2.2, label="$e_2$", off=(-0.07, 0.0), ha="right")
        out_of_page(ax, pe[j] + 0.16 * S[:, 1] + 0.2 * S[:, 0], 0.035, C3, "$e_3$", off=(0.09, 0.0))

    # global frame
    o = np.array([-0.35, -1.0, 0.0])
    arrow(ax, o, (0.3, 0, 0), "k", lw=1.2, label="x", off=(0.05, 0.0), ms=10, ha="left")
    arrow(ax, o, (0, 0.3, 0), "k", lw=1.2, label="y", off=(0.0, 0.05), ms=10, va="bottom")
    out_of_page(ax, o, 0.03, "k", "z", off=(-0.09, -0.06))
    ax.text(o[0] + 0.05, o[1] - 0.1, "global frame", fontsize=9, ha="left", va="top")
    ax.plot([], [], "o", color=NODE, label="nodes $x_i$ with frames $R_i$ (thin: $e_1$ red, $e_2$ green)")
    ax.plot([], [], "-", color="tab:purple", label="offsets $R_i f_i$ ($f_i$ in node frame $i$)")
    ax.plot([], [], "X", color="k", label="evaluation points with section frames (thick)")
    ax.legend(loc="lower right", fontsize=9, frameon=False)
    ax.set_title("Three-node finite-volume beam (beam3): nodes, offsets, evaluation points, section frames",
                 fontsize=11)
    ax.set_aspect("equal")
    ax.set_xlim(-0.7, 3.6)
    ax.set_ylim(-1.35, 1.05)
    ax.axis("off")
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "beam_element.png"), dpi=130)
    plt.close(fig)


def naca(t=0.12, n=120):
    """NACA 00xx outline, chord 1, leading edge at 0 and pointing to -x (trailing edge at +1)."""
    b = np.linspace(0, np.pi, n)
    s = 0.5 * (1 - np.cos(b))
    yt = 5 * t * (0.2969 * np.sqrt(s) - 0.1260 * s - 0.3516 * s**2 + 0.2843 * s**3 - 0.1036 * s**4)
    return np.concatenate([np.stack([s, yt], -1), np.stack([s[::-1], -yt[::-1]], -1)])


def section():
    """Section seen from the tip: e1 towards the viewer, e2 to the right, e3 up."""
    chord = 1.6
    af = naca(0.16)
    # leading edge towards +e2 (jfvbeam's aero convention: the chord line a2 points to the LE)
    y = (0.3 - af[:, 0]) * chord  # reference line at 30 % chord
    z = af[:, 1] * chord
    ref = np.array([0.0, 0.0])
    ec = np.array([-0.2, 0.05])  # elastic (tension) centre (illustrative values)
    sc = np.array([0.12, -0.045])  # shear centre
    cm = np.array([-0.36, 0.03])  # centre of mass

    fig, ax = plt.subplots(figsize=(9.5, 4.8))
    ax.fill(y, z, color="#e8eef5", zorder=0)
    ax.plot(y, z, color="0.35", lw=1.2)
    ax.text(0.3 * chord + 0.02, -0.05, "LE", fontsize=9, ha="left", va="top", color="0.35")
    ax.text(-0.7 * chord - 0.02, 0.0, "TE", fontsize=9, ha="right", va="center", color="0.35")
    arrow(ax, ref, (0.85, 0.0), C2, lw=2.2, label="$e_2$", off=(0.04, 0.0), ha="left")
    arrow(ax, ref, (0.0, 0.42), C3, lw=2.2, label="$e_3$", off=(0.0, 0.03), va="bottom")
    out_of_page(ax, ref, 0.03, C1)
    ax.text(0.03, 0.3, "$e_1$ towards the viewer\n(beam axis, out of the page)", color=C1, fontsize=10,
            ha="left", va="bottom")

    marks = [
        (ec, "o", "tab:orange", "elastic (tension) centre", "Section.from_constants(..., elastic_centre=(y, z))",
         (-1.2, 0.3)),
        (sc, "D", "tab:purple", "shear centre", "Section.from_constants(..., shear_centre=(y, z))", (0.2, -0.3)),
        (cm, "^", "tab:brown", "centre of mass", "MassProperties(mass, centre=(y, z), inertia)", (-1.25, -0.3)),
    ]
    for c, m, col, name, api, tpos in marks:
        ax.plot([0, c[0]], [0, 0], color=col, lw=1.2, ls="--")
        ax.plot([c[0], c[0]], [0, c[1]], color=col, lw=1.2, ls="--")
        ax.plot(*c, m, color=col, ms=8, zorder=6)
        ax.annotate(f"{name}\n{api}", c, xytext=tpos, fontsize=8.5, color=col, ha="left",
                    arrowprops=dict(arrowstyle="-", color=col, lw=0.8))
    ax.text(ec[0] / 2, 0.012, "$y$", color="tab:orange", fontsize=9, ha="center", va="bottom")
    ax.text(ec[0] - 0.012, ec[1] / 2, "$z$", color="tab:orange", fontsize=9, ha="right", va="center")
    ax.annotate("reference line (origin of $(y, z)$;\nstrains and the 6x6 law refer to it)", ref,
                xytext=(0.62, 0.2), fontsize=8.5, ha="left", arrowprops=dict(arrowstyle="-", lw=0.8))
    ax.set_title("Section seen from the tip: offsets (y, z) along $e_2$, $e_3$ from the reference line "
                 "(LE towards $+e_2$)", fontsize=10.5)
    ax.set_aspect("equal")
    ax.set_xlim(-1.3, 1.35)
    ax.set_ylim(-0.42, 0.52)
    ax.axis("off")
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "section.png"), dpi=130)
    plt.close(fig)


def components():
    """The six internal-force components on a cut face (normal e1), section frame."""
    fig = plt.figure(figsize=(9.0, 3.6))
    for k, (title, vec) in enumerate((("forces  (T1, T2, T3)  N", "force"), ("moments  (M1, M2, M3)  N m", "moment"))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        # the beam segment: a box along e1 ending at the cut face x = 0
        L, h = 1.2, 0.22
        ys, zs = np.meshgrid([-h, h], [-h, h])
        for xx in (-L, 0.0):
            ax.plot_surface(np.full_like(ys, xx), ys, zs, color="#c9d8e8" if xx == 0.0 else "#e8eef5", lw=0,
                            shade=False)
        for yy, zz in ((-h, -h), (-h, h), (h, -h), (h, h)):
            ax.plot([-L, 0], [yy, yy], [zz, zz], color="0.5", lw=0.8)
        ax.plot([-L - 0.2, 0.0], [0, 0], [0, 0], color="k", lw=1, ls="-.")
        for i, (col, lab) in enumerate(zip((C1, C2, C3), ("1", "2", "3"))):
            d = np.zeros(3)
            d[i] = 0.75
            ax.quiver(0, 0, 0, *d, color=col, lw=2.2, arrow_length_ratio=0.18)
            if vec == "moment":  # double-headed arrow: a second head behind the first
                ax.quiver(0, 0, 0, *(0.62 * d), color=col, lw=2.2, arrow_length_ratio=0.2)
            name = {"force": ("T1 axial", "T2 shear", "T3 shear"),
                    "moment": ("M1 torsion", "M2 bending", "M3 bending")}[vec][i]
            ax.text(*(1.12 * d + np.array([0.02, 0.0, 0.04])), f"$e_{lab}$: {name}", color=col, fontsize=9)
        ax.set_title(title, fontsize=10)
        ax.set_xlim(-1.2, 0.8)
        ax.set_ylim(-0.8, 0.8)
        ax.set_zlim(-0.6, 0.9)
        ax.set_box_aspect((2.0, 1.6, 1.5))
        ax.view_init(elev=22, azim=-58)
        ax.set_axis_off()
    fig.suptitle("Internal forces theta = (T1, T2, T3, M1, M2, M3) = D psi on the face with normal $e_1$ "
                 "(section frame);\nthe part of the beam beyond the cut acts on the face with outward normal $+e_1$", fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "components.png"), dpi=130)
    plt.close(fig)


if __name__ == "__main__":
    beam_element()
    section()
    components()
    print("written:", ", ".join(sorted(f for f in os.listdir(HERE) if f.endswith(".png"))))
