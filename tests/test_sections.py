"""Section laws (jfvbeam.sections): engineering constants, centre offsets, validation.

Ordering (section frame): strains (eps1, gamma2, gamma3, kappa1, kappa2, kappa3), forces
(T1, T2, T3, M1, M2, M3); theta = D psi.

Hand derivation of the offset couplings (small strains, section frame, reference line at the
origin of the section plane, a section point at r = (0, y, z)):

* Elastic centre at (yc, zc).  A rotation phi of the section about the reference line moves
  the point r by phi x r, whose axial component is phi2 z - phi3 y.  Hence the axial strain at
  the elastic centre is ``eps_c = eps1 + zc kappa2 - yc kappa3``.  With the axial force
  ``N = EA eps_c`` acting at the elastic centre and EI2, EI3 about that centre, the moments
  about the reference line are ``M2 = EI2 kappa2 + zc N`` and ``M3 = EI3 kappa3 - yc N``.  So

      D[0,0] = EA,  D[0,4] = EA zc,  D[0,5] = -EA yc,
      D[4,4] = EI2 + EA zc^2,  D[5,5] = EI3 + EA yc^2,  D[4,5] = -EA yc zc.

* Shear centre at (ys, zs).  A twist phi1 moves the point r by phi1 e1 x r = phi1 (-z e2 + y e3),
  so the shear strains at the shear centre are ``gamma2_s = gamma2 - zs kappa1`` and
  ``gamma3_s = gamma3 + ys kappa1``; with T2 = GA2 gamma2_s, T3 = GA3 gamma3_s at the shear
  centre and GJ about it, the torque about the reference line is
  ``M1 = GJ kappa1 - zs T2 + ys T3``.  So

      D[1,3] = -GA2 zs,  D[2,3] = GA3 ys,  D[3,3] = GJ + GA2 zs^2 + GA3 ys^2.

Both are checked entry by entry, through the strain energy written at the centres, and
through their physical meaning: an axial force through the elastic centre causes no
curvature; a shear force through the shear centre causes no twist.
"""

import re

import numpy as np
import pytest

import jfvbeam as jf

C = dict(EA=3.0e7, GA2=1.1e6, GA3=0.7e6, GJ=2.0e3, EI2=5.0e3, EI3=9.0e3)


def test_from_constants_is_diagonal():
    D = np.asarray(jf.Section.from_constants(**C).stiffness)
    np.testing.assert_array_equal(D, np.diag([C["EA"], C["GA2"], C["GA3"], C["GJ"], C["EI2"], C["EI3"]]))
    np.testing.assert_array_equal(jf.stiffness_from_constants(*C.values()), D)


def hand_D(EA, GA2, GA3, GJ, EI2, EI3, yc, zc, ys, zs):
    """The law about the reference line, written from the derivation in the module docstring."""
    D = np.zeros((6, 6))
    D[0, 0] = EA
    D[1, 1], D[2, 2] = GA2, GA3
    D[0, 4] = D[4, 0] = EA * zc
    D[0, 5] = D[5, 0] = -EA * yc
    D[4, 4] = EI2 + EA * zc**2
    D[5, 5] = EI3 + EA * yc**2
    D[4, 5] = D[5, 4] = -EA * yc * zc
    D[1, 3] = D[3, 1] = -GA2 * zs
    D[2, 3] = D[3, 2] = GA3 * ys
    D[3, 3] = GJ + GA2 * zs**2 + GA3 * ys**2
    return D


@pytest.mark.parametrize("yc,zc,ys,zs", [(0.0, 0.05, 0.0, 0.0), (0.03, 0.0, 0.0, 0.0), (0.03, -0.05, 0.0, 0.0),
                                         (0.0, 0.0, 0.02, 0.0), (0.0, 0.0, 0.0, -0.04),
                                         (0.03, -0.05, -0.02, 0.04)])
def test_centre_offsets_give_hand_derived_coupling(yc, zc, ys, zs):
    kw = dict(elastic_centre=(yc, zc))
    if (ys, zs) != (0.0, 0.0):
        kw["shear_centre"] = (ys, zs)
    D = np.asarray(jf.Section.from_constants(**C, **kw).stiffness)
    if "shear_centre" not in kw:  # default: shear centre = elastic centre
        ys, zs = yc, zc
    Dh = hand_D(*C.values(), yc, zc, ys, zs)
    np.testing.assert_allclose(D, Dh, rtol=1e-14, atol=1e-14 * np.abs(Dh).max())
    assert np.all(np.linalg.eigvalsh(D) > 0)


def test_coupling_energy_and_physical_meaning():
    yc, zc, ys, zs = 0.03, -0.05, -0.02, 0.04
    EA, GA2, GA3, GJ, EI2, EI3 = C.values()
    D = np.asarray(jf.Section.from_constants(**C, elastic_centre=(yc, zc), shear_centre=(ys, zs)).stiffness)
    rng = np.random.default_rng(3)
    for psi in rng.normal(size=(10, 6)) * np.array([1e-4, 1e-4, 1e-4, 1e-2, 1e-2, 1e-2]):
        e1, g2, g3, k1, k2, k3 = psi
        # energy per unit length written at the centres (module docstring)
        eps_c = e1 + zc * k2 - yc * k3
        g2s, g3s = g2 - zs * k1, g3 + ys * k1
        W = 0.5 * (EA * eps_c**2 + GA2 * g2s**2 + GA3 * g3s**2 + GJ * k1**2 + EI2 * k2**2 + EI3 * k3**2)
        np.testing.assert_allclose(0.5 * psi @ D @ psi, W, rtol=1e-13)
    # an axial force N through the elastic centre: theta = (N, 0, 0, 0, zc N, -yc N) -> pure extension
    N = 123.0
    psi = np.linalg.solve(D, [N, 0, 0, 0, zc * N, -yc * N])
    np.testing.assert_allclose(psi, [N / EA, 0, 0, 0, 0, 0], rtol=0, atol=1e-12 * N / EA)
    # a shear force V through the shear centre: torque about the reference line = ys T3 - zs T2 -> no twist
    V2, V3 = 17.0, -11.0
    psi = np.linalg.solve(D, [0, V2, V3, ys * V3 - zs * V2, 0, 0])
    np.testing.assert_allclose(psi, [0, V2 / GA2, V3 / GA3, 0, 0, 0], rtol=0, atol=1e-12 * abs(V2) / GA2)


def _builder_with_nodes():
    b = jf.ModelBuilder()
    for k in range(3):
        b.add_node(("n", k), (0.5 * k, 0.0, 0.0))
    return b


BAD_LAWS = {
    "non-symmetric": lambda D: D + np.outer(np.eye(6)[0], np.eye(6)[4]) * 1e-3 * D[0, 0],
    "indefinite": lambda D: D - 2.0 * D[3, 3] * np.outer(np.eye(6)[3], np.eye(6)[3]),
    "singular": lambda D: D * (np.arange(6) != 5)[:, None] * (np.arange(6) != 5)[None, :],
    "non-finite": lambda D: np.where(np.eye(6, dtype=bool) & (np.arange(6) == 2)[:, None], np.nan, D),
    "wrong shape": lambda D: D[:5, :5],
}


@pytest.mark.parametrize("kind", list(BAD_LAWS))
@pytest.mark.parametrize("which", ["I", "II"])
def test_invalid_law_raises_model_error_naming_the_beam(kind, which):
    D0 = np.asarray(jf.Section.from_constants(**C).stiffness)
    bad = BAD_LAWS[kind](D0.copy())
    good = jf.Section(D0)
    b = _builder_with_nodes()
    beam_id = ("wing", "spar", 7)
    sec, sec2 = (jf.Section(bad), good) if which == "I" else (good, jf.Section(bad))
    with pytest.raises(jf.ModelError, match=re.escape(repr(beam_id))):
        b.add_beam(beam_id, [("n", 0), ("n", 1), ("n", 2)], sec, section_II=sec2)
    # the good law is accepted
    b.add_beam("ok", [("n", 0), ("n", 1), ("n", 2)], good)


def test_indefinite_from_constants_raises():
    b = _builder_with_nodes()
    with pytest.raises(jf.ModelError, match="beam 'b1'"):
        b.add_beam("b1", [("n", 0), ("n", 1), ("n", 2)], jf.Section.from_constants(**{**C, "GA3": -1.0}))
    with pytest.raises(jf.ModelError, match="beam 'b2'"):
        b.add_beam("b2", [("n", 0), ("n", 1), ("n", 2)], jf.Section.from_constants(**{**C, "EI2": 0.0}))
