"""Compile-time benchmark: the windmill with a cold and a warm persistent cache, where the
compile time goes, and the cost of the element kinds a scene does not use.

Run from the repository root::

    python benchmarks/bench_compile.py            # all four windmills (about 8 min on 2 busy cores)
    python benchmarks/bench_compile.py --quick    # rigid blades only, fewer repeats
    python benchmarks/bench_compile.py --first-call-only   # the user's first call alone (its part of the JSON)

Writes ``benchmarks/results/bench_compile.json`` (``bench_compile_quick.json``).

Every measurement runs in its own Python process (this script starts them with
``--worker``), so that nothing compiled before is reused except through the cache asked for.

* **windmill** (:func:`jfvbeam.examples.windmill.build_windmill`, run with
  :func:`jfvbeam.simulate` as ``run_case`` did until session 12: dt = 0.005 s, rho_inf = 0.6,
  ``save_every=2``, ``NewtonOptions(jacobian_reuse=2)``; ``run_case`` now takes
  ``simulate``'s Newton defaults, ``benchmarks/probes/first_call_windmill.py <blades> [air]
  defaults`` times that first call): rigid and elastic blades, in
  vacuo (30 rad/s) and in air (20 m/s with the gust history, 2 deg collective, the
  generator torque balancing the initial aerodynamic torque), ``T_END`` simulated seconds.
  *setup*: building the model (in air also the initial aerodynamic torque, evaluated
  eagerly); *first call*: the first ``simulate`` (trace, lower, compile or load from the
  cache, run); *run*: median of later calls; *compile* = first call - run.  ``cold``: a
  process with an empty persistent compilation cache (``JFVBEAM_CACHE_DIR`` a new
  folder); ``warm``: a second process with the cache the first one wrote.
* **breakdown** (``JFVBEAM_NO_CACHE=1``, ahead-of-time API on the same function
  ``simulate`` jits): time of ``jit(f).lower`` (tracing + StableHLO) and of
  ``.compile()`` (XLA); size of the StableHLO (ops) and of the optimised HLO
  (instructions, while loops); instructions per element scope (``op_name`` metadata,
  ``jfvbeam.beam`` / ``inertia`` / ``joint`` / ``aero`` / ``load``); and the compile time of
  two pieces alone: one residual + Jacobian of the step equations, and the consistent
  initial accelerations (private API, :mod:`jfvbeam.analyses.dynamic` internals).
* **first call** (what a user waits for): ``benchmarks/probes/cold_process.py <blades> [air]
  defaults`` run as a user would, with the library's defaults (tiered loops, ``simulate``'s
  Newton options): the first ``simulate`` call of 1 s at dt = 0.005 s, in ``rounds``
  alternating rounds over the windmills (the machine drifts), each a process with the caches
  off and a new user's very first process (a new cache folder), in turns; then two more
  processes on the last folder (what the first wrote, then what the second wrote).  The
  issue's target is 5 s.
* **cantilever** (8 beams, lumped inertia, clamped, tip force, 600 steps of 1 ms): the
  wall time per step (median of 7 calls) in a fresh process, and in a process that first
  built, compiled and ran a rigid-blade windmill in air (joints, rigid bodies, strips;
  from the warm cache), alternated over several rounds; the issue's criterion: < 5 %
  difference.  Also whether the lowered cantilever code is the same in both (sha256).

The machine is a shared 2-core CPU machine: figures are indicative; run time and compile
time can move by tens of percent with the load (the load average is recorded).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import hashlib  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import re  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SCOPES = ("jfvbeam.beam", "jfvbeam.inertia", "jfvbeam.joint", "jfvbeam.aero", "jfvbeam.load")
DT, RHO, T_END, SAVE = 0.005, 0.6, 1.0, 2
C_N, C_DT, C_T, C_SAVE, C_REPEATS = 8, 1e-3, 0.6, 10, 7
CONFIGS = [("rigid", False), ("rigid", True), ("elastic", False), ("elastic", True)]


# ------------------------------------------------------------------------------------
# worker side (runs in a subprocess)
# ------------------------------------------------------------------------------------
def _windmill(blades, air):
    import numpy as np

    import jfvbeam as jf
    from jfvbeam.examples import windmill as W

    if not air:
        return W.build_windmill(blades, omega=30.0)
    col = np.deg2rad(2.0)
    m0, p0, i0 = W.build_windmill(blades, 20.0, 0.0, wind=20.0, collective=col)
    Q, _ = W.aerodynamic_torque(m0, p0, i0)
    return W.build_windmill(blades, 20.0, -0.01, wind=20.0, collective=col, generator_torque=Q,
                            wind_time=jf.timefunctions.table((0.0, 3.0, 5.0, 60.0), (1.0, 1.0, 1.25, 1.25)))


def _simulate_windmill(model, params, t_end=T_END):
    import jfvbeam as jf

    return jf.simulate(model, params, t_end=t_end, dt=DT, rho_inf=RHO, save_every=SAVE, raise_on_failure=False,
                       newton_options=jf.NewtonOptions(jacobian_reuse=2))


def _optimise():
    """Seconds until the optimised executables of the tiered programs (compiled in the
    background from the first call) are ready: the runs timed after it run those."""
    from jfvbeam import programs

    t0 = time.perf_counter()
    programs.optimise()
    return time.perf_counter() - t0


def worker_windmill(blades, air, repeats):
    t0 = time.perf_counter()
    model, params, _ = _windmill(blades, air)
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    sim = _simulate_windmill(model, params)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    tiers_wait = _optimise()
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim = _simulate_windmill(model, params)
        runs.append(time.perf_counter() - t0)
    run = sorted(runs)[len(runs) // 2]
    n_steps = int(round(T_END / DT))
    return dict(setup_s=setup, first_call_s=first, optimised_wait_s=tiers_wait, run_s=run, compile_s=first - run,
                ms_per_step=1e3 * run / n_steps,
                status=sim.status.name, unknowns=int(model.n_unknowns), steps=int(sim.steps),
                iterations_per_step=float(sim.iterations.sum() / max(sim.steps, 1)))


def _hlo_stats(compiled_text, lowered_text):
    instr = [ln for ln in compiled_text.splitlines() if re.match(r"\s*(ROOT )?%\S+ = ", ln)]
    per_scope = {s: sum(1 for ln in instr if s in ln) for s in SCOPES}
    return dict(
        stablehlo_ops=sum(1 for ln in lowered_text.splitlines() if re.search(r"\b(stablehlo|chlo|func)\.\w+", ln)
                          and "=" in ln),
        hlo_instructions=len(instr),
        hlo_while_loops=sum(1 for ln in instr if " while(" in ln),
        hlo_computations=sum(1 for ln in compiled_text.splitlines() if re.match(r"\S.*\{\s*$", ln)
                             and not ln.startswith("HloModule")),
        hlo_instructions_per_scope=per_scope,
        hlo_instructions_outside_element_scopes=len(instr) - sum(per_scope.values()),
    )


def worker_breakdown(blades, air):
    import jax
    import jax.numpy as jnp

    import jfvbeam as jf
    from jfvbeam import assembly, integrators
    from jfvbeam.analyses import dynamic as dyn

    model, params, _ = _windmill(blades, air)
    n_steps = int(round(T_END / DT))
    n_out = -(-n_steps // SAVE)
    opts = jf.NewtonOptions(jacobian_reuse=2)
    st0 = jf.initial_state(params)
    out = {}
    # the whole simulate function
    go = dyn._runner(model, "ms", opts, SAVE, n_out, n_steps, 6, False, False)
    args = (params, st0, jnp.float64(DT), jnp.float64(RHO))
    t0 = time.perf_counter()
    low = jax.jit(go).lower(*args)
    out["lower_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    comp = low.compile()
    out["compile_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    jax.block_until_ready(comp(*args))
    out["run_s"] = time.perf_counter() - t0
    out.update(_hlo_stats(comp.as_text(), low.as_text()))

    # piece 1: one residual + Jacobian of the step equations (all element terms, jacfwd, scatter)
    def step_rj(params, st, z):
        v = params.nodes.velocity
        hist = integrators.initial_history(v, params.nodes.angular_velocity, jnp.zeros_like(v), jnp.zeros_like(v))
        c = integrators.coefficients("ms", RHO, DT, DT, False)
        ctx = dyn._Ctx("step", "ms", c, jnp.float64(DT))
        dv = dyn.derive(model, params)
        terms = dyn._terms(ctx, model, params, st, hist, dyn.load_amplitudes(model, params, ctx.t), dv)
        n_terms[0] = len(terms)
        r, J, _ = assembly.residual_and_jacobian(terms, z)
        return r, J

    z = jnp.zeros(model.n_unknowns)
    n_terms = [0]
    t0 = time.perf_counter()
    low1 = jax.jit(step_rj).lower(params, st0, z)
    t1 = time.perf_counter()
    c1 = low1.compile()
    out["step_jacobian"] = dict(lower_s=t1 - t0, compile_s=time.perf_counter() - t1, n_terms=n_terms[0],
                                **{k: v for k, v in _hlo_stats(c1.as_text(), low1.as_text()).items()
                                   if k != "hlo_computations"})
    # piece 2: the consistent initial accelerations (a second, "accel"-mode set of terms)
    t0 = time.perf_counter()
    low2 = jax.jit(lambda p, s: dyn._initial_carry(model, "ms", p, s, jnp.float64(DT))).lower(params, st0)
    t1 = time.perf_counter()
    c2 = low2.compile()
    out["initial_accelerations"] = dict(lower_s=t1 - t0, compile_s=time.perf_counter() - t1,
                                        **{k: v for k, v in _hlo_stats(c2.as_text(), low2.as_text()).items()
                                           if k != "hlo_computations"})
    out["joint_groups"] = len(model.joint_groups)
    out["unknowns"] = int(model.n_unknowns)
    return out


def _cantilever():
    import numpy as np

    import jfvbeam as jf

    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(1e7, 1e7, 1e7, 1e3, 1e3, 1e3,
                                    mass=jf.MassProperties(1.0, (0.0, 0.0), np.diag([1e-4, 5e-5, 5e-5])))
    ids = b.add_beam_line("beam", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), C_N, sec)
    b.add_clamp(ids[0])
    b.add_force(ids[-1], force=(0.0, 0.0, 3.0), load_id="tip")
    return b.build()


def worker_cantilever(after_windmill, repeats):
    import numpy as np

    import jfvbeam as jf

    out = {}
    if after_windmill:
        t0 = time.perf_counter()
        m, p, _ = _windmill("rigid", True)
        _simulate_windmill(m, p, t_end=0.02)
        out["windmill_s"] = time.perf_counter() - t0
    model, params = _cantilever()
    t0 = time.perf_counter()
    jf.simulate(model, params, C_T, C_DT, save_every=C_SAVE)
    out["first_call_s"] = time.perf_counter() - t0
    _optimise()
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim = jf.simulate(model, params, C_T, C_DT, save_every=C_SAVE)
        runs.append(time.perf_counter() - t0)
    n = int(round(C_T / C_DT))
    key = next(k for k in model._cache if isinstance(k, tuple) and k[0] == "dynamic")
    init, loop = model._cache[key]  # the consistent start and the stepping loop
    st0, h = jf.initial_state(params), np.float64(C_DT)
    text = (init.lower(params, st0, h).as_text()
            + loop.lower(params, init(params, st0, h), h, np.float64(0.6), np.int32(0)).as_text())
    out.update(per_step_us=1e6 * float(np.median(runs)) / n, per_step_us_min=1e6 * min(runs) / n,
               status=sim.status.name, lowered_sha256=hashlib.sha256(text.encode()).hexdigest())
    return out


def cantilever_summary(fresh, after, cold):
    """Medians over rounds of the per-process median step times, and the median over rounds
    of the paired ratio of the per-process best (least disturbed) step times."""
    import numpy as np

    f_us = float(np.median([r["per_step_us"] for r in fresh]))
    a_us = float(np.median([r["per_step_us"] for r in after]))
    paired = [a["per_step_us_min"] / f["per_step_us_min"] for f, a in zip(fresh, after)]
    return dict(
        model=f"{C_N} beams, lumped inertia, clamped, tip force; {int(round(C_T / C_DT))} steps of {C_DT} s",
        first_call_cold_cache_s=cold["first_call_s"], first_call_warm_cache_s=fresh[0]["first_call_s"],
        fresh_per_step_us=f_us, after_windmill_per_step_us=a_us, ratio=a_us / f_us,
        ratio_of_best_paired=float(np.median(paired)), paired_best_ratios=paired,
        same_lowered_code=len({r["lowered_sha256"] for r in fresh + after + [cold]}) == 1,
        rounds=dict(fresh=fresh, after_windmill=after, cold_cache=cold))


# ------------------------------------------------------------------------------------
# driver
# ------------------------------------------------------------------------------------
def _child_env(cache_dir=None, drop=()):
    """This process's environment for a measured child: the caches off (``cache_dir``
    None) or in ``cache_dir``, the variables ``drop`` removed, the repository importable."""
    env = {k: v for k, v in os.environ.items() if k not in ("JFVBEAM_NO_CACHE", "JFVBEAM_CACHE_DIR") + tuple(drop)}
    if cache_dir is None:
        env["JFVBEAM_NO_CACHE"] = "1"
    else:
        env["JFVBEAM_CACHE_DIR"] = cache_dir
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    return env


def run_worker(spec, cache_dir=None):
    env = _child_env(cache_dir)
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, os.path.abspath(__file__), "--worker", json.dumps(spec)], capture_output=True,
                       text=True, env=env, cwd=ROOT)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"worker {spec} failed:\n{r.stderr[-4000:]}")
    out = json.loads(r.stdout.strip().splitlines()[-1])
    out["process_wall_s"] = wall
    return out


_FIRST_CALL = re.compile(r"first call ([0-9.]+) s \(CPU ([0-9.]+)\); in all ([0-9.]+) s")


def user_first_call(blades, air, cache_dir=None):
    """``cold_process.py`` in a process with the user's environment: the first call's wall
    and CPU seconds and the whole process's (import, build, first call)."""
    env = _child_env(cache_dir, drop=("JFVBEAM_TIERED",))
    args = [sys.executable, os.path.join(HERE, "probes", "cold_process.py"), blades] + (["air"] if air else []) + ["defaults"]
    r = subprocess.run(args, capture_output=True, text=True, env=env, cwd=ROOT)
    m = _FIRST_CALL.search(r.stdout)
    if r.returncode != 0 or m is None:
        raise RuntimeError(f"cold_process.py {blades} {'air' if air else ''} failed:\n{r.stdout[-2000:]}{r.stderr[-4000:]}")
    return dict(first_call_s=float(m.group(1)), first_call_cpu_s=float(m.group(2)), process_s=float(m.group(3)))


def first_calls(configs, rounds, tmp):
    """The user's first ``simulate`` call per windmill: ``rounds`` alternating rounds, each
    with a process with the caches off and a process on a new cache folder (a new user's
    very first), then two more processes on the last round's folder (what the first one
    wrote, then what the second one wrote)."""
    import numpy as np

    out = {(b, a): dict(blades=b, air=a, caches_off=[], first_process=[], new_cache_folder=[]) for b, a in configs}
    for k in range(rounds):
        for b, a in configs:
            folder = os.path.join(tmp, f"user_{b}_{'air' if a else 'vacuo'}_{k}")
            os.makedirs(folder)
            row = out[(b, a)]
            pair = [lambda: row["caches_off"].append(user_first_call(b, a)),
                    lambda: row["first_process"].append(user_first_call(b, a, folder))]
            for run in pair if k % 2 == 0 else pair[::-1]:  # neither always first
                run()
            if k == rounds - 1:
                row["new_cache_folder"] = [row["first_process"][-1]] + [user_first_call(b, a, folder)
                                                                        for _ in range(2)]
    for row in out.values():
        for part in ("caches_off", "first_process"):
            s = [r["first_call_s"] for r in row[part]]
            row[f"{part}_median_s"], row[f"{part}_min_s"], row[f"{part}_max_s"] = float(np.median(s)), min(s), max(s)
        print(f"{row['blades']:8s} {'air' if row['air'] else 'vacuo':6s} first call, caches off: "
              f"{' '.join('%.2f' % r['first_call_s'] for r in row['caches_off'])} s (median "
              f"{row['caches_off_median_s']:.2f}); a new cache folder's first process: "
              f"{' '.join('%.2f' % r['first_call_s'] for r in row['first_process'])} s (median "
              f"{row['first_process_median_s']:.2f}); its processes 2-3: "
              f"{' '.join('%.2f' % r['first_call_s'] for r in row['new_cache_folder'][1:])} s", flush=True)
    return list(out.values())


def _cache_size(d):
    n, size = 0, 0
    for root, _, files in os.walk(d):
        for f in files:
            n += 1
            size += os.path.getsize(os.path.join(root, f))
    return n, size


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--worker")
    ap.add_argument("--first-call-only", action="store_true",
                    help="run the user's first call alone and replace that part of the results file")
    a = ap.parse_args()
    if a.worker:
        spec = json.loads(a.worker)
        kind = spec.pop("kind")
        fn = dict(windmill=worker_windmill, breakdown=worker_breakdown, cantilever=worker_cantilever)[kind]
        print(json.dumps(fn(**spec)))
        return

    import jax

    t_start = time.perf_counter()
    configs = CONFIGS[:2] if a.quick else CONFIGS
    rounds = 2 if a.quick else 3
    load0 = os.getloadavg()
    tmp = tempfile.mkdtemp(prefix="jfvbeam_bench_compile_")
    path = os.path.join(HERE, "results", "bench_compile_quick.json" if a.quick else "bench_compile.json")
    if a.first_call_only:
        try:
            res = dict(first_call=first_calls(configs, rounds, tmp))
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        old = json.load(open(path)) if os.path.exists(path) else dict(meta={})
        old["first_call"] = res["first_call"]
        old.setdefault("meta", {})["first_call"] = dict(
            command="python benchmarks/bench_compile.py --first-call-only" + (" --quick" if a.quick else ""),
            date=time.strftime("%Y-%m-%d %H:%M:%S"), load_avg_start=load0, load_avg_end=os.getloadavg(),
            wall_s=time.perf_counter() - t_start)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "w") as f:
            json.dump(old, f, indent=1)
        print(f"\nwrote the first-call part of {path} ({time.perf_counter() - t_start:.0f} s)")
        return
    res = dict(windmill=[], cantilever={})
    try:
        cache_rigid_air = None
        for blades, air in configs:
            cache = os.path.join(tmp, f"{blades}_{'air' if air else 'vacuo'}")
            os.makedirs(cache)
            cold = run_worker(dict(kind="windmill", blades=blades, air=air, repeats=2), cache)
            files, size = _cache_size(cache)
            warm = run_worker(dict(kind="windmill", blades=blades, air=air, repeats=2), cache)
            bd = run_worker(dict(kind="breakdown", blades=blades, air=air))
            row = dict(blades=blades, air=air, cold=cold, warm=warm, cache_files=files, cache_bytes=size, breakdown=bd)
            res["windmill"].append(row)
            print(f"{blades:8s} {'air' if air else 'vacuo':6s} compile cold {cold['compile_s']:6.1f} s  warm "
                  f"{warm['compile_s']:5.2f} s  run {cold['run_s']:5.2f} s ({cold['ms_per_step']:.2f} ms/step)  "
                  f"lower {bd['lower_s']:.1f} s + XLA {bd['compile_s']:.1f} s", flush=True)
            if blades == "rigid" and air:
                cache_rigid_air = cache
        res["first_call"] = first_calls(configs, rounds, tmp)
        # cantilever with / without the other kinds, alternated; the windmill from the warm cache
        ccache = cache_rigid_air or os.path.join(tmp, "cantilever")
        os.makedirs(ccache, exist_ok=True)
        cold_c = run_worker(dict(kind="cantilever", after_windmill=False, repeats=C_REPEATS), ccache)
        fresh, after = [], []
        for _ in range(rounds):
            fresh.append(run_worker(dict(kind="cantilever", after_windmill=False, repeats=C_REPEATS), ccache))
            after.append(run_worker(dict(kind="cantilever", after_windmill=True, repeats=C_REPEATS), ccache))
        import numpy as np

        res["cantilever"] = cantilever_summary(fresh, after, cold_c)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    res["meta"] = dict(
        command="python benchmarks/bench_compile.py" + (" --quick" if a.quick else ""),
        date=time.strftime("%Y-%m-%d %H:%M:%S"), jax=jax.__version__, python=platform.python_version(),
        machine=platform.machine(), cpus=os.cpu_count(), load_avg_start=load0, load_avg_end=os.getloadavg(),
        xla_flags=os.environ.get("XLA_FLAGS", ""), total_wall_s=time.perf_counter() - t_start,
        windmill_t_end_s=T_END, windmill_dt_s=DT, target_compile_s=5.0)
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    with open(path, "w") as f:
        json.dump(res, f, indent=1)
    c = res["cantilever"]
    print("\nWindmill compile time (s), jfvbeam.simulate with NewtonOptions(jacobian_reuse=2); run = %g simulated s, dt %g" % (T_END, DT))
    hdr = ("blades", "air", "setup", "cold", "warm", "run", "ms/step", "lower", "XLA", "HLO ops", "instr",
           "whiles", "rj XLA", "init XLA")
    print(("{:8s} {:5s}" + " {:>8s}" * (len(hdr) - 2)).format(*hdr))
    for r in res["windmill"]:
        b = r["breakdown"]
        print(("{:8s} {:5s}" + " {:8.2f}" * 7 + " {:8d} {:8d} {:8d} {:8.2f} {:8.2f}").format(
            r["blades"], "yes" if r["air"] else "no", r["cold"]["setup_s"], r["cold"]["compile_s"],
            r["warm"]["compile_s"], r["cold"]["run_s"], r["cold"]["ms_per_step"], b["lower_s"], b["compile_s"],
            b["stablehlo_ops"], b["hlo_instructions"], b["hlo_while_loops"], b["step_jacobian"]["compile_s"],
            b["initial_accelerations"]["compile_s"]))
    print("  HLO instructions per element scope:")
    for r in res["windmill"]:
        b = r["breakdown"]
        print(f"  {r['blades']:8s} {'air' if r['air'] else 'vacuo':6s} {b['hlo_instructions_per_scope']}  outside "
              f"{b['hlo_instructions_outside_element_scopes']}")
    print(f"\nCantilever ({c['model']}): per step {c['fresh_per_step_us']:.1f} us in a fresh process, "
          f"{c['after_windmill_per_step_us']:.1f} us after a windmill in the same process (medians): ratio "
          f"{c['ratio']:.3f}; best-of-{C_REPEATS} paired per round: ratio {c['ratio_of_best_paired']:.3f} "
          f"({'within' if abs(c['ratio_of_best_paired'] - 1) < 0.05 else 'OUTSIDE'} 5 %); same lowered code: {c['same_lowered_code']}; "
          f"first call {c['first_call_cold_cache_s']:.1f} s cold cache, {c['first_call_warm_cache_s']:.1f} s warm")

    print(f"\nwrote {path} ({res['meta']['total_wall_s']:.0f} s)")


if __name__ == "__main__":
    main()
