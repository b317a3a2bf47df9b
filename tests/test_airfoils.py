"""Airfoil tables: the shipped NACA 0012 data against its source, periodic wrapping,
interpolation, differentiability, bad files, and the C81 reader."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jfvbeam import airfoils as af

D = np.pi / 180.0

# Spot values typed from the source file (byuflowlab/vawt-wake-model, NACA_0012.dat, i.e.
# Sheldahl & Klimas SAND80-2114, NACA 0012, Re = 360,000): (alpha deg, CL, CD).
SOURCE = [
    (0, 0.0, 0.0079),
    (5, 0.55, 0.0113),
    (10, 0.9811, 0.0184),
    (13, 0.2759, 0.0222),
    (16, 0.3792, 0.21),  # listed as a second "15" in the source file (see the CSV header)
    (27, 0.9846, 0.473),
    (45, 1.085, 1.075),
    (90, 0.07, 1.80),
    (135, -0.945, 1.085),
    (170, -0.85, 0.14),
    (180, 0.0, 0.025),
    (-10, -0.9811, 0.0184),
    (-100, 0.22, 1.75),
    (-170, 0.85, 0.14),
    (-180, 0.0, 0.025),
]


@pytest.fixture(scope="module")
def naca():
    return af.naca0012()


def test_shipped_table_shape_and_metadata(naca):
    assert isinstance(naca, af.AirfoilTable)
    n = naca.alpha.shape[0]
    assert n == 117 and naca.cl.shape == naca.cd.shape == naca.cm.shape == (n,)
    assert naca.alpha[0] == -np.pi and naca.alpha[-1] == np.pi
    assert np.all(np.diff(np.asarray(naca.alpha)) > 0)
    meta = af.naca0012_metadata()
    assert meta["reynolds"] == "360000" and meta["mach"] == "0"
    assert "SAND80-2114" in meta["source"] and "Sheldahl" in meta["source"]
    assert "byuflowlab/vawt-wake-model" in meta["read_from"]
    assert "cm" in meta["cm_gap"]
    # the table is a pytree of four leaves
    assert len(jax.tree_util.tree_leaves(naca)) == 4


@pytest.mark.parametrize("deg,cl,cd", SOURCE)
def test_spot_values_against_source(naca, deg, cl, cd):
    c = af.coefficients(naca, deg * D)
    assert float(c[0]) == pytest.approx(cl, abs=1e-14)
    assert float(c[1]) == pytest.approx(cd, abs=1e-14)
    assert float(c[2]) == 0.0


def test_symmetric_section_mirrors(naca):
    a = np.asarray(naca.alpha)
    np.testing.assert_allclose(a, -a[::-1], atol=1e-15)
    np.testing.assert_array_equal(np.asarray(naca.cl), -np.asarray(naca.cl)[::-1])
    np.testing.assert_array_equal(np.asarray(naca.cd), np.asarray(naca.cd)[::-1])


def test_reference_figures(naca):
    """references.md: slope ~6 /rad, CD(0) ~ 0.008, CD(90) ~ 2 (CLmax is lower at 360,000)."""
    cl = lambda a: float(af.coefficients(naca, a * D)[0])  # noqa: E731
    cd = lambda a: float(af.coefficients(naca, a * D)[1])  # noqa: E731
    slope = (cl(4.0) - cl(-4.0)) / (8.0 * D)
    assert slope == pytest.approx(0.11 / D, rel=1e-12)  # 6.30 /rad
    assert 5.5 < slope < 7.0
    assert cd(0.0) == pytest.approx(0.008, abs=5e-4)
    assert 1.7 < cd(90.0) < 2.1
    grid = np.linspace(0, 20, 2001)
    i = np.argmax([cl(a) for a in grid])
    assert grid[i] == pytest.approx(10.0) and cl(grid[i]) == pytest.approx(0.9811)


def test_wrapping_any_angle(naca):
    rng = np.random.default_rng(0)
    a = rng.uniform(-np.pi, np.pi, 50)
    ref = af.coefficients(naca, a)
    for k in (-3, -1, 1, 2, 5):
        got = af.coefficients(naca, a + 2 * np.pi * k)
        for r, g in zip(ref, got):
            np.testing.assert_allclose(g, r, atol=1e-12)
    # +pi and -pi give the same (periodic end values); shapes are kept
    c1, c2 = af.coefficients(naca, jnp.pi), af.coefficients(naca, -jnp.pi)
    assert all(float(x) == float(y) for x, y in zip(c1, c2))
    assert af.coefficients(naca, jnp.zeros((2, 3)))[0].shape == (2, 3)
    w = af.wrap_angle(jnp.array([np.pi, -np.pi, 3 * np.pi, 0.5]))
    np.testing.assert_allclose(w, [-np.pi, -np.pi, -np.pi, 0.5], atol=1e-15)


def test_continuous_and_periodic(naca):
    """No jumps anywhere, across +-pi included: |dc| <= max slope x d(alpha)."""
    a = np.linspace(-np.pi - 0.3, np.pi + 0.3, 40001)
    da = a[1] - a[0]
    slopes = [np.max(np.abs(np.diff(np.asarray(c)) / np.diff(np.asarray(naca.alpha)))) for c in naca[1:]]
    for c, s in zip(af.coefficients(naca, a), slopes):
        assert np.max(np.abs(np.diff(np.asarray(c)))) <= s * da * (1 + 1e-9) + 1e-15
    eps = 1e-12
    for lo, hi in zip(af.coefficients(naca, np.pi - eps), af.coefficients(naca, -np.pi + eps)):
        assert abs(float(lo) - float(hi)) < 1e-9


def test_linear_between_rows(naca):
    a, cl = np.asarray(naca.alpha), np.asarray(naca.cl)
    mid = 0.5 * (a[:-1] + a[1:])
    np.testing.assert_allclose(af.coefficients(naca, mid)[0], 0.5 * (cl[:-1] + cl[1:]), atol=1e-14)


def test_coefficients_equal_numpy_interp_at_and_between_the_rows(naca):
    """One shared index for cl, cd, cm (found by counting, no search loop) against numpy's
    own interpolation: at the table angles, just below and above them, and between."""
    a = np.asarray(naca.alpha)
    x = np.concatenate([a, np.nextafter(a, -np.inf)[1:], np.nextafter(a, np.inf)[:-1],
                        np.random.default_rng(3).uniform(-np.pi, np.pi, 2001)])
    wrapped = np.mod(x + np.pi, 2.0 * np.pi) - np.pi  # as coefficients wraps (exact to its round-off)
    for got, c in zip(af.coefficients(naca, x), naca[1:]):
        ref = np.interp(wrapped, a, np.asarray(c))
        np.testing.assert_allclose(np.asarray(got), ref, rtol=0, atol=4e-16 * np.max(np.abs(c)))


def test_jit_and_derivatives(naca):
    f = jax.jit(lambda t, x: af.coefficients(t, x)[0])
    assert float(f(naca, 3 * D)) == pytest.approx(0.33, abs=1e-14)
    dcl = jax.grad(lambda x: af.coefficients(naca, x)[0])(3.5 * D)
    assert float(dcl) == pytest.approx(0.11 / D, rel=1e-12)
    # derivative with respect to the table (a pytree): the two bracketing rows share it
    g = jax.grad(lambda t: af.coefficients(t, 3.25 * D)[0])(naca)
    i = int(np.searchsorted(np.asarray(naca.alpha), 3.25 * D))
    assert float(g.cl[i - 1]) == pytest.approx(0.75) and float(g.cl[i]) == pytest.approx(0.25)
    assert float(jnp.sum(jnp.abs(g.cd))) == 0.0
    # wrapped angles differentiate with slope 1
    assert float(jax.grad(lambda x: af.coefficients(naca, x)[0])(3.5 * D + 4 * np.pi)) == pytest.approx(0.11 / D, rel=1e-9)


# ---------------------------------------------------------------------------- CSV files

HEAD = "# source: test\n# reynolds: 1e6\n# mach: 0.1\n#   continued\nalpha_deg,cl,cd,cm\n"


def _write(tmp_path, rows, head=HEAD, name="t.csv"):
    p = tmp_path / name
    p.write_text(head + "".join(r + "\n" for r in rows))
    return p


GOOD = ["-180,0,0.02,0", "-90,-0.1,1.9,0.4", "0,0,0.01,0", "90,0.1,1.9,-0.4", "180,0,0.02,0"]


def test_load_csv_and_metadata(tmp_path):
    p = _write(tmp_path, GOOD)
    t = af.load_csv(p)
    np.testing.assert_allclose(t.alpha, [-np.pi, -np.pi / 2, 0, np.pi / 2, np.pi], atol=1e-15)
    np.testing.assert_allclose(t.cm, [0, 0.4, 0, -0.4, 0])
    meta = af.csv_metadata(p)
    assert meta == {"source": "test", "reynolds": "1e6", "mach": "0.1 continued"}
    t2 = af.from_arrays([-180, 0, 180], [0, 0, 0], [1, 2, 1])
    np.testing.assert_array_equal(t2.cm, 0.0)


@pytest.mark.parametrize(
    "rows,match",
    [
        (["-180,0,0.02,0", "0,0,0.01,0", "-10,0,0.01,0", "180,0,0.02,0"], r"line 8 \(alpha_deg = -10\).*increase"),
        (["-180,0,0.02,0", "0,0,0.01,0", "0,0,0.01,0", "180,0,0.02,0"], r"line 8 .*increase"),
        (["-170,0,0.02,0", "0,0,0.01,0", "180,0,0.02,0"], r"360 degrees"),
        (["-180,0,0.02,0", "0,0,0.01,0", "170,0,0.02,0"], r"360 degrees"),
        (["-180,0,0.02,0", "0,0,0.01,0", "180,0,0.03,0"], r"line 8 \(alpha_deg = 180\): cd .*periodic"),
        (["-180,0,0.02,0", "0,nan,0.01,0", "180,0,0.02,0"], r"line 7 \(alpha_deg = 0\): cl is nan"),
        (["-180,0,0.02,0", "0,0,inf,0", "180,0,0.02,0"], r"line 7 .*cd is inf"),
        (["-180,0,0.02,0", "0,0,0.01", "180,0,0.02,0"], r"line 7: expected 4 values"),
        (["-180,0,0.02,0", "0,zero,0.01,0", "180,0,0.02,0"], r"line 7: not a number"),
        (["-180,0,0.02,0", "180,0,0.02,0"], r"at least 3 rows"),
    ],
)
def test_bad_csv_names_the_row(tmp_path, rows, match):
    with pytest.raises(ValueError, match=match):
        af.load_csv(_write(tmp_path, rows))


def test_bad_csv_header(tmp_path):
    with pytest.raises(ValueError, match=r"line 1: expected the column header"):
        af.load_csv(_write(tmp_path, GOOD, head="alpha,cl,cd,cm\n"))
    with pytest.raises(ValueError, match="no column header"):
        af.load_csv(_write(tmp_path, [], head="# nothing\n"))
    with pytest.raises(ValueError, match=r"row 1 \(alpha_deg = 0\).*NaN"):
        af.from_arrays([-180, 0, 180], [0, np.nan, 0], [1, 1, 1])
    with pytest.raises(ValueError, match="different lengths"):
        af.from_arrays([-180, 0, 180], [0, 0], [1, 1, 1])


# ---------------------------------------------------------------------------- C81 files


def _f7(x, fmt="7.4f"):
    s = format(x, fmt)
    assert len(s) == 7, s
    return s


def _c81_rows(alpha, vals):
    """One C81 row: 10F7.0 then (7x, 9F7.0) continuation lines."""
    fields = [_f7(alpha, "7.2f")] + [_f7(v) for v in vals]
    lines = ["".join(fields[:10])]
    rest = fields[10:]
    while rest:
        lines.append(" " * 7 + "".join(rest[:9]))
        rest = rest[9:]
    return lines


def _c81_vector(vals):
    f = [_f7(v) for v in vals]
    return [" " * 7 + "".join(f[i : i + 9]) for i in range(0, len(f), 9)]


def _c81_fixed(machs, tables):
    """tables: three lists of (alpha_deg, [values per Mach])."""
    dims = []
    for t in tables:
        dims += [len(machs), len(t)]
    lines = ["TEST AIRFOIL".ljust(30) + "".join(f"{n:2d}" for n in dims)]
    for t in tables:
        lines += _c81_vector(machs)
        for a, vals in t:
            lines += _c81_rows(a, vals)
    return "\n".join(lines) + "\n"


def _lift(a, m):
    return 0.1 * np.sin(np.deg2rad(a)) * (1 + m)


def test_c81_fixed_format_many_mach_columns(tmp_path):
    machs = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]  # 11: continuation lines
    al = [-180, -90, -10, 0, 10, 90, 180]
    ad = [-180, 0, 180]
    am = [-180, -45, 45, 180]
    cl = [(a, [round(_lift(a, m), 4) for m in machs]) for a in al]
    cd = [(a, [round(0.02 + 0.01 * m + (a == 0) * 0.001, 4) for m in machs]) for a in ad]
    cm = [(a, [round(-0.001 * np.sin(np.deg2rad(2 * a)) * (1 - m), 4) for m in machs]) for a in am]
    p = tmp_path / "t.c81"
    p.write_text(_c81_fixed(machs, [cl, cd, cm]))
    t = af.load_c81(p)  # lowest Mach column
    np.testing.assert_allclose(np.rad2deg(np.asarray(t.alpha)), sorted(set(al + ad + am)), atol=1e-12)
    for a, vals in cl:
        assert float(af.coefficients(t, a * D)[0]) == pytest.approx(vals[0], abs=1e-13)
    assert float(af.coefficients(t, 0.0)[1]) == pytest.approx(0.021)
    assert float(af.coefficients(t, 45 * D)[2]) == pytest.approx(-0.001)
    # Mach interpolation between columns 0.3 and 0.4, and a column past the first line
    t2 = af.load_c81(p, mach=0.35)
    v3, v4 = cl[4][1][3], cl[4][1][4]
    assert float(af.coefficients(t2, 10 * D)[0]) == pytest.approx(0.5 * (v3 + v4), abs=1e-13)
    t3 = af.load_c81(p, mach=1.0)
    assert float(af.coefficients(t3, 10 * D)[0]) == pytest.approx(cl[4][1][10], abs=1e-13)
    assert float(af.coefficients(t3, 0.0)[1]) == pytest.approx(cd[1][1][10], abs=1e-13)


def test_c81_free_format(tmp_path):
    text = (
        "free airfoil; 2 3 1 3 1 3\n"
        "0.0 0.5\n"
        "-180 0 0\n0 0.1 0.2\n180 0 0\n"
        "0.0\n"
        "-180 0.02\n0 0.01\n180 0.02\n"
        "0.0\n"
        "-180 0\n0 0\n180 0\n"
    )
    p = tmp_path / "f.c81"
    p.write_text(text)
    t = af.load_c81(p, mach=0.25)
    assert float(af.coefficients(t, 0.0)[0]) == pytest.approx(0.15)
    assert float(af.coefficients(t, 0.0)[1]) == pytest.approx(0.01)
    p.write_text("# FREE FORMAT\n" + text)
    assert float(af.coefficients(af.load_c81(p), 0.0)[0]) == pytest.approx(0.1)


def test_c81_errors(tmp_path):
    machs = [0.0]
    cl = [(-180, [0.0]), (0, [0.0]), (170, [0.1])]
    good = [(-180, [0.0]), (0, [0.0]), (180, [0.0])]
    p = tmp_path / "bad.c81"
    p.write_text(_c81_fixed(machs, [cl, good, good]))
    with pytest.raises(ValueError, match=r"360 degrees.*cl table, line 5 \(alpha_deg = 170\)"):
        af.load_c81(p)
    cd = [(-180, [0.02]), (0, [0.01]), (180, [0.03])]
    p.write_text(_c81_fixed(machs, [good, cd, good]))
    with pytest.raises(ValueError, match=r"cd table, line 9 \(alpha_deg = 180\): cd = 0.03.*periodic"):
        af.load_c81(p)
    p.write_text("TEST".ljust(30) + " 1 3 1 3 1 3\n" + " " * 7 + "  0.00\n")
    with pytest.raises(ValueError, match="unexpected end of file"):
        af.load_c81(p)
    p.write_text("TEST".ljust(30) + " 1 x\n")
    with pytest.raises(ValueError, match="line 1: C81 header"):
        af.load_c81(p)
