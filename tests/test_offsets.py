"""Nodes offset from the beam reference line (offsets f_i in the node frames, paper Eq. 12:
p_i = x_i + R_i f_i) describe the same physical beam as nodes placed on the line.

Beam A has its nodes on the reference line (y = 0); beam B, the same beam, has its nodes at
y = +0.1 and offsets f_i = R0^T (0, -0.1, 0) that put its reference points back on y = 0.  The
node frames of both are turned by 0.4 rad about e1 (so the offsets are given in a frame that
is not the global one, and the orthotropic section sits in the same frame in both).  Both are
clamped at the root and loaded at the tip with the same physical load; on B a load applied
at the node must carry the transport moment of the force: at the node, a force F acting at
the reference point is F plus the couple (p - x) x F = (R f) x F.  For a follower force
(node frame, F = R F~) that couple is R (f x F~): a follower couple f x F~.

Both beams sit in one model (independent structures, one compile).  The answers must agree
to solver precision: reference-line positions p_i, node rotations, section forces and
moments, section positions and frames; the clamp moments differ by the transport term.
"""

import numpy as np
import pytest

import jfvbeam as jf

L, N, BETA = 1.0, 3, 0.4
SEC = jf.Section.from_constants(2.0e6, 1.5e5, 1.0e5, 8.0e2, 2.0e3, 1.0e3)
F_OFF = np.array([0.0, -0.1, 0.0])  # reference point relative to node, global, initial


def Rx(b):
    c, s = np.cos(b), np.sin(b)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


R0 = Rx(BETA)
f_node = R0.T @ F_OFF


@pytest.fixture(scope="module")
def model():
    b = jf.ModelBuilder()
    a = b.add_beam_line("A", (0, 0, 0), (L, 0, 0), N, SEC, orientation=R0)
    bn = [b.add_node(("B", k), (L * k / (2 * N), 0.1, 0.0), orientation=R0) for k in range(2 * N + 1)]
    for j in range(N):
        b.add_beam(("B", "beam", j), bn[2 * j:2 * j + 3], SEC, offsets=np.tile(f_node, (3, 1)))
    b.add_clamp(a[0])
    b.add_clamp(bn[0])
    for name in ("A", "B"):
        tip = a[-1] if name == "A" else bn[-1]
        b.add_force(tip, load_id=(name, "dead"))
        b.add_force(tip, follower=True, load_id=(name, "follower"))
    m, p = b.build()
    # the builder put B's reference points on A's nodes, and gave both the same section frames
    pB = np.asarray(p.nodes.position)[[m.node(i) for i in bn]] + F_OFF
    np.testing.assert_allclose(pB, np.asarray(p.nodes.position)[[m.node(i) for i in a]], atol=1e-15)
    eA = [m.beam(("A", "beam", j)) for j in range(N)]
    eB = [m.beam(("B", "beam", j)) for j in range(N)]
    np.testing.assert_allclose(np.asarray(p.beams.orientation)[eB], np.asarray(p.beams.orientation)[eA], atol=1e-15)
    np.testing.assert_allclose(m.beam_arclength[eB], m.beam_arclength[eA], atol=1e-15)
    return m, p, a, bn, eA, eB


def loads(m, p, dead=(0, 0, 0, 0, 0, 0), follower=(0, 0, 0, 0, 0, 0)):
    """Same physical tip load on A and B: B's node loads carry the transport couple."""
    dead, follower = np.asarray(dead, float), np.asarray(follower, float)
    p = jf.set_load(m, p, ("A", "dead"), force=dead[:3], couple=dead[3:])
    p = jf.set_load(m, p, ("A", "follower"), force=follower[:3], couple=follower[3:])
    p = jf.set_load(m, p, ("B", "dead"), force=dead[:3], couple=dead[3:] + np.cross(F_OFF, dead[:3]))
    p = jf.set_load(m, p, ("B", "follower"), force=follower[:3],
                    couple=follower[3:] + np.cross(f_node, follower[:3]))
    return p


def compare(sol, m, a, bn, eA, eB, tol, linear=False):
    iA, iB = [m.node(i) for i in a], [m.node(i) for i in bn]
    if linear:  # linearised transport of the offset: p = x + f + phi x f
        pB = sol.position[iB] + F_OFF + np.cross(sol.rotation_vector[iB], F_OFF)
    else:  # reference line of B: p = x + R f with the current node frames
        pB = sol.position[iB] + np.einsum("nij,j->ni", sol.rotation[iB], f_node)
    scale = np.abs(sol.displacement[iA]).max()
    errs = {
        "reference line": np.abs(pB - sol.position[iA]).max() / scale,
        "rotation": np.abs(sol.rotation[iB] - sol.rotation[iA]).max(),
    }
    s = sol.sections
    fs = np.abs(s.force[eA]).max() + np.abs(s.moment[eA]).max() / L
    errs["section force"] = np.abs(s.force[eB] - s.force[eA]).max() / fs
    errs["section moment"] = np.abs(s.moment[eB] - s.moment[eA]).max() / (fs * L)
    errs["section strain"] = np.abs(s.strain[eB] - s.strain[eA]).max() / np.abs(s.strain[eA]).max()
    errs["section position"] = np.abs(s.position[eB] - s.position[eA]).max() / scale
    errs["section frame"] = np.abs(s.frame[eB] - s.frame[eA]).max()
    rA, rB = sol.reactions[a[0]], sol.reactions[bn[0]]
    errs["clamp force"] = np.abs(rB[:3] - rA[:3]).max() / fs
    errs["clamp moment"] = np.abs(rB[3:] - (rA[3:] + np.cross(F_OFF, rA[:3]))).max() / (fs * L)
    print("\n" + ", ".join(f"{k} {v:.1e}" for k, v in errs.items()))
    bad = {k: v for k, v in errs.items() if not v < tol}
    assert not bad, bad
    return scale


def test_linear(model):
    m, p, a, bn, eA, eB = model
    pp = loads(m, p, dead=(30.0, -20.0, 35.0, 4.0, -6.0, 9.0), follower=(-10.0, 15.0, 5.0, 1.0, 2.0, -3.0))
    sol = jf.solve_linear_static(m, pp)
    # exact formulation: round-off only
    compare(sol, m, a, bn, eA, eB, tol=1e-12, linear=True)


def test_nonlinear(model):
    """Large rotations (tip about 0.75 rad): a dead couple and a follower force and couple."""
    m, p, a, bn, eA, eB = model
    pp = loads(m, p, dead=(0, 0, 0, 150.0, 400.0, 700.0), follower=(-300.0, 500.0, 250.0, 50.0, 0, 0))
    sol = jf.solve_static(m, pp, steps=4)
    tip_rot = np.linalg.norm(sol.node_rotation_vector(a[-1]))
    print(f"\ntip rotation {tip_rot:.3f} rad, {sol.load_steps} steps, {sol.iterations} iterations")
    assert tip_rot > 0.7
    # Newton tolerance 1e-10 on the scaled residual: observed agreement ~4e-12
    compare(sol, m, a, bn, eA, eB, tol=1e-10)
