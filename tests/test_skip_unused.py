"""A scene compiles and runs only the element kinds it has (issue 7: "skip what a scene
doesn't need, measured").

Every element kind's kernels run under a ``jax.named_scope`` (``jfvbeam.beam``,
``jfvbeam.inertia``, ``jfvbeam.joint``, ``jfvbeam.aero``, ``jfvbeam.load``), which the
lowered StableHLO keeps in its op locations (``as_text(debug_info=True)``; the compiled
HLO carries them as ``op_name`` metadata).  So the lowered code of a scene says which
kinds it evaluates:

(a) a beam-only static solve has beam code and nothing else; a beam with mass but no
    gravity (and no rotating frame) is solved statically without any inertia code;
(b) a model without joints has no multiplier unknowns and its Newton system is
    6 x (free nodes) square;
(c) a cantilever's dynamic step costs the same (within noise; the benchmark
    ``benchmarks/bench_compile.py`` gives the figure) and lowers to the same code when a
    windmill with joints, rigid bodies and aerodynamics was built, compiled and run in
    the same process before, as in a fresh process;
(d) the dynamic code of a cantilever has no joint / aero code, a jointed model's has.

Run as a script (``python tests/test_skip_unused.py --cantilever``) it prints the
cantilever's per-step time and lowered-code hash as JSON: the fresh-process side of (c).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
import time

import jax
import numpy as np

import jfvbeam as jf

SCOPES = ("jfvbeam.beam", "jfvbeam.inertia", "jfvbeam.joint", "jfvbeam.aero", "jfvbeam.load")
OTHER = ("jfvbeam.inertia", "jfvbeam.joint", "jfvbeam.aero", "jfvbeam.load")

# the timed cantilever scene: 8 elements, lumped inertia, released from rest under a tip force
N_EL, DT, T_END, SAVE = 8, 1e-3, 0.6, 10
REPEATS = 5


def scopes_in(text):
    """Which element scopes occur in lowered code (count of op locations naming them)."""
    return {s: text.count(s) for s in SCOPES}


def cantilever(n=4, mass=False, follower=False, gravity=False):
    b = jf.ModelBuilder()
    kw = dict(mass=jf.MassProperties(1.0, (0.0, 0.0), np.diag([1e-4, 5e-5, 5e-5]))) if mass else {}
    sec = jf.Section.from_constants(1e7, 1e7, 1e7, 1e3, 1e3, 1e3, **kw)
    ids = b.add_beam_line("beam", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), n, sec)
    b.add_clamp(ids[0])
    b.add_force(ids[-1], force=(0.0, 0.0, 3.0), follower=follower, load_id="tip")
    if gravity:
        b.set_gravity()
    return b.build()


def pendulum_beam():
    """A beam hinged to the ground (revolute) at its root, with a tip mass: joints, no aero."""
    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(1e7, 1e7, 1e7, 1e3, 1e3, 1e3,
                                    mass=jf.MassProperties(1.0, (0.0, 0.0), np.diag([1e-4, 5e-5, 5e-5])))
    ids = b.add_beam_line("beam", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 2, sec)
    b.add_revolute_hinge("pin", ids[0], None, axis=(0.0, 1.0, 0.0))
    b.add_mass(ids[-1], 0.5)
    b.set_gravity()
    return b.build()


def static_text(model, params):
    return jax.jit(lambda p: jf.equilibrium(model, p)).lower(params).as_text(debug_info=True)


def dynamic_text(model, params, t_end=0.01, dt=1e-3, debug_info=True):
    return jax.jit(lambda p: jf.trajectory(model, p, t_end, dt)).lower(params).as_text(debug_info=debug_info)


# ------------------------------------------------------------------------------------
# (a) static
# ------------------------------------------------------------------------------------
def test_static_beam_only_has_only_beam_code():
    model, params = cantilever()
    s = scopes_in(static_text(model, params))
    print("beam-only static solve, op locations per scope:", s)
    assert s["jfvbeam.beam"] > 0
    assert all(s[k] == 0 for k in OTHER), s


def test_static_massive_beam_without_gravity_has_no_inertia_code():
    model, params = cantilever(mass=True)
    assert model.has_inertia and not model.has_gravity
    s = scopes_in(static_text(model, params))
    print("beam with mass, no gravity, static:", s)
    assert s["jfvbeam.beam"] > 0 and s["jfvbeam.inertia"] == 0, s
    # the positive controls: gravity brings inertia (weight) in, a follower load its kernel
    s = scopes_in(static_text(*cantilever(mass=True, gravity=True)))
    assert s["jfvbeam.inertia"] > 0, s
    s = scopes_in(static_text(*cantilever(follower=True)))
    assert s["jfvbeam.load"] > 0 and s["jfvbeam.inertia"] == 0, s


# ------------------------------------------------------------------------------------
# (b) unknowns
# ------------------------------------------------------------------------------------
def test_no_constraints_no_multipliers():
    model, params = cantilever(n=4)
    free_nodes = model.n_nodes - len(model.clamped_nodes)
    assert model.n_multipliers == 0
    assert model.n_unknowns == 6 * model.n_nodes
    assert len(model.free_dofs) == 6 * free_nodes == 48
    # every LU factorisation in the static solve is of the 48 x 48 free-dof system
    txt = static_text(model, params)
    shapes = set(re.findall(r"lapack_dgetrf_ffi\(%[^)]*\).*?: \(tensor<(\d+x\d+)xf64>\)", txt))
    print("LU factorisations of:", shapes)
    assert shapes == {"48x48"}, shapes
    # a jointed model's unknowns are its nodes' plus one multiplier per constraint equation
    mj, _ = pendulum_beam()
    assert mj.n_multipliers == 5 and mj.n_unknowns == 6 * mj.n_nodes + 5


# ------------------------------------------------------------------------------------
# (d) dynamic code
# ------------------------------------------------------------------------------------
def test_dynamic_cantilever_has_no_joint_or_aero_code():
    model, params = cantilever(mass=True)
    s = scopes_in(dynamic_text(model, params))
    print("cantilever dynamics:", s)
    assert s["jfvbeam.beam"] > 0 and s["jfvbeam.inertia"] > 0
    assert s["jfvbeam.joint"] == 0 and s["jfvbeam.aero"] == 0 and s["jfvbeam.load"] == 0, s


def test_dynamic_jointed_model_has_joint_code():
    model, params = pendulum_beam()
    s = scopes_in(dynamic_text(model, params))
    print("hinged beam dynamics:", s)
    assert s["jfvbeam.joint"] > 0 and s["jfvbeam.beam"] > 0 and s["jfvbeam.inertia"] > 0
    assert s["jfvbeam.aero"] == 0, s


# ------------------------------------------------------------------------------------
# (c) per-step cost with and without the other kinds in the process
# ------------------------------------------------------------------------------------
def cantilever_scene():
    model, params = cantilever(n=N_EL, mass=True)
    return model, params


def time_cantilever(repeats=REPEATS):
    """(median seconds per step, sha256 of the cantilever's lowered simulate code, best seconds per step)."""
    model, params = cantilever_scene()
    n_steps = int(round(T_END / DT))
    jf.simulate(model, params, T_END, DT, save_every=SAVE)  # compile (or load from the cache)
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim = jf.simulate(model, params, T_END, DT, save_every=SAVE)
        runs.append(time.perf_counter() - t0)
    assert sim.status == jf.Status.SUCCESS
    key = next(k for k in model._cache if isinstance(k, tuple) and k[0] == "dynamic")
    init, loop = model._cache[key]  # the consistent start and the stepping loop
    st0, h = jf.initial_state(params), np.float64(DT)
    text = (init.lower(params, st0, h).as_text()
            + loop.lower(params, init(params, st0, h), h, np.float64(0.6), np.int32(0)).as_text())
    return float(np.median(runs)) / n_steps, hashlib.sha256(text.encode()).hexdigest(), min(runs) / n_steps


def fresh_process_cantilever():
    """The cantilever timed in a new Python process (no other model ever built there)."""
    here = os.path.dirname(os.path.abspath(__file__))
    out = subprocess.run([sys.executable, os.path.abspath(__file__), "--cantilever"], capture_output=True, text=True,
                         cwd=here, timeout=600, env=dict(os.environ))
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def build_and_run_windmill():
    """Rigid-blade windmill in air: revolute and universal joints, rigid bodies, strips."""
    from jfvbeam.examples.windmill import build_windmill

    model, params, _ = build_windmill("rigid", 20.0, -0.01, wind=20.0, collective=np.deg2rad(2.0))
    assert model.n_multipliers > 0 and model.has_aero and len(model.body_nodes)
    sim = jf.simulate(model, params, t_end=0.02, dt=0.005, save_every=2, raise_on_failure=False)
    return model, sim


def test_cantilever_step_cost_unaffected_by_other_kinds():
    fresh = fresh_process_cantilever()
    build_and_run_windmill()
    per_step, digest, best = time_cantilever()
    ratio = per_step / fresh["per_step_s"]
    print(f"cantilever per step (median of {REPEATS}): fresh process {1e6 * fresh['per_step_s']:.1f} us, after a "
          f"windmill {1e6 * per_step:.1f} us, ratio {ratio:.3f}; best of {REPEATS}: ratio "
          f"{best / fresh['best_per_step_s']:.3f}")
    # the code is the same: nothing of the windmill's kinds leaks into the cantilever, so its
    # cost cannot change; the ratio is printed only (the tests run beside another worker, so a
    # timing bound here would measure the neighbour: benchmarks/bench_compile.py measures it)
    assert digest == fresh["lowered_sha256"]


if __name__ == "__main__":
    if "--cantilever" in sys.argv:
        s, d, b = time_cantilever()
        print(json.dumps(dict(per_step_s=s, lowered_sha256=d, best_per_step_s=b)))
