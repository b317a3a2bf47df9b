"""Block-tridiagonal Jacobians (jfvbeam.banded) against the dense path.

Three topologies: a chain (clamped cantilever), a tree (a clamped tower with two arms welded
to its top by total joints) and a loop (a portal frame: two clamped columns and a top beam
pinned to both column tops by spherical hinges).  The banded bands must hold exactly the
dense Jacobian's free-free entries, its solve must be backward stable, and static,
dynamic, differentiated and batched solutions must equal the dense path's to round-off.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jfvbeam as jf
from jfvbeam import assembly, banded
from jfvbeam.analyses import static
from jfvbeam.state import initial_state

MASS = jf.MassProperties(0.5, (0.0, 0.0), np.diag([1e-4, 5e-5, 5e-5]))
SEC = jf.Section.from_constants(2e7, 1e6, 1e6, 2e3, 3e3, 4e3, mass=MASS)
DENSE, BANDED = jf.NewtonOptions(linear_solver="dense"), jf.NewtonOptions(linear_solver="banded")


def chain(n=6):
    b = jf.ModelBuilder()
    ids = b.add_beam_line("c", (0, 0, 0), (1.0, 0, 0), n, SEC)
    b.add_clamp(ids[0])
    b.add_force(ids[-1], (0.0, 300.0, 800.0), load_id="tip")
    return b.build(beam_inertia="lumped"), ids[-1]


def tree():
    b = jf.ModelBuilder()
    t = b.add_beam_line("tower", (0, 0, 0), (0, 0, 2.0), 2, SEC)
    b.add_clamp(t[0])
    left = b.add_beam_line("left", (0, 0, 2.0), (-1.0, 0, 2.0), 2, SEC)
    right = b.add_beam_line("right", (0, 0, 2.0), (1.0, 0.3, 2.0), 2, SEC)
    b.add_joint("weld-l", t[-1], left[0])
    b.add_joint("weld-r", t[-1], right[0])
    b.add_force(left[-1], (0.0, 200.0, -500.0), load_id="tip")
    b.add_force(right[-1], (100.0, 0.0, -300.0))
    return b.build(beam_inertia="lumped"), left[-1]


def loop():
    b = jf.ModelBuilder()
    c1 = b.add_beam_line("col1", (0, 0, 0), (0, 0, 1.5), 2, SEC)
    c2 = b.add_beam_line("col2", (2.0, 0, 0), (2.0, 0, 1.5), 2, SEC)
    top = b.add_beam_line("top", (0, 0, 1.5), (2.0, 0, 1.5), 3, SEC)
    b.add_clamp(c1[0])
    b.add_clamp(c2[0])
    b.add_spherical_hinge("pin1", c1[-1], top[0])
    b.add_spherical_hinge("pin2", c2[-1], top[-1])
    b.add_force(top[3], (400.0, 300.0, -900.0), load_id="tip")
    return b.build(beam_inertia="lumped"), top[3]


SCENES = {"chain": chain, "tree": tree, "loop": loop}


@pytest.fixture(scope="module", params=list(SCENES))
def scene(request):
    (model, params), tip = SCENES[request.param]()
    return request.param, model, params, tip


@pytest.mark.parametrize("border", [False, True])
def test_bands_hold_the_dense_jacobian_and_solve_stably(scene, border):
    name, model, params, _ = scene
    p = banded.plan(model, border=border)
    # the tree's tower top (6 dofs) joins three branches: with a border, every level is a
    # chain's two nodes; the loop and the chain have no junction
    assert (p.size, p.n_border) == {"chain": (12, 0), "tree": (12, 6) if border else (24, 0), "loop": (15, 0)}[name]
    st = initial_state(params)
    terms = static._terms(model, params, st, params.loads)
    z = jnp.asarray(np.random.default_rng(1).normal(scale=1e-3, size=model.n_unknowns))
    J, B = jax.jit(lambda z: (assembly.residual_and_jacobian(terms, z)[1],
                              assembly.residual_and_jacobian(terms, z, p)[1]))(z)
    f = model.free_dofs
    A = np.asarray(J)[np.ix_(f, f)]
    np.testing.assert_allclose(banded.to_dense(p, B), A, rtol=1e-15, atol=1e-15 * np.abs(A).max())
    b = np.random.default_rng(2).normal(size=len(f))
    x = np.asarray(banded.solve_free(p, banded.factor(B), jnp.asarray(b)))
    # equilibrated backward error: rows scaled by their largest entry, as both paths do
    s = 1.0 / np.abs(A).max(axis=1)
    backward = np.max(np.abs(s * (A @ x - b))) / np.max(np.abs(s[:, None] * A) @ np.abs(x))
    assert backward < 1e-14


@pytest.mark.parametrize("border", [False, True])
def test_identity_factors_in_closed_form_equal_the_factorisation(scene, border):
    """The placeholder factors (no elimination loop) are those of factorising the identity,
    values and types; so are the dense ones."""
    p = banded.plan(scene[1], border=border)
    got, ref = banded.identity_factors(p), jax.jit(banded.factor)(banded.identity(p))
    assert jax.tree_util.tree_structure(got) == jax.tree_util.tree_structure(ref)
    for a, b in zip(jax.tree_util.tree_leaves(got), jax.tree_util.tree_leaves(ref)):
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)
    from jfvbeam import dense
    for a, b in zip(dense.identity_factors(7), dense.lu_factor(jnp.eye(7))):
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)


def test_static_solution_equals_the_dense_one(scene):
    name, model, params, _ = scene
    d = jf.solve_static(model, params, newton_options=DENSE)
    s = jf.solve_static(model, params, newton_options=BANDED)
    assert np.abs(d.displacement).max() > 1e-3  # (solve_static raises unless converged)
    np.testing.assert_allclose(s.position, d.position, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.rotation, d.rotation, rtol=0, atol=1e-12)


@pytest.mark.slow
def test_dynamic_response_equals_the_dense_one():
    (model, params), tip = loop()
    kw = dict(t_end=0.02, dt=1e-3)
    d = jf.simulate(model, params, newton_options=DENSE._replace(jacobian_reuse=2), **kw)
    s = jf.simulate(model, params, newton_options=BANDED._replace(jacobian_reuse=2), **kw)
    i = model.node(tip)
    assert np.abs(d.position[-1, i] - d.position[0, i]).max() > 1e-4  # it moves
    np.testing.assert_allclose(s.position, d.position, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.reactions, d.reactions, rtol=1e-9, atol=1e-9 * np.abs(d.reactions).max())


@pytest.mark.slow
def test_gradient_through_the_banded_solve_equals_the_dense_one():
    (model, params), tip = tree()
    i = model.node(tip)

    def deflection(scale, opts):
        p = params._replace(beams=params.beams._replace(stiffness=params.beams.stiffness * scale))
        return jf.equilibrium(model, p, newton_options=opts).state.x[i, 2]

    scale = jnp.ones(model.n_beams)[:, None, None, None]
    gd = jax.grad(deflection)(scale, DENSE)
    gb = jax.grad(deflection)(scale, BANDED)
    assert np.abs(gd).max() > 0
    np.testing.assert_allclose(gb, gd, rtol=1e-9, atol=1e-12 * np.abs(gd).max())
    # forward mode through the same rule
    v = jnp.asarray(np.random.default_rng(3).normal(size=scale.shape))
    _, jv = jax.jvp(lambda s: deflection(s, BANDED), (scale,), (v,))
    np.testing.assert_allclose(jv, np.sum(gd * v), rtol=1e-9)


@pytest.mark.slow
def test_vmap_over_loads_equals_a_loop():
    (model, params), tip = chain()
    loads = [jf.set_load(model, params, "tip", force=(0.0, 100.0 * k, 500.0)) for k in (1, 2, 3)]
    f = jax.vmap(lambda p: jf.equilibrium(model, p, newton_options=BANDED).state.x)
    xs = f(jf.stack(loads))
    for k, p in enumerate(loads):
        np.testing.assert_allclose(xs[k], jf.solve_static(model, p, newton_options=DENSE).position, atol=1e-12)


def test_auto_choice_and_bad_option():
    (small, _), _ = chain(6)
    assert banded.choose(small) is None  # 72 unknowns: dense
    (long, _), _ = chain(100)
    p = banded.choose(long)
    assert p is not None and p.size == 12 and p.n_levels == 100  # 1 200 free unknowns: two nodes per level
    assert banded.choose(long, "dense") is None
    with pytest.raises(ValueError, match="linear_solver"):
        banded.choose(long, "sparse")


def _junctions_by_removal(n, edges):
    """Vertices whose removal leaves their component in three parts or more, by brute force."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    def labels(pairs):  # component of each vertex (self-loops keep every vertex in the graph)
        rows, cols = [a for a, _ in pairs] + list(range(n)), [b for _, b in pairs] + list(range(n))
        return connected_components(csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n)), directed=False)[1]

    whole = labels(edges)
    out = []
    for v in range(n):
        lab = labels([(a, b) for a, b in edges if v not in (a, b)])
        if len({lab[u] for u in range(n) if u != v and whole[u] == whole[v]}) >= 3:
            out.append(v)
    return out


def test_junctions_are_the_vertices_that_split_three_ways():
    rng = np.random.default_rng(5)
    for trial in range(40):
        n = int(rng.integers(2, 25))
        edges = [(int(rng.integers(0, k)), k) for k in range(1, n) if rng.random() < 0.9]  # a forest
        edges += [tuple(int(x) for x in rng.integers(0, n, 2)) for _ in range(int(rng.integers(0, 4)))]  # loops
        r = np.array([a for a, b in edges] + [b for a, b in edges] + list(range(n)), np.int64)
        c = np.array([b for a, b in edges] + [a for a, b in edges] + list(range(n)), np.int64)
        assert list(banded._junctions(n, r, c)) == _junctions_by_removal(n, edges), (trial, edges)


def test_a_rotor_on_a_tower_factors_as_chains():
    """Three blades welded to a tower top (the bench_scaling tree): the border of the tower
    top turns levels of three nodes pairs (36 unknowns) into chains of 12, a seventh of the
    flops; its factors solve as the dense LU does."""
    b = jf.ModelBuilder()
    t = b.add_beam_line("tower", (0, 0, 0), (0, 0, 10.0), 6, SEC)
    b.add_clamp(t[0])
    for k in range(3):
        a = 2 * np.pi * k / 3
        br = b.add_beam_line(f"blade{k}", (0, 0, 10.0), (0, 10.0 * np.cos(a), 10.0 + 10.0 * np.sin(a)), 6, SEC)
        b.add_joint(f"weld{k}", t[-1], br[0])
    model, params = b.build()
    plain, bordered = banded.plan(model, border=False), banded.plan(model)
    assert (plain.size, plain.n_border, bordered.size, bordered.n_border) == (36, 0, 12, 6)
    assert plain.n_levels < 13 + 6  # the tower's levels merged three by three (MERGE_LEVELS)
    assert banded._cost(bordered.n_levels, 12, 6) < banded._cost(plain.n_levels, 36, 0) / 5
    st = initial_state(params)
    terms = static._terms(model, params, st, params.loads)
    z = jnp.asarray(np.random.default_rng(4).normal(scale=1e-3, size=model.n_unknowns))
    f = model.free_dofs
    A = np.asarray(assembly.residual_and_jacobian(terms, z)[1])[np.ix_(f, f)]
    rhs = np.random.default_rng(6).normal(size=(2, len(f)))
    s = 1.0 / np.abs(A).max(axis=1)
    errors = {}
    for name, p in (("plain", plain), ("bordered", bordered)):
        B = assembly.residual_and_jacobian(terms, z, p)[1]
        np.testing.assert_array_equal(banded.to_dense(p, B), A)
        fac = banded.factor(B)
        xs = [np.asarray(banded.solve_free(p, fac, jnp.asarray(bb))) for bb in rhs]
        errors[name] = max(np.max(np.abs(s * (A @ x - bb))) / np.max(np.abs(s[:, None] * A) @ np.abs(x))
                           for x, bb in zip(xs, rhs))
    # pivoting stays inside each level in both (cond(A) 1.7e12): 1.2e-13 and 5.7e-14 when
    # written; the dense path's equilibrated LU reaches 2e-16, numpy's plain one 1e-12
    assert errors["bordered"] < 1e-13 and errors["plain"] < 3e-13, errors
