"""Gradients of static, modal and dynamic responses against central finite differences.

Every derivative comes from the implicit function theorem (static equilibrium, each time
step's Newton solve) or from eigenvalue sensitivities, in forward (``jax.jvp``) and
reverse (``jax.grad`` / ``jax.vjp``) mode.  Independent references:

* central finite differences of the same forward model, with the step chosen by a sweep
  over five decades and second- and fourth-order stencils (the best agreement must reach
  1e-6 relative: the truncation error falls like e^2 or e^4 and round-off rises like
  eps / e, so a sweep finds the smooth regime without hand tuning);
* exact identities where they exist: a linear cantilever's tip compliance
  ``L^3 / 3 EI + L / GA`` (the FV beam is exact for end loads), and the homogeneity of
  the frequencies, ``f(c D) = sqrt(c) f(D)`` so that ``sum_ij D_ij df/dD_ij = f / 2``.

Forward and reverse mode must agree to 1e-10 relative (they evaluate the same linear
maps in a different order).  Parameters and directions are random (fixed seed), over all
entries of the 6x6 section laws, node positions (reference geometry), offsets, loads and
masses.  Compiled functions are shared through module fixtures.
"""

from __future__ import annotations

import os
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jfvbeam as jf
import jfvbeam.timefunctions as tf
from jfvbeam import _config
from jfvbeam.analyses.dynamic import trajectory
from jfvbeam.analyses.modal import eigen_structure, eigenvalues, natural_frequencies
from jfvbeam.analyses.static import equilibrium
from jfvbeam.sweeps import stack, sweep

RNG = np.random.default_rng(20261217)
STEPS = 10.0 ** -np.arange(2.0, 7.5, 0.5)


def zeros_like(p):
    return jax.tree_util.tree_map(jnp.zeros_like, p)


def axpy(a, x, y):
    return jax.tree_util.tree_map(lambda u, v: u + a * v, y, x)


def fd_best(f, p, dp, ref):
    """Best relative agreement of central differences of ``f`` along ``dp`` with ``ref``:
    the 3-point and the 5-point (fourth-order, larger steps, less round-off) stencils."""
    ref = np.asarray(ref)
    scale = np.max(np.abs(ref))
    errs = []
    for e in STEPS:
        fp, fm = np.asarray(f(axpy(e, dp, p))), np.asarray(f(axpy(-e, dp, p)))
        errs.append(np.max(np.abs((fp - fm) / (2 * e) - ref)) / scale)
        if e >= 1e-4:
            fp2, fm2 = np.asarray(f(axpy(2 * e, dp, p))), np.asarray(f(axpy(-2 * e, dp, p)))
            fd4 = (8 * (fp - fm) - (fp2 - fm2)) / (12 * e)
            errs.append(np.max(np.abs(fd4 - ref)) / scale)
    return min(errs)


def rev_dot(f, p, dp):
    """Reverse-mode directional derivatives ``J dp``, one vjp per output component."""
    y, vjp = jax.vjp(f, p)
    y = np.asarray(y)
    out = np.zeros(y.size)
    for k in range(y.size):
        (g,) = vjp(jnp.zeros(y.size).at[k].set(1.0).reshape(y.shape))
        out[k] = sum(float(jnp.sum(a * b)) for a, b in zip(jax.tree_util.tree_leaves(g), jax.tree_util.tree_leaves(dp)))
    return out.reshape(y.shape)


def check_gradient(f, p, dp, label, jvp=None):
    """Forward mode against central differences (1e-6) and against reverse mode (1e-10)."""
    jvp = jvp or (lambda p, d: jax.jvp(f, (p,), (d,))[1])
    fw = np.asarray(jvp(p, dp))
    rv = rev_dot(f, p, dp)
    err = fd_best(f, p, dp, fw)
    print(f"{label}: finite differences {err:.2e}, forward vs reverse {np.max(np.abs(fw - rv)) / np.max(np.abs(fw)):.2e}")
    assert err < 1e-6
    assert np.max(np.abs(fw - rv)) <= 1e-10 * np.max(np.abs(fw))


def sym_perturbation(D, rel):
    """A random symmetric perturbation of each 6x6 law, entries scaled by sqrt(D_ii D_jj)."""
    A = RNG.standard_normal(D.shape)
    A = 0.5 * (A + np.swapaxes(A, -1, -2))
    d = np.sqrt(np.abs(np.einsum("...ii->...i", np.asarray(D))))
    return jnp.asarray(rel * A * d[..., :, None] * d[..., None, :])


def direction(p, kind):
    """A random direction in one kind of parameter (relative size about 1)."""
    dp = zeros_like(p)
    if kind == "stiffness":
        return dp._replace(beams=dp.beams._replace(stiffness=sym_perturbation(p.beams.stiffness, 1.0)))
    if kind == "geometry":
        return dp._replace(nodes=dp.nodes._replace(position=jnp.asarray(0.05 * RNG.standard_normal(p.nodes.position.shape))))
    if kind == "offset":
        return dp._replace(beams=dp.beams._replace(offset=jnp.asarray(0.02 * RNG.standard_normal(p.beams.offset.shape))))
    if kind == "loads":
        lp = dp.loads._replace(dead=jnp.asarray(RNG.standard_normal(p.loads.dead.shape)) * jnp.abs(p.loads.dead).max())
        return dp._replace(loads=lp)
    if kind == "mass":
        sm = p.beams.mass
        return dp._replace(beams=dp.beams._replace(mass=dp.beams.mass._replace(
            mass=jnp.asarray(RNG.uniform(0.2, 1.0, sm.mass.shape)) * sm.mass)))
    if kind == "body":
        return dp._replace(bodies=dp.bodies._replace(mass=jnp.asarray(RNG.uniform(0.5, 1.0, p.bodies.mass.shape))
                                                     * p.bodies.mass))
    raise ValueError(kind)


def coupled_section(mass=None):
    D = jf.stiffness_from_constants(1e5, 2e4, 1.5e4, 8.0, 12.0, 10.0)
    D[0, 3] = D[3, 0] = 2.0  # extension-twist coupling
    D[3, 4] = D[4, 3] = 1.5  # bending-twist coupling
    return jf.Section(D, mass=mass)


# ----------------------------------------------------------------------------------------
# static
# ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def cantilever():
    """Nonlinear coupled cantilever: 12 % tip deflection, 0.2 rad tip rotations."""
    b = jf.ModelBuilder()
    ids = b.add_beam_line("c", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 3, coupled_section())
    b.add_clamp(ids[0])
    b.add_force(ids[-1], force=(0.5, 1.2, 0.8), couple=(0.3, 0.0, 0.0), load_id="tip")
    m, p = b.build()
    tip = m.node(ids[-1])

    def response(p):
        e = equilibrium(m, p, steps=3)
        u = e.state.x[tip] - p.nodes.position[tip]
        return jnp.concatenate([u, e.sections.theta[0, 0, 3:]])  # tip displacement, root moment

    return m, p, jax.jit(response), ids


@pytest.mark.parametrize("kind", ["stiffness", "geometry", "offset", "loads"])
def test_static_gradient_against_finite_differences(cantilever, kind):
    m, p, f, _ = cantilever
    check_gradient(f, p, direction(p, kind), kind, jax.jit(lambda p, d: jax.jvp(f, (p,), (d,))[1]))


def test_static_status_is_success(cantilever):
    m, p, _, _ = cantilever
    assert int(jax.jit(lambda p: equilibrium(m, p, steps=3).status)(p)) == jf.Status.SUCCESS


def test_linear_compliance_gradient_exact():
    """Tip deflection v = F (L^3/3EI + L/GA): dv/dEI and dv/dGA exact (machine precision)."""
    EI, GA, F, L = 2e4, 5e5, 1e-3, 1.0
    b = jf.ModelBuilder()
    ids = b.add_beam_line("c", (0.0, 0.0, 0.0), (L, 0.0, 0.0), 2, jf.Section.from_constants(1e8, GA, GA, 1e4, EI, EI))
    b.add_clamp(ids[0])
    b.add_force(ids[-1], force=(0.0, F, 0.0))
    m, p = b.build()
    tip = m.node(ids[-1])

    def v(scale):  # uniform scales of EI3 and GA2
        D = p.beams.stiffness.at[..., 5, 5].multiply(scale[0]).at[..., 1, 1].multiply(scale[1])
        e = equilibrium(m, p._replace(beams=p.beams._replace(stiffness=D)))
        return e.state.x[tip, 1]

    g = jax.jit(jax.grad(v))(jnp.ones(2))
    # the load is tiny (v / L = 2e-8): the nonlinear solution is the linear one to 1e-15
    assert g[0] == pytest.approx(-F * L**3 / (3 * EI), rel=1e-12)
    assert g[1] == pytest.approx(-F * L / GA, rel=1e-12)


@pytest.fixture(scope="module")
def jointed():
    """A clamped beam and a second beam joined by a spherical hinge, its far end on a
    revolute hinge to the ground; loads on the joint and mid-span."""
    b = jf.ModelBuilder()
    a = b.add_beam_line("a", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 2, coupled_section())
    c = b.add_beam_line("b", (1.0, 0.0, 0.0), (2.0, 0.2, 0.0), 2, coupled_section())
    b.add_clamp(a[0])
    b.add_spherical_hinge("ball", a[-1], c[0], position=(1.0, 0.0, 0.0))
    b.add_revolute_hinge("pin", c[-1], None, position=(2.0, 0.2, 0.0), axis=(0.0, 0.0, 1.0))
    b.add_force(a[-1], force=(0.0, 0.3, 1.0), load_id="j")
    b.add_force(c[2], force=(0.4, 0.0, -0.6), load_id="mid")
    m, p = b.build()

    def response(p):
        e = equilibrium(m, p, steps=2)
        from jfvbeam.analyses.static import joint_reactions

        jr = joint_reactions(m, p, e.state, e.multipliers)
        return jnp.concatenate([(e.state.x - p.nodes.position)[m.node(c[2])], jr[0, :3], jr[1, 3:]])

    return m, p, jax.jit(response)


@pytest.mark.parametrize("kind", ["stiffness", "geometry", "loads"])
def test_static_gradient_with_joints(jointed, kind):
    m, p, f = jointed
    check_gradient(f, p, direction(p, kind), f"joints, {kind}")


def test_static_gradient_cost(cantilever):
    """The IFT gradient costs about one extra linear solve (loose: < 10x the forward)."""
    m, p, f, _ = cantilever
    g = jax.jit(jax.grad(lambda p: f(p)[1]))
    jax.block_until_ready(g(p))
    jax.block_until_ready(f(p))

    def best(fn):
        ts = []
        for _ in range(5):
            t = time.perf_counter()
            jax.block_until_ready(fn(p))
            ts.append(time.perf_counter() - t)
        return min(ts)

    tf_, tg = best(f), best(g)
    print(f"forward {tf_ * 1e3:.2f} ms, gradient {tg * 1e3:.2f} ms, ratio {tg / tf_:.2f}")
    assert tg < 10 * tf_


# ----------------------------------------------------------------------------------------
# modal
# ----------------------------------------------------------------------------------------
MASS = jf.MassProperties(0.8, (0.0, 0.0), np.diag([1e-3, 5e-4, 5e-4]))


@pytest.fixture(scope="module")
def modal():
    b = jf.ModelBuilder()
    ids = b.add_beam_line("c", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 4, coupled_section(MASS))
    b.add_clamp(ids[0])
    m, p = b.build(beam_inertia="consistent")
    S = eigen_structure(m, p)
    f = jax.jit(lambda p: natural_frequencies(eigenvalues(m, p, n_modes=5, structure=S))[0])
    return m, p, f


def test_frequency_homogeneity_exact(modal):
    """f(c D) = sqrt(c) f(D): sum D . df/dD = f / 2 for every mode (machine precision)."""
    m, p, f = modal
    J = jax.jit(jax.jacrev(f))(p)
    Jd = np.asarray(J.beams.stiffness)
    lhs = Jd.reshape(Jd.shape[0], -1) @ np.asarray(p.beams.stiffness).reshape(-1)
    np.testing.assert_allclose(lhs, np.asarray(f(p)) / 2, rtol=1e-10)


@pytest.mark.parametrize("kind", ["stiffness", pytest.param("mass", marks=pytest.mark.slow),
                                  pytest.param("geometry", marks=pytest.mark.slow)])
def test_frequency_gradient_against_finite_differences(modal, kind):
    m, p, f = modal
    check_gradient(f, p, direction(p, kind), f"modal, {kind}")


@pytest.mark.slow  # ~110 s on 2 cores (compiles IFT through the equilibrium inside the eigenproblem)
def test_rotating_prestressed_frequency_gradient():
    """A blade in a rotating frame: frequencies about the centrifugally stiffened
    equilibrium, differentiated through both the eigenproblem and the equilibrium (IFT)."""
    b = jf.ModelBuilder()
    ids = b.add_beam_line("c", (0.5, 0.0, 0.0), (2.5, 0.0, 0.0), 3, coupled_section(MASS))
    b.add_clamp(ids[0])
    m, p0 = b.build(beam_inertia="consistent")
    p = jf.with_rotating_frame(p0, (0.0, 0.0, 6.0))
    e0 = equilibrium(m, p)
    S = eigen_structure(m, p, e0.state)

    def f(p):
        e = equilibrium(m, p)
        return natural_frequencies(eigenvalues(m, p, e.state, n_modes=4, structure=S))[0]

    f = jax.jit(f)
    dp = direction(p, "stiffness")
    fw = np.asarray(jax.jvp(f, (p,), (dp,))[1])
    assert fd_best(f, p, dp, fw) < 1e-6
    # rotor speed: d f / d Omega, compared with finite differences in Omega
    fo = jax.jit(lambda om: f(p._replace(frame=p.frame._replace(omega=jnp.array([0.0, 0.0, om])))))
    d = float(jax.grad(lambda om: fo(om)[0])(6.0))
    fd = min(abs((float(fo(6.0 + e)[0]) - float(fo(6.0 - e)[0])) / (2 * e) - d) for e in (1e-2, 1e-3, 1e-4))
    assert fd < 1e-6 * abs(d)
    assert d > 0  # centrifugal stiffening raises the first (flap) frequency


# ----------------------------------------------------------------------------------------
# dynamic
# ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def dynamic():
    """A soft cantilever under a smoothly applied tip force (100 steps, 10 outputs), and
    a flexible pendulum on a revolute hinge with a tip mass falling under gravity."""
    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(1e6, 1e6, 1e6, 50.0, 100.0, 100.0,
                                    mass=jf.MassProperties(1.0, (0.0, 0.0), np.diag([2e-4, 1e-4, 1e-4])))
    ids = b.add_beam_line("s", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 2, sec)
    b.add_clamp(ids[0])
    b.add_force(ids[-1], force=(0.0, 0.0, 5.0), time_function=tf.cosine(0.0, 0.1, 0.0, 1.0))
    m1, p1 = b.build()
    tip1 = m1.node(ids[-1])

    def f1(p):
        out, status = trajectory(m1, p, 0.2, 0.002, save_every=10)
        z = out.x[:, tip1, 2]
        return jnp.stack([jnp.sqrt(jnp.mean(z**2)), out.theta[-1, 0, 0, 4], z[-1]])

    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(1e6, 1e6, 1e6, 20.0, 40.0, 40.0,
                                    mass=jf.MassProperties(0.5, (0.0, 0.0), np.diag([2e-4, 1e-4, 1e-4])))
    ids = b.add_beam_line("p", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 2, sec)
    b.add_revolute_hinge("pin", ids[0], None, position=(0.0, 0.0, 0.0), axis=(0.0, 1.0, 0.0))
    b.add_mass(ids[-1], 0.3)
    b.set_gravity((0.0, 0.0, -9.81))
    m2, p2 = b.build()
    tip2 = m2.node(ids[-1])

    def f2(p):
        out, status = trajectory(m2, p, 0.1, 0.002, save_every=10)
        return jnp.concatenate([out.x[-1, tip2], out.reactions[-1, 0, :3]])

    return (m1, p1, jax.jit(f1)), (m2, p2, jax.jit(f2))


@pytest.mark.parametrize("case,kind", [
    # the jointed pendulum in the default run; the cantilever (~75 s of compiles) is slow
    pytest.param(0, "stiffness", marks=pytest.mark.slow), pytest.param(0, "mass", marks=pytest.mark.slow),
    pytest.param(1, "stiffness", marks=pytest.mark.slow), (1, "body"),
    pytest.param(1, "geometry", marks=pytest.mark.slow)])
def test_dynamic_gradient_against_finite_differences(dynamic, case, kind):
    m, p, f = dynamic[case]
    check_gradient(f, p, direction(p, kind), f"dynamic case {case}, {kind}",
                   jax.jit(lambda p, d: jax.jvp(f, (p,), (d,))[1]))


# ----------------------------------------------------------------------------------------
# batched sweeps
# ----------------------------------------------------------------------------------------
def scaled(p, c):
    return p._replace(beams=p.beams._replace(stiffness=p.beams.stiffness * c))


def test_vmap_static_equals_loop_and_isolates_failures(cantilever):
    m, p, f, ids = cantilever
    members = [scaled(p, c) for c in (0.7, 1.0, 1.6, 2.5)]
    bad = members[2]._replace(loads=members[2].loads._replace(dead=members[2].loads.dead * jnp.nan))
    members[2] = bad

    def g(p):
        e = equilibrium(m, p, steps=3)
        return e.state.x, e.status

    batch = sweep(g, stack(members))
    x_b, s_b = (np.asarray(a) for a in batch)
    assert s_b.tolist() == [0, 0, jf.Status.NONFINITE, 0] or (s_b[2] != 0 and np.all(s_b[[0, 1, 3]] == 0))
    gj = jax.jit(g)
    for i in (0, 1, 3):
        x_i, s_i = gj(members[i])
        assert int(s_i) == 0
        np.testing.assert_allclose(x_b[i], np.asarray(x_i), rtol=0, atol=1e-12)


def test_vmap_modal_equals_loop(modal):
    m, p, f = modal
    members = [scaled(p, c) for c in (0.5, 1.0, 2.0)]
    fb = np.asarray(sweep(f, stack(members)))
    one = _config.jit(f)  # compiled as sweep compiles (the library's XLA options)
    for i, q in enumerate(members):
        np.testing.assert_allclose(fb[i], np.asarray(one(q)), rtol=1e-12)
    # and homogeneity, an independent check of the batch: f(c D) = sqrt(c) f(D)
    np.testing.assert_allclose(fb[2] / fb[1], np.sqrt(2.0), rtol=1e-10)


@pytest.mark.slow
def test_vmap_dynamic_equals_loop(dynamic):
    m, p, f = dynamic[0]
    members = [scaled(p, c) for c in (0.8, 1.0, 1.3)]
    fb = np.asarray(sweep(f, stack(members)))
    for i, q in enumerate(members):
        np.testing.assert_allclose(fb[i], np.asarray(f(q)), rtol=1e-12, atol=1e-14)


SHARDED = r'''
import os
os.environ["XLA_FLAGS"] = "--xla_force_host_platform_device_count=2"
import jax, numpy as np
import jfvbeam as jf
from jfvbeam.analyses.static import equilibrium
from jfvbeam.sweeps import stack, sweep
assert len(jax.devices()) == 2
b = jf.ModelBuilder()
ids = b.add_beam_line("c", (0, 0, 0), (1, 0, 0), 2, jf.Section.from_constants(1e6, 5e5, 5e5, 50.0, 100.0, 120.0))
b.add_clamp(ids[0])
b.add_force(ids[-1], force=(0.0, 3.0, 5.0))
m, p = b.build()
tip = m.node(ids[-1])
f = lambda q: equilibrium(m, q).state.x[tip]
members = [p._replace(beams=p.beams._replace(stiffness=p.beams.stiffness * c)) for c in (0.6, 0.9, 1.2, 1.5, 2.0)]
out = sweep(f, stack(members))
single = jax.jit(f)
err = max(float(np.max(np.abs(np.asarray(out[i]) - np.asarray(single(q))))) for i, q in enumerate(members))
print("max difference", err)
assert err <= 1e-12
'''


def test_sweep_shards_over_devices():
    """Two (virtual) CPU devices: the batch (5 members, padded to 6) is split across both
    (one slice per device) and equals one-at-a-time solves."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-c", SHARDED], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr


def test_static_aeroelastic_gradient_against_finite_differences():
    """A flexible wing in a wind at 6 degrees (static aeroelastic twist and bending):
    derivatives with respect to the aerodynamic data (chord, twist, air density, wind,
    the airfoil table's coefficients) against finite differences, both modes.

    Run in a fresh process: in the full 2-core CI run (never alone, never locally) XLA
    segfaulted twice while compiling this case's reverse-mode program late in a long
    pytest process; isolated, it passes (cause not found yet: see the session note)."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-c", "import test_gradients as t; t.aeroelastic_check()"],
                       cwd=os.path.dirname(os.path.abspath(__file__)), capture_output=True, text=True, timeout=900)
    print(r.stdout)
    assert r.returncode == 0, r.stdout + r.stderr


def aeroelastic_check():
    b = jf.ModelBuilder()
    ids = b.add_beam_line("w", (0.0, 0.0, 0.0), (2.0, 0.0, 0.0), 2, jf.Section.from_constants(1e7, 1e6, 1e6, 60.0, 300.0, 3e3))
    b.add_clamp(ids[0])
    for j in range(2):
        b.add_aero_beam(("a", j), ("w", "beam", j), chord=0.3, ac_offset=0.03, twist=0.02 * j)
    a = np.deg2rad(6.0)
    b.set_air(1.225, wind=12.0 * np.array([0.0, -np.cos(a), np.sin(a)]))
    m, p = b.build()
    tip = m.node(ids[-1])
    f = jax.jit(lambda p: jnp.concatenate([equilibrium(m, p).state.x[tip] - p.nodes.position[tip],
                                           equilibrium(m, p).sections.theta[0, 0, 3:]]))
    ab = p.aero.beams
    d0 = zeros_like(p)
    table = jax.tree_util.tree_map(lambda t: jnp.asarray(RNG.standard_normal(np.shape(t))) * 0.02 if
                                   jnp.issubdtype(jnp.asarray(t).dtype, jnp.floating) else jnp.zeros_like(t), ab.table)
    z = jax.tree_util.tree_map(jnp.zeros_like, ab)
    dirs = {
        "chord": z._replace(chord=ab.chord * 0.3),
        "twist": z._replace(twist=jnp.full_like(ab.twist, 0.02)),
        "rho": z._replace(rho=ab.rho * 0.2),
        "table": z._replace(table=table),
    }
    for name, dab in dirs.items():
        dp = d0._replace(aero=d0.aero._replace(beams=dab))
        fw = np.asarray(jax.jvp(f, (p,), (dp,))[1])
        rv = rev_dot(f, p, dp)
        err = fd_best(f, p, dp, fw)
        print(f"aero {name}: finite differences {err:.2e}")
        assert np.max(np.abs(fw)) > 0
        assert err < 1e-6
        assert np.max(np.abs(fw - rv)) <= 1e-10 * np.max(np.abs(fw))
    dp = d0._replace(aero=d0.aero._replace(wind=jnp.array([0.0, -1.0, 0.5])))
    fw = np.asarray(jax.jvp(f, (p,), (dp,))[1])
    assert fd_best(f, p, dp, fw) < 1e-6


@pytest.mark.slow
def test_damping_ratio_gradient():
    """Viscoelastic cantilever (E = c D): damping ratios and frequencies (first-order,
    non-symmetric eigenproblem) differentiated w.r.t. the damping law and the stiffness;
    for stiffness-proportional damping zeta_k = c w_k / 2 exactly (a check of the values)."""
    c = 2e-3
    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(1e7, 1e6, 1e6, 80.0, 100.0, 150.0, damping=c,
                                    mass=jf.MassProperties(1.0, (0.0, 0.0), np.diag([2e-3, 1e-3, 1e-3])))
    ids = b.add_beam_line("c", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 3, sec)
    b.add_clamp(ids[0])
    m, p = b.build(beam_inertia="consistent")
    S = eigen_structure(m, p)

    def fz(p):
        f, z = natural_frequencies(eigenvalues(m, p, n_modes=3, structure=S))
        return jnp.concatenate([f, z])

    fz = jax.jit(fz)
    v = np.asarray(fz(p))
    lam = np.asarray(eigenvalues(m, p, n_modes=3, structure=S))
    np.testing.assert_allclose(v[3:], c * np.abs(lam) / 2, rtol=1e-9)
    d0 = zeros_like(p)
    for dp in (d0._replace(beams=d0.beams._replace(damping=sym_perturbation(p.beams.damping, 1.0))),
               direction(p, "stiffness")):
        fw = np.asarray(jax.jvp(fz, (p,), (dp,))[1])
        assert fd_best(fz, p, dp, fw) < 1e-6
        assert np.max(np.abs(fw - rev_dot(fz, p, dp))) <= 1e-10 * np.max(np.abs(fw))
