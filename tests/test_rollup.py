"""Roll-up of a cantilever under a tip couple (benchmark P2 of the project's peer comparison).

L = 10, EI = 100, EA = GA = 1e6, GJ = 100; dead tip couple M about e3.  The exact solution
is a circle of radius rho = EI/M (pure bending, no section force):

    x(s) = rho sin(s/rho),  y(s) = rho (1 - cos(s/rho)),  section rotation s/rho about e3,

so the tip returns to the root at M = 2 pi EI/L and reaches x = 0, y = 2L/pi at
M = pi EI/L (half circle).  The full couple is applied with steps = 16; the half couple,
in a separate solve, with steps = 8 (the same increment size).

The FV beam with updated-Lagrangian section rotations is path dependent (like MBDyn's): the
converged configuration of a given mesh depends on the load increments, and for this
problem the error is governed by the rotation increment per element per step, so it falls
like (N x steps)^-4 -- at fixed steps, fourth order in N.

Equilibrium of the FV volumes makes the internal forces exact for any mesh: the tip node
balance gives t_II = 0 and m_II = M for the last element and the node balances carry that
to every evaluation point, so T = 0 and M3 = M up to the Newton tolerance.

The meshes are independent cantilevers in three models: N = 2 alone (its coarse elements
make Newton fail on one of the 16 increments, which the solver then halves -- in its own model
this leaves the other meshes at exactly 16 equal increments), N = 4 and 8 together, N = 16
alone (the dense Newton solve grows like the cube of the model size).
"""

import numpy as np
import pytest

import jfvbeam as jf

L, EI, EA, GA, GJ = 10.0, 100.0, 1e6, 1e6, 100.0
NS = (2, 4, 8, 16)
GROUPS = ((2,), (4, 8), (16,))
M_FULL = 2 * np.pi * EI / L


@pytest.fixture(scope="module")
def rollup():
    """{n: (model, node ids, half-circle solution, full-circle solution, params with the full couple)}."""
    sec = jf.Section.from_constants(EA, GA, GA, GJ, EI, EI)
    out = {}
    for group in GROUPS:
        b = jf.ModelBuilder()
        ids = {}
        for k, n in enumerate(group):
            z = 2.0 * k
            ids[n] = b.add_beam_line(("c", n), (0, 0, z), (L, 0, z), n, sec)
            b.add_clamp(ids[n][0])
            b.add_force(ids[n][-1], load_id=("tip", n))
        m, p = b.build()

        def couple(M):
            pp = p
            for n in group:
                pp = jf.set_load(m, pp, ("tip", n), couple=(0, 0, M))
            return pp

        full = jf.solve_static(m, couple(M_FULL), steps=16)
        half = jf.solve_static(m, couple(M_FULL / 2), steps=8)
        if group != (2,):
            assert full.load_steps == 16 and half.load_steps == 8  # no increment was cut
        out.update({n: (m, ids[n], half, full, couple(M_FULL)) for n in group})
    return out


def circle(s, M):
    rho = EI / M
    return np.stack([rho * np.sin(s / rho), rho * (1 - np.cos(s / rho))], -1), s / rho


def Rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rates(e):
    e = np.asarray(e)
    return np.log2(e[:-1] / e[1:])


def test_full_circle_tip_returns_to_root(rollup):
    d, rot = [], []
    print("\nfull circle, M = 2 pi EI/L, steps=16:")
    for n in NS:
        m, ids, half, full, _ = rollup[n]
        tip, root = ids[-1], ids[0]
        d.append(np.linalg.norm(full.node_position(tip) - full.node_position(root)) / L)
        rot.append(np.abs(full.node_rotation(tip) - np.eye(3)).max())
        print(f"  N = {n:2d}: |tip - root| / L = {d[-1]:.3e}, tip frame error {rot[-1]:.3e} "
              f"({full.load_steps} load steps taken, {full.iterations} Newton iterations)")
    print(f"  observed rates per halving of the element: distance {np.round(rates(d), 2)}, "
          f"rotation {np.round(rates(rot), 2)}")
    assert d[0] < 0.05 and d[-1] < 1e-5
    assert np.all(rates(d) > 3.0)  # observed ~4
    assert np.all(np.diff(rot) < 0)


def test_half_circle_against_analytic_rollup(rollup):
    M = M_FULL / 2
    e_tip, e_nodes, e_rot = [], [], []
    print(f"\nhalf circle, M = pi EI/L, steps=8: tip at x = 0, y = 2L/pi = {2 * L / np.pi:.6f} exactly")
    for n in NS:
        m, ids, half, full, _ = rollup[n]
        idx = [m.node(i) for i in ids]
        s = np.linspace(0, L, 2 * n + 1)
        xy, ang = circle(s, M)
        pos = half.position[idx]
        np.testing.assert_allclose(pos[:, 2], pos[0, 2], atol=1e-12 * L)  # stays in its plane
        e_nodes.append(np.abs(pos[:, :2] - xy).max() / L)
        e_rot.append(max(np.abs(half.rotation[i] - Rz(a)).max() for i, a in zip(idx, ang)))
        tip = half.node_position(ids[-1])
        e_tip.append(np.hypot(tip[0] - 0.0, tip[1] - 2 * L / np.pi) / L)
        print(f"  N = {n:2d}: tip ({tip[0]:+.8f}, {tip[1]:.8f}), error {e_tip[-1]:.3e} L; "
              f"all nodes on the circle to {e_nodes[-1]:.3e} L, node frames to {e_rot[-1]:.3e}")
    print(f"  observed rates: tip {np.round(rates(e_tip), 2)}, nodes {np.round(rates(e_nodes), 2)}, "
          f"frames {np.round(rates(e_rot), 2)}")
    assert e_tip[0] < 2e-3 and e_tip[-1] < 1e-6
    for e in (e_tip, e_nodes, e_rot):
        assert np.all(rates(e) > 3.0)  # observed ~4


@pytest.mark.parametrize("stage", ["half", "full"])
def test_pure_bending_internal_forces(rollup, stage):
    for n in NS:
        m, ids, half, full, _ = rollup[n]
        sol, M = (half, M_FULL / 2) if stage == "half" else (full, M_FULL)
        check_pure_bending(sol, M, ids)


def check_pure_bending(sol, M, ids):
    sec = sol.sections
    fs = M / L  # force scale of the Newton test (rtol 1e-10 on the scaled residual)
    # no axial or shear force anywhere (observed < 1e-10 fs: the Newton tolerance) ...
    assert np.abs(sec.force).max() < 1e-9 * fs
    assert np.abs(sec.force_local).max() < 1e-9 * fs
    # ... and M3 = M at every point, in the section frame and in the global frame (round-off)
    np.testing.assert_allclose(sec.moment_local[..., 2], M, rtol=1e-12)
    assert np.abs(sec.moment_local[..., :2]).max() < 1e-12 * M
    np.testing.assert_allclose(sec.moment, np.broadcast_to([0, 0, M], sec.moment.shape), rtol=0, atol=1e-12 * M)
    # curvature = M / EI: the strains are those of the exact circle
    np.testing.assert_allclose(sec.strain[..., 5], M / EI, rtol=1e-12)
    assert np.abs(sec.strain[..., :5]).max() < 1e-12 * M / EI * L
    np.testing.assert_allclose(sol.reactions[ids[0]], [0, 0, 0, 0, 0, -M], rtol=0, atol=1e-12 * M)


def test_error_set_by_rotation_increment_per_element(rollup):
    """Path dependence: for a given mesh the error falls like steps^-4, and meshes with the same
    N x steps give nearly the same error (module docstring)."""
    m, ids4, _, full16, p = rollup[4]
    ids8, full16_8 = rollup[8][1], rollup[8][3]
    d = lambda sol, ids: np.linalg.norm(sol.node_position(ids[-1]) - sol.node_position(ids[0])) / L
    full32 = jf.solve_static(m, p, steps=32)  # the N = 4 / 8 model again, twice the steps
    assert full32.load_steps == 32
    d4_16, d8_16 = d(full16, ids4), d(full16_8, ids8)
    d4_32, d8_32 = d(full32, ids4), d(full32, ids8)
    print(f"\n|tip - root|/L: N=4: {d4_16:.3e} (16 steps), {d4_32:.3e} (32 steps); "
          f"N=8: {d8_16:.3e} (16 steps), {d8_32:.3e} (32 steps)")
    print(f"  rate in steps: N=4 {np.log2(d4_16 / d4_32):.2f}, N=8 {np.log2(d8_16 / d8_32):.2f}; "
          f"N x steps = 128: N=4 {d4_32:.3e} vs N=8 {d8_16:.3e}")
    assert np.log2(d4_16 / d4_32) > 3.5 and np.log2(d8_16 / d8_32) > 3.5
    assert abs(d4_32 / d8_16 - 1) < 0.2
