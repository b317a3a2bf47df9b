"""Property-based stress tests (hypothesis).

Valid models: a chain (clamped, six elements) and a tree (a clamped tower carrying two
branches welded to its top) with random, fully coupled SPD section laws (eigenvalues from
1e3 to 1e9: the windmill blades' shear-to-bending ratio and worse), random offsets,
curved reference lines and random tip loads.  The topology is fixed per scene, so every
example runs the same compiled ``jf.equilibrium``; the random values are its traced inputs.
Whatever the example, the result is finite and carries a known status; a converged one
satisfies an independent check: free-body equilibrium, the internal force (global frame) at
every evaluation point of a chain, and of the tower below the branches, equals the sum of
the loads beyond it, for any section law, offset or curvature.

Invalid models: one random defect per example (non-finite or non-SPD section, zero-length
beam, unknown or duplicate node, non-finite offset or load, joint on an unknown node); the
builder raises ModelError naming the offending item, never a crash or a NaN.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import jfvbeam as jf
from jfvbeam.errors import ModelError, Status

SEC = jf.Section.from_constants(2e7, 1e6, 1e6, 2e3, 3e3, 4e3)
N_CHAIN = 6
FUZZ = settings(max_examples=25, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture])


def chain():
    b = jf.ModelBuilder()
    ids = b.add_beam_line("c", (0, 0, 0), (1.0, 0, 0), N_CHAIN, SEC)
    b.add_clamp(ids[0])
    b.add_force(ids[-1], (0.0, 1.0, 1.0), load_id="tip")
    model, params = b.build()
    return model, params, [("tip", model.beam_ids)]


def tree():
    b = jf.ModelBuilder()
    t = b.add_beam_line("tower", (0, 0, 0), (0, 0, 1.0), 2, SEC)
    b.add_clamp(t[0])
    a = b.add_beam_line("a", (0, 0, 1.0), (0.8, 0, 1.0), 2, SEC)
    c = b.add_beam_line("b", (0, 0, 1.0), (-0.5, 0.6, 1.0), 2, SEC)
    b.add_joint("weld-a", t[-1], a[0])
    b.add_joint("weld-b", t[-1], c[0])
    b.add_force(a[-1], (0.0, 1.0, 1.0), load_id="tip")
    b.add_force(c[-1], (1.0, 0.0, 1.0), load_id="tip2")
    model, params = b.build()
    tower = tuple(k for k in model.beam_ids if k[0] == "tower")
    return model, params, [("tip", tower), ("tip2", tower)]


def random_spd(rng, lo=3.0, hi=9.0):
    q, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    return (q * 10.0 ** rng.uniform(lo, hi, 6)) @ q.T


def randomise(model, params, rng):
    """Random SPD laws, offsets, curved lines (mid-nodes moved off the chord) and loads."""
    E = model.n_beams
    K = np.stack([np.stack([random_spd(rng)] * 2) for _ in range(E)])
    offset = rng.uniform(-0.02, 0.02, size=(E, 3, 3))
    x = np.array(params.nodes.position)
    for e in range(E):
        n0, n1, n2 = model.beam_nodes[e]
        L = np.linalg.norm(x[n2] - x[n0])
        x[n1] += rng.uniform(-0.08, 0.08, 3) * L
    kmin = min(np.linalg.eigvalsh(k[0]).min() for k in K)  # weakest mode of any section
    dead = rng.normal(size=np.shape(params.loads.dead)) * kmin * rng.uniform(0.0, 0.3)
    dead[:, 3:] *= 0.1
    return params._replace(beams=params.beams._replace(stiffness=jnp.asarray(K), offset=jnp.asarray(offset)),
                           nodes=params.nodes._replace(position=jnp.asarray(x)),
                           loads=params.loads._replace(dead=jnp.asarray(dead)))


@pytest.fixture(scope="module", params=["chain", "tree"])
def scene(request):
    model, params, checks = {"chain": chain, "tree": tree}[request.param]()
    solve = jax.jit(lambda p: jf.equilibrium(model, p, steps=4))
    return model, params, checks, solve


@FUZZ
@given(seed=st.integers(0, 2**32 - 1))
def test_random_valid_model_converges_or_reports(scene, seed):
    model, params, checks, solve = scene
    p = randomise(model, params, np.random.default_rng(seed))
    eq = solve(p)
    status = Status(int(eq.status))  # a known code
    assert np.all(np.isfinite(np.asarray(eq.state.x))) and np.all(np.isfinite(np.asarray(eq.state.R)))
    if status != Status.SUCCESS:
        return
    theta = np.asarray(eq.sections.theta)  # (E, 2, 6) global
    dead = np.asarray(p.loads.dead)
    total = {}
    for load_id, beams in checks:
        kind, row = model.load_ids[load_id]
        for bid in beams:
            total[bid] = total.get(bid, 0.0) + dead[row, :3]
    scale = np.abs(dead[:, :3]).max()
    for bid, F in total.items():
        np.testing.assert_allclose(theta[model.beam(bid), :, :3], np.broadcast_to(F, (2, 3)), rtol=0,
                                   atol=1e-7 * scale)


DEFECTS = ["section-nan", "section-indefinite", "section-asymmetric", "zero-length", "unknown-node",
           "duplicate-node", "offset-inf", "load-nan", "joint-unknown-node"]


@settings(max_examples=40, deadline=None, derandomize=True)
@given(defect=st.sampled_from(DEFECTS), seed=st.integers(0, 2**16))
def test_random_invalid_model_is_refused_naming_the_item(defect, seed):
    rng = np.random.default_rng(seed)
    K = random_spd(rng)
    b = jf.ModelBuilder()
    ids = b.add_beam_line("c", (0, 0, 0), (1.0, 0, 0), 2, jf.Section(K))
    b.add_clamp(ids[0])
    bad = "beam 'bad'"
    with pytest.raises(ModelError) as err:
        if defect.startswith("section"):
            D = K.copy()
            i, j = rng.integers(0, 6, 2)
            if defect == "section-nan":
                D[i, j] = np.nan
            elif defect == "section-indefinite":
                w, v = np.linalg.eigh(D)
                w[rng.integers(0, 6)] = -abs(w).max() * rng.uniform(1e-6, 1.0)
                D = (v * w) @ v.T
            else:
                D[0, 5] += abs(D).max() * rng.uniform(1e-3, 1.0)
            b.add_node(("x", 1), (1.5, 0, 0))
            b.add_node(("x", 2), (2.0, 0, 0))
            b.add_beam("bad", [ids[-1], ("x", 1), ("x", 2)], jf.Section(D))
        elif defect == "zero-length":
            b.add_node(("x", 1), (1.0, 0, 0))
            b.add_node(("x", 2), (1.0, 0, 0))
            b.add_beam("bad", [ids[-1], ("x", 1), ("x", 2)], jf.Section(K))
        elif defect == "unknown-node":
            bad = "ghost"
            b.add_beam("bad", [ids[-1], ids[-2], "ghost"], jf.Section(K))
        elif defect == "duplicate-node":
            bad = repr(ids[1])
            b.add_node(ids[1], tuple(rng.uniform(-1, 1, 3)))
        elif defect == "offset-inf":
            b.add_node(("x", 1), (1.5, 0, 0))
            b.add_node(("x", 2), (2.0, 0, 0))
            off = np.zeros((3, 3))
            off[rng.integers(0, 3), rng.integers(0, 3)] = np.inf
            b.add_beam("bad", [ids[-1], ("x", 1), ("x", 2)], jf.Section(K), offsets=off)
        elif defect == "load-nan":
            bad = "force"
            f = rng.normal(size=3)
            f[rng.integers(0, 3)] = np.nan
            b.add_force(ids[-1], tuple(f))
        else:
            bad = "ghost"
            b.add_spherical_hinge("j", ids[-1], "ghost")
        b.build()
    assert bad in str(err.value), str(err.value)
