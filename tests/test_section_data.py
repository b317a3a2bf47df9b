"""Section-law transformations (shift of the reference axis, rotation of the section axes),
6x6 mass matrices, spanwise tables.  Expected values are hand-derived in the comments."""

import numpy as np
import pytest

import jfvbeam as jf
from jfvbeam import section_data as sd

EA, GA2, GA3, GJ, EI2, EI3 = 2.0e8, 3.0e7, 2.0e7, 4.0e5, 6.0e5, 9.0e6
DIAG = np.diag([EA, GA2, GA3, GJ, EI2, EI3])
rng = np.random.default_rng(7)


def random_spd():
    A = rng.normal(size=(6, 6))
    return A @ A.T + 6 * np.eye(6)


def random_rotation():
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def rel(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b))


def test_shifted_isotropic_section_coupling_terms():
    # centroid (= shear centre) at c = (0, yc, zc) from the new reference line, i.e. the
    # reference line moves by -c.  Centroid strains: eps1 + k2 zc - k3 yc, eps2 - k1 zc,
    # eps3 + k1 yc, so the energy gives the entries below.
    yc, zc = 0.12, -0.05
    D = sd.shift_law(DIAG, (-yc, -zc))
    E = DIAG.copy()
    E[0, 4] = E[4, 0] = EA * zc
    E[0, 5] = E[5, 0] = -EA * yc
    E[4, 4] = EI2 + EA * zc**2
    E[5, 5] = EI3 + EA * yc**2
    E[4, 5] = E[5, 4] = -EA * yc * zc
    E[1, 3] = E[3, 1] = -GA2 * zc
    E[2, 3] = E[3, 2] = GA3 * yc
    E[3, 3] = GJ + GA2 * zc**2 + GA3 * yc**2
    assert rel(D, E) < 1e-14
    assert rel(D, jf.stiffness_from_constants(EA, GA2, GA3, GJ, EI2, EI3, elastic_centre=(yc, zc))) < 1e-14
    assert np.allclose(sd.tension_centre(D), (yc, zc), rtol=1e-13)
    assert np.allclose(sd.shear_centre(D), (yc, zc), rtol=1e-13)


def test_shear_centre_shift_couples_shear_and_torsion():
    # shear centre at s = (ys, zs), elastic centre on the reference line: only the shear
    # rows see s: eps2 - k1 zs, eps3 + k1 ys.
    ys, zs = -0.03, 0.02
    D = jf.stiffness_from_constants(EA, GA2, GA3, GJ, EI2, EI3, shear_centre=(ys, zs))
    assert D[1, 3] == pytest.approx(-GA2 * zs, rel=1e-14)
    assert D[2, 3] == pytest.approx(GA3 * ys, rel=1e-14)
    assert D[3, 3] == pytest.approx(GJ + GA2 * zs**2 + GA3 * ys**2, rel=1e-14)
    assert np.all(D[0, 1:] == 0) and np.all(D[4:, 4:] == DIAG[4:, 4:])
    assert np.allclose(sd.shear_centre(D), (ys, zs), rtol=1e-13)
    assert np.allclose(sd.tension_centre(D), (0.0, 0.0), atol=1e-15)
    # about the shear centre, shear and torsion decouple (and the elastic centre is at -s)
    Ds = sd.shift_law(D, (ys, zs))
    assert np.max(np.abs(Ds[1:3, 3])) < 1e-12 * GA2 * 0.03
    assert Ds[3, 3] == pytest.approx(GJ, rel=1e-12)
    assert np.allclose(sd.tension_centre(Ds), (-ys, -zs), rtol=1e-12)


def test_rotation_by_90_degrees_swaps_axes():
    # e2' = e3, e3' = -e2: EI about e2' is EI3, GA along e2' is GA3
    D = sd.rotate_law(DIAG, np.pi / 2)
    assert rel(D, np.diag([EA, GA3, GA2, GJ, EI3, EI2])) < 1e-15
    Q = sd.axis_rotation(np.pi / 2)
    assert np.allclose(Q[:, 1], (0, 0, 1), atol=1e-16) and np.allclose(Q[:, 2], (0, -1, 0), atol=1e-16)


def test_round_trips():
    for _ in range(5):
        D, r, a, Q = random_spd(), rng.normal(size=2) * 0.3, rng.normal(), random_rotation()
        assert rel(sd.shift_law(sd.shift_law(D, r), -r), D) < 1e-13
        assert rel(sd.rotate_law(sd.rotate_law(D, a), -a), D) < 1e-13
        assert rel(sd.rotate_law(sd.rotate_law(D, Q), Q.T), D) < 1e-13
        assert rel(sd.rotate_law(sd.rotate_law(D, a), a), sd.rotate_law(D, 2 * a)) < 1e-13


def test_transformations_preserve_strain_energy():
    for _ in range(5):
        D, r, Q = random_spd(), rng.normal(size=2) * 0.3, random_rotation()
        psi = rng.normal(size=6)
        U = psi @ D @ psi
        psi_s = sd.transfer_matrix(r) @ psi  # the same deformation seen from the shifted line
        assert sd.shift_law(D, r) @ psi_s @ psi_s == pytest.approx(U, rel=1e-13)
        Q6 = np.kron(np.eye(2), Q)
        psi_r = Q6.T @ psi  # components in the turned axes
        assert sd.rotate_law(D, Q) @ psi_r @ psi_r == pytest.approx(U, rel=1e-13)


def test_mass_matrix_conversion_shift_and_rotation():
    J = np.array([[3.0, 0.1, -0.2], [0.1, 1.0, 0.05], [-0.2, 0.05, 2.0]])
    mp = jf.MassProperties(7.0, (0.04, -0.02), J)
    M = sd.mass_matrix(mp)
    back = sd.mass_properties(M)
    assert back.mass == 7.0 and np.allclose(back.centre, mp.centre, rtol=1e-15, atol=0)
    assert rel(back.inertia, J) < 1e-15
    # the centre of mass seen from a point moved by r is c - r; J about the centre unchanged
    r = np.array([0.1, 0.03])
    Ms = sd.shift_mass(M, r)
    assert rel(Ms, jf.MassProperties(7.0, tuple(np.array(mp.centre) - r), J).matrix()) < 1e-14
    # rotation: centre and inertia in the turned axes
    a = 0.7
    Q = sd.axis_rotation(a)
    c3 = Q.T @ np.array([0.0, *mp.centre])
    assert rel(sd.rotate_mass(M, a), jf.MassProperties(7.0, tuple(c3[1:]), Q.T @ J @ Q).matrix()) < 1e-14
    # not of the form [[m I, -m c~], [m c~, J]]: centre of mass along the axis
    bad = jf.MassProperties(7.0).matrix()
    bad[3:, :3] += 7.0 * sd.skew((0.1, 0, 0))
    bad[:3, 3:] -= 7.0 * sd.skew((0.1, 0, 0))
    with pytest.raises(jf.ModelError, match="axial"):
        sd.mass_properties(bad)


def table2():
    K = np.stack([DIAG, 0.5 * DIAG])
    M = np.stack([jf.MassProperties(10.0, (0.0, 0.02), np.diag([2.0, 0.5, 1.5])).matrix(),
                  jf.MassProperties(6.0, (0.0, 0.0), np.diag([1.0, 0.2, 0.8])).matrix()])
    return sd.SectionTable([0.0, 1.0], K, M)


def test_table_interpolation_and_sections():
    t = table2()
    assert rel(t.stiffness_at(0.25)[0], 0.875 * DIAG) < 1e-15
    Mq = 0.75 * t.mass[0] + 0.25 * t.mass[1]
    assert rel(t.mass_at([0.25])[0], Mq) < 1e-15
    with pytest.raises(jf.ModelError, match="outside"):
        t.stiffness_at(1.1)
    (s,) = sd.sections_at(t, [0.25])
    assert rel(s.stiffness, 0.875 * DIAG) < 1e-15 and rel(s.mass.matrix(), Mq) < 1e-14
    assert s.mass.mass == pytest.approx(9.0) and s.mass.centre[1] == pytest.approx(0.75 * 10 * 0.02 / 9.0)


def test_beam_line_from_table_laws_at_evaluation_points():
    t = table2()
    b = jf.ModelBuilder()
    ids = sd.beam_line_from_table(b, "L", (0, 0, 0), (2.0, 0, 0), 3, t)
    b.add_clamp(ids[0])
    m, p = b.build()
    K = np.asarray(p.beams.stiffness)
    Le = 2.0 / 3
    for j in range(3):
        for k, xi in enumerate((-1 / np.sqrt(3), 1 / np.sqrt(3))):
            eta = (j + 0.5 + 0.5 * xi) * Le / 2.0
            assert rel(K[m.beam(("L", "beam", j)), k], (1 - 0.5 * eta) * DIAG) < 1e-14
    assert np.allclose(np.asarray(p.beams.mass.mass)[m.beam(("L", "beam", 0))],
                       10 - 4 * (0.5 + 0.5 * np.array([-1, 1]) / np.sqrt(3)) * Le / 2)


def test_cantilever_about_shifted_axis_with_offsets():
    """The same physical beam: nodes on the centroid line with the centroidal law, or the same
    nodes with offsets a that move the reference line to C + a and the law shift_law(D, a)."""
    a = np.array([0.0, 0.08, -0.05])
    D = sd.rotate_law(DIAG, 0.3)  # principal axes turned: couplings in both planes
    b = jf.ModelBuilder()
    A = b.add_beam_line("A", (0, 0, 0), (2.0, 0, 0), 4, jf.Section(D))
    nb = [b.add_node(("B", k), (2.0 * k / 8, 0, 0)) for k in range(9)]
    for j in range(4):
        b.add_beam(("B", "beam", j), nb[2 * j:2 * j + 3], jf.Section(sd.shift_law(D, a[1:])),
                   offsets=np.tile(a, (3, 1)))
    for ids in (A, nb):
        b.add_clamp(ids[0])
        b.add_force(ids[-1], force=(2.0e4, 6.0e4, -4.0e4), couple=(1.0e4, 1.0e4, 0.0), load_id=ids[0])
    m, p = b.build()
    iA, iB = [m.node(i) for i in A], [m.node(i) for i in nb]
    lin = jf.solve_linear_static(m, p)
    assert rel(lin.displacement[iB], lin.displacement[iA]) < 1e-9
    assert rel(lin.rotation_vector[iB], lin.rotation_vector[iA]) < 1e-9
    sol = jf.solve_static(m, p, steps=4)  # nonlinear: tip displacement 6 % of the length
    assert np.abs(sol.displacement[iA[-1]]).max() > 0.05 * 2.0
    assert rel(sol.displacement[iB], sol.displacement[iA]) < 1e-6  # 1e-7 found: Newton tolerance level
