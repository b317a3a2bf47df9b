"""BeamDyn blade files: reader/writer round trip, frame permutation, NREL 5-MW blade modes.

Reference frequencies: Jonkman et al. 2009, NREL/TP-500-38060 (FAST, stationary rotor),
first blade flap 0.6993 Hz and first blade edge 1.0793 Hz, as cited in the task (issue 8);
they come from ElastoDyn's assumed-mode (Euler-Bernoulli, shear-rigid) blade with the mass
scaled by AdjBlMs = 1.04536, so a few per cent of difference is expected (see the report).
"""

from pathlib import Path

import numpy as np
import pytest

import jfvbeam as jf
from jfvbeam import beamdyn as bd
from jfvbeam import section_data as sd

DATA = Path(__file__).parent / "data" / "beamdyn"
BLADE = DATA / "NRELOffshrBsline5MW_BeamDyn_Blade.dat"
PRIMARY = DATA / "NRELOffshrBsline5MW_BeamDyn.dat"
F_FLAP, F_EDGE = 0.6993, 1.0793  # Hz, Jonkman et al. 2009 (NREL/TP-500-38060), FAST


@pytest.fixture(scope="module")
def blade():
    return bd.read_beamdyn_blade(BLADE)


def test_read_5mw_blade(blade):
    assert len(blade) == 49 and blade.stations[0] == 0 and blade.stations[-1] == 1
    # jfvbeam order: EA first; the root section of the file (K33 = EA, K44 = EI_Edg, K55 = EI_Flp, K66 = GJ)
    assert np.allclose(np.diag(blade.stiffness[0]), [9.729480e9, 9.729480e8, 9.729480e8, 5.564400e9,
                                                     1.811360e10, 1.811000e10], rtol=0)
    assert np.allclose(np.diag(blade.mass[0]), [678.935] * 3 + [1945.9, 973.04, 972.86], rtol=0)
    assert np.allclose(blade.mu, [1e-3, 1e-3, 1e-3, 0.0022, 0.0014, 0.0022], rtol=0)
    assert blade.meta["n_modes"] == 4 and blade.meta["zeta"] == [0.01, 0.02, 0.03, 0.04]
    kp = bd.read_beamdyn_key_points(PRIMARY)
    assert kp.shape == (49, 4) and kp[-1, 2] == 61.5 and kp[0, 3] == 13.308


def test_write_read_round_trip_exact(blade, tmp_path):
    p1, p2 = tmp_path / "a.dat", tmp_path / "b.dat"
    bd.write_beamdyn_blade(p1, blade, title=blade.meta["title"])
    back = bd.read_beamdyn_blade(p1)
    for name in ("stations", "stiffness", "mass", "mu"):
        assert np.array_equal(getattr(back, name), getattr(blade, name)), name
    assert back.meta["zeta"] == blade.meta["zeta"] and back.meta["title"] == blade.meta["title"]
    bd.write_beamdyn_blade(p2, back, title=back.meta["title"])
    assert p1.read_text() == p2.read_text()
    # arbitrary (non-round) numbers survive too
    K = np.stack([sd.rotate_law(np.diag(np.random.default_rng(1).uniform(1, 2, 6)) * 1e7, a) for a in (0.1, 0.2)])
    M = np.stack([jf.MassProperties(1 / 3, (0.01, 0.02), np.diag([0.3, 0.1, 0.2])).matrix()] * 2)
    t = sd.SectionTable([0.0, 1.0], K, M)
    bd.write_beamdyn_blade(p1, t)
    back = bd.read_beamdyn_blade(p1)
    assert np.array_equal(back.stiffness, K) and np.array_equal(back.mass, M) and back.mu is None


def test_frame_permutation_hand_made(tmp_path):
    # BeamDyn order (F1 flap shear, F2 edge shear, F3 axial, M1 edge bending, M2 flap bending,
    # M3 torsion), with an extension-twist coupling K36 and a flap-shear/edge-bending K14
    K_bd = np.diag([1.0, 2.0, 30.0, 400.0, 500.0, 60.0])
    K_bd[2, 5] = K_bd[5, 2] = 7.0
    K_bd[0, 3] = K_bd[3, 0] = 0.5
    K_jfv = np.diag([30.0, 1.0, 2.0, 60.0, 400.0, 500.0])  # (axial, shear e2 = x1, shear e3 = x2, torsion, ...)
    K_jfv[0, 3] = K_jfv[3, 0] = 7.0
    K_jfv[1, 4] = K_jfv[4, 1] = 0.5
    assert np.array_equal(bd.from_beamdyn_frame(K_bd), K_jfv)
    assert np.allclose(sd.rotate_law(K_bd, bd.BD_AXES), K_jfv, rtol=0, atol=0)
    assert np.array_equal(bd.to_beamdyn_frame(K_jfv), K_bd)
    # the documented BeamDyn mass matrix with (X_cm, Y_cm) and i_Edg, i_Flp, i_cp, i_plr
    m, X, Y, iE, iF, icp = 5.0, 0.03, -0.02, 2.0, 1.0, 0.1
    M_bd = np.array([[m, 0, 0, 0, 0, -m * Y], [0, m, 0, 0, 0, m * X], [0, 0, m, m * Y, -m * X, 0],
                     [0, 0, m * Y, iE, -icp, 0], [0, 0, -m * X, -icp, iF, 0], [-m * Y, m * X, 0, 0, 0, iE + iF]])
    mp = sd.mass_properties(bd.from_beamdyn_frame(M_bd))
    assert mp.mass == m and np.allclose(mp.centre, (X, Y), rtol=1e-15)
    c = np.array([0.0, X, Y])
    J_ref = np.array([[iE + iF, 0, 0], [0, iE, -icp], [0, -icp, iF]])  # about e1 = x3, e2 = x1, e3 = x2
    assert np.allclose(mp.inertia, J_ref - m * (c @ c * np.eye(3) - np.outer(c, c)), rtol=1e-14)
    # a hand-written one-station file reads back as those matrices
    txt = ["hand", "made", "---", "2 station_total", "0 damp_type", "--- Stiffness-Proportional Damping ---",
           "mu", "(-)", "0 0 0 0 0 0", "--- Distributed Properties ---"]
    for eta in ("0.0", "1.0"):
        txt += [eta] + [" ".join(map(str, r)) for r in K_bd] + [""] + [" ".join(map(str, r)) for r in M_bd] + [""]
    (tmp_path / "h.dat").write_text("\n".join(txt))
    t = bd.read_beamdyn_blade(tmp_path / "h.dat")
    assert np.array_equal(t.stiffness[1], K_jfv) and np.array_equal(t.mass[0], bd.from_beamdyn_frame(M_bd))
    assert t.mu is None and "n_modes" not in t.meta


def _flap_edge(modes):
    return (modes.frequencies[modes.labels.index("bending-2")], modes.frequencies[modes.labels.index("bending-3")])


def test_5mw_blade_frequencies(blade):
    kp = bd.read_beamdyn_key_points(PRIMARY)
    model, params = bd.cantilever(blade, kp, n_elements=40, twist=True)
    flap, edge = _flap_edge(jf.solve_modes(model, params, n_modes=4))
    # found: 0.6879 Hz (-1.6 %) and 1.0827 Hz (+0.3 %)
    assert flap == pytest.approx(F_FLAP, rel=0.03)
    assert edge == pytest.approx(F_EDGE, rel=0.03)


def test_twist_by_law_rotation_equals_twisted_section_frames(blade):
    """The twist applied as rotate_law on the laws, or as section frames turned about e1.

    Stiffness is the same either way; the inertia differs at rounding-plus level: between
    the evaluation points it is interpolated after rotation in the first model, and turned
    with the nearer evaluation point's section frame in the second (5e-7 found)."""
    kp = bd.read_beamdyn_key_points(PRIMARY)
    n, L = 8, 61.5
    m1, p1 = bd.cantilever(blade, kp, n_elements=n, twist=True)
    z, ang = kp[:, 2] / L, -np.deg2rad(kp[:, 3])
    b = jf.ModelBuilder()
    ids = [b.add_node(("blade", k), (L * k / (2 * n), 0, 0)) for k in range(2 * n + 1)]
    Le = L / n
    for j in range(n):
        eta = ((j + 0.5) + np.array([-0.5, 0.5]) / np.sqrt(3)) * Le / L
        secs = sd.sections_at(blade, eta)
        frames = np.stack([sd.axis_rotation(np.interp(e, z, ang)) for e in eta])
        b.add_beam(("blade", "beam", j), ids[2 * j:2 * j + 3], secs[0], section_II=secs[1], orientation=frames)
    b.add_clamp(ids[0])
    m2, p2 = b.build()
    f1 = jf.solve_modes(m1, p1, n_modes=6).frequencies
    f2 = jf.solve_modes(m2, p2, n_modes=6).frequencies
    np.testing.assert_allclose(f1, f2, rtol=2e-6)
