"""Dynamic benchmarks of jfvbeam: P3 work-precision, P5 / P6 cost per step, diffrax check.

Run from the repository root::

    python benchmarks/bench_dynamics.py            # full run (about 15-20 min on 2 busy cores)
    python benchmarks/bench_dynamics.py --quick    # reduced sizes (under 3 minutes)
    python benchmarks/bench_dynamics.py --all      # the complete P3 grid (about 45 min)

Writes ``benchmarks/results/bench_dynamics.json`` (``bench_dynamics_quick.json`` with
``--quick``, ``bench_dynamics_all.json`` with ``--all``) and log-log PNG plots next to it.
The problems are P3, P5 and P6 of the shared benchmark table (``benchmark-problems.md``);
see the "Dynamics" section of ``benchmarks/README.md``.

Timing conventions
------------------
* Every (model, integrator, number of outputs, ``save_every``) compiles once: the first
  call of ``jf.simulate`` traces, compiles and runs.  *compile* = first call - median run.
  Other ``rho_inf`` values (and new but equal ``Params``) reuse the compiled code.
  A new ``dt`` at a fixed ``t_end`` changes the number of outputs; it compiles again
  unless the count stays in the same bucket (``dynamic.output_bucket``, see the README).
* *run*: median wall time of repeated public ``jf.simulate`` calls (3 calls if one takes
  under 0.3 s, 2 under 1.5 s, else 1), including the conversion of the outputs to numpy.
  ``cpu`` is the process CPU time of the same calls (all threads).
* The process is made single-threaded before numpy / jax are imported
  (``OPENBLAS_NUM_THREADS=1``, ``XLA_FLAGS=--xla_cpu_multi_thread_eigen=false``, pinned to
  one core: see ``_bench_env``) and
  jfvbeam's persistent compilation cache is off (``JFVBEAM_NO_CACHE=1``), so compile
  times are real.  Values already set in the environment are respected.
* The machine is a shared 2-core CPU machine (load average 3-5): the times are
  indicative, repeated runs can differ by 2x.
"""

from __future__ import annotations

import os

import _bench_env  # noqa: E402,F401  (single-threaded BLAS / Eigen, cache off; before numpy)

import argparse  # noqa: E402
import csv  # noqa: E402
import inspect  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

import jfvbeam as jf  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DATA = os.path.join(ROOT, "tests", "data")

# --------------------------------------------------------------------------------------
# Figures of the peer codes, copied from the shared benchmark table (benchmark-problems.md,
# "What the peers did here").  They were measured EARLIER by others on the 2-core
# development machine (busy, indicative); this script does NOT rerun them.  The MBDyn
# figures per N come from tests/data/dynamic_timing.csv (read below).
# --------------------------------------------------------------------------------------
PEER_P3 = [  # (code, N, dt, error, CPU s per simulated second)
    ("Exudyn galpha rho 0.6", 8, 1e-3, 3.3e-2, 0.42),
    ("Exudyn galpha rho 0.6", 16, 1e-3, 1.2e-2, 0.80),
    ("Exudyn galpha rho 0.6", 32, 1e-3, 2.1e-3, 1.6),
    ("OpenSees HHT", 8, 1e-3, 2.7e-3, 1.85),
    ("OpenSees HHT", 16, 2e-4, 3.4e-4, 15.0),
    ("PyElastica", 32, 2e-5, 0.11, 3.0),
]
PEER_SCALING = {  # Exudyn P3, dt = 1e-3, sparse solver: N -> s per step
    "Exudyn P3 dt=1e-3 (sparse)": {4: 215e-6, 16: 794e-6, 64: 3.1e-3, 256: 10e-3},
}
PEER_SOURCE = ("shared benchmark-problems.md, section 'What the peers did here' (measured earlier by others on the "
               "busy 2-core machine, NOT rerun); MBDyn per-N figures from tests/data/dynamic_timing.csv")

# --------------------------------------------------------------------------------------
# problem definitions (benchmark-problems.md)
# --------------------------------------------------------------------------------------
P3 = dict(L=1.0, m=1.0, EA=1e5, GA=5e4, EI=10.0, GJ=10.0, J_bend=1e-4, J_polar=2e-4, F=5.0, t_end=1.0,
          out_dt=0.01)
P5 = dict(L=1.0, m=1.0, EA=1e7, GA=1e7, EI=1e3, GJ=1e3, J_polar=1e-4, J_bend=5e-5, F=3.0, dt=1e-3, steps=1000,
          rho=0.6, f1_timoshenko_hz=17.6897)
P6 = dict(L=1.0, m=1.0, EA=1e6, GA=1e6, EI=100.0, GJ=100.0, J_polar=1e-4, J_bend=5e-5, g=9.81, dt=1e-3, t_end=2.0,
          rho=0.6, z_tip_mbdyn_N256=-0.032499)


def _section(c):
    mass = jf.MassProperties(c["m"], (0.0, 0.0), np.diag([c["J_polar"], c["J_bend"], c["J_bend"]]))
    return jf.Section.from_constants(c["EA"], c["GA"], c["GA"], c["GJ"], c["EI"], c["EI"], mass=mass)


def p3_model(n, inertia="lumped"):
    """P3: clamped at x = 0, tip step force F along y from t = 0+ (constant load from rest)."""
    c = P3
    b = jf.ModelBuilder()
    ids = b.add_beam_line("beam", (0.0, 0.0, 0.0), (c["L"], 0.0, 0.0), n, _section(c))
    b.add_clamp(ids[0])
    b.add_force(ids[-1], force=(0.0, c["F"], 0.0), load_id="tip")
    model, params = b.build(beam_inertia=inertia)
    return model, params, ids


def p5_model(n):
    """P5: MBDyn-comparable cantilever, tip step load F along z, lumped inertia (MBDyn's recipe)."""
    c = P5
    b = jf.ModelBuilder()
    ids = b.add_beam_line("beam", (0.0, 0.0, 0.0), (c["L"], 0.0, 0.0), n, _section(c))
    b.add_clamp(ids[0])
    b.add_force(ids[-1], force=(0.0, 0.0, c["F"]), load_id="tip")
    model, params = b.build(beam_inertia="lumped")
    return model, params, ids


def p6_model(n, inertia="lumped"):
    """P6: flexible pendulum, revolute hinge at the root about global y, gravity -g z."""
    c = P6
    b = jf.ModelBuilder()
    ids = b.add_beam_line("beam", (0.0, 0.0, 0.0), (c["L"], 0.0, 0.0), n, _section(c))
    b.add_revolute_hinge("hinge", ids[0], None, position=(0.0, 0.0, 0.0), axis=(0.0, 1.0, 0.0))
    b.set_gravity((0.0, 0.0, -c["g"]))
    model, params = b.build(beam_inertia=inertia)
    return model, params, ids


# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------
def fresh(params):
    """Equal but new ``Params`` arrays."""
    return jax.tree_util.tree_map(lambda a: jnp.array(np.asarray(a)), params)


def _call(model, params, t_end, dt, kind, rho, save_every):
    t, c = time.perf_counter(), time.process_time()
    sim = jf.simulate(model, fresh(params), t_end, dt, integrator=kind, rho_inf=rho, save_every=save_every,
                      raise_on_failure=False)
    return sim, time.perf_counter() - t, time.process_time() - c


def _n_repeats(t_single):
    return 3 if t_single < 0.3 else (2 if t_single < 1.5 else 1)


def timed_runs(model, params, t_end, dt, kind, rhos, save_every, first=True):
    """Run ``simulate`` for every rho in ``rhos``; the first call of the first rho also compiles.

    Returns {rho: dict(sim, run_s, cpu_s, ...)} and the compile time (None if ``first`` is False).
    """
    out, compile_s = {}, None
    for j, rho in enumerate(rhos):
        walls, cpus, first_s = [], [], None
        if j == 0 and first:
            sim, first_s, first_cpu = _call(model, params, t_end, dt, kind, rho, save_every)
        sim, w, c = _call(model, params, t_end, dt, kind, rho, save_every)
        walls.append(w)
        cpus.append(c)
        for _ in range(_n_repeats(w) - 1):
            sim, w, c = _call(model, params, t_end, dt, kind, rho, save_every)
            walls.append(w)
            cpus.append(c)
        run = float(np.median(walls))
        if first_s is not None:
            compile_s = first_s - run
        its = np.asarray(sim.iterations)
        out[rho] = dict(sim=sim, run_s=run, run_min_s=float(np.min(walls)), cpu_s=float(np.median(cpus)),
                        repeats=len(walls), first_call_s=first_s, steps=int(sim.steps), cuts=int(sim.cuts),
                        newton_its=int(its.sum()), its_per_step=float(its.sum() / max(sim.steps, 1)),
                        status=str(sim.status))
    return out, compile_s


def strip(d):
    """Copy of a result dict without the Simulation objects (for the JSON)."""
    return {k: v for k, v in d.items() if k != "sim"}


def table(title, header, rows):
    w = [max(len(str(h)), *(len(str(r[i])) for r in rows)) if rows else len(str(h)) for i, h in enumerate(header)]
    print(f"\n{title}")
    print("  " + "  ".join(str(h).rjust(w[i]) for i, h in enumerate(header)))
    for r in rows:
        print("  " + "  ".join(str(c).rjust(w[i]) for i, c in enumerate(r)))


def fmt(x, spec=".3g"):
    return "-" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, spec)


def read_csv(name):
    with open(os.path.join(DATA, name)) as fh:
        return list(csv.DictReader(fh))


def mbdyn_timing():
    """MBDyn CPU ms/step per (case, N) from tests/data/dynamic_timing.csv (UMFPACK rows)."""
    out = {}
    for r in read_csv("dynamic_timing.csv"):
        if r["linear_solver"] != "umfpack":
            continue
        out.setdefault(r["case"], {}).setdefault(int(r["N_elem"]), []).append(
            dict(cpu_ms_per_step=float(r["cpu_ms_per_step"]), wall_ms_per_step=float(r["wall_ms_per_step"]),
                 newton_its_per_step=float(r["mean_newton_iters_per_step"]), series=r["series"],
                 load=float(r["host_load_avg_1min"])))
    return out


def mbdyn_cpu_ms(timing, case, n):
    """Smallest MBDyn CPU ms/step over the measured series (None if not measured)."""
    rows = timing.get(case, {}).get(n)
    return min(r["cpu_ms_per_step"] for r in rows) if rows else None


def mbdyn_history(name):
    rows = read_csv(name)
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def first_frequency(t, z, t_min=0.0):
    """First frequency (Hz) of ``z(t)``: least-squares fit of ``a + b cos(w t) + c sin(w t)``.

    The start value comes from the mean crossings; the fit then refines ``w`` over +-5 %.
    """
    from scipy.optimize import minimize_scalar

    t, z = np.asarray(t, float), np.asarray(z, float)
    keep = t >= t_min
    t, z = t[keep], z[keep]
    y = z - z.mean()
    up = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    if len(up) < 2:
        return float("nan")
    tc = t[up] - y[up] * (t[up + 1] - t[up]) / (y[up + 1] - y[up])
    w0 = 2 * np.pi * (len(tc) - 1) / (tc[-1] - tc[0])

    def resid(w):
        A = np.stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)], 1)
        coef = np.linalg.lstsq(A, z, rcond=None)[0]
        return float(np.sum((A @ coef - z) ** 2))

    r = minimize_scalar(resid, bounds=(0.95 * w0, 1.05 * w0), method="bounded", options=dict(xatol=1e-9 * w0))
    return float(r.x / (2 * np.pi))


def load_avg():
    try:
        return list(os.getloadavg())
    except OSError:
        return None


def git_info():
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                             timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "jfvbeam"], cwd=ROOT, capture_output=True,
                               text=True, timeout=10).stdout.strip()
        return {"commit": rev, "jfvbeam_dirty": bool(dirty)}
    except Exception:
        return None


# --------------------------------------------------------------------------------------
# P3: work-precision of the step-loaded cantilever
# --------------------------------------------------------------------------------------
def _ref_error_estimate(meta):
    """The reference's own error: the mesh check (N/2) bounds the spatial error; the step
    check (2 dt) divided by 3 estimates the time error at dt (second-order method)."""
    cfg = meta.get("config") or {}
    est = [chk["rel_max_diff"] / (3.0 if chk["dt"] > cfg.get("dt", chk["dt"]) else 1.0)
           for chk in meta.get("checks", []) if "rel_max_diff" in chk]
    return float(np.sqrt(np.sum(np.square(est)))) if est else None


def p3_reference(ref_cfg, checks, cache_path=None, read_only=False):
    """Tip u_y at t_k = 0.01 k from a fine run, and the differences to the check runs.

    ``ref_cfg``: a list of candidate configurations, the first that succeeds is the reference.
    With ``cache_path`` a stored reference of the same definition is read instead (and a new
    one is stored); ``read_only``: return (None, None, None) rather than compute one.
    """
    c = P3
    ref_cfg = ref_cfg if isinstance(ref_cfg, list) else [ref_cfg]
    key = dict(candidates=ref_cfg, checks=checks, problem={k: c[k] for k in sorted(c)})
    if cache_path and os.path.exists(cache_path):
        try:
            z = np.load(cache_path, allow_pickle=False)
            meta = json.loads(str(z["meta"]))
            if meta.get("key") == json.loads(json.dumps(key)):
                print(f"  P3 reference read from {os.path.relpath(cache_path, ROOT)} ({meta['label']})", flush=True)
                meta["from_cache"] = os.path.relpath(cache_path, ROOT)
                meta["error_estimate"] = _ref_error_estimate(meta)
                return z["t"], z["uy"], meta
        except Exception as e:  # a stale or broken file: recompute
            print(f"  (ignoring {cache_path}: {e})")
    if read_only:
        return None, None, None

    def run(cfg):
        model, params, ids = p3_model(cfg["N"], cfg["inertia"])
        se = int(round(c["out_dt"] / cfg["dt"]))
        t = time.perf_counter()
        sim = jf.simulate(model, params, c["t_end"], cfg["dt"], integrator=cfg["integrator"], rho_inf=cfg["rho"],
                          save_every=se, raise_on_failure=False)
        wall = time.perf_counter() - t
        ok = sim.status == jf.Status.SUCCESS
        print(f"  P3 reference run N={cfg['N']} dt={cfg['dt']:g} {cfg['integrator']} rho={cfg['rho']} "
              f"{cfg['inertia']}: {wall:.1f} s (incl. compile), {sim.steps} steps, {sim.cuts} step cuts"
              + ("" if ok else f", FAILED at t = {sim.time[-1]:.4g} s ({sim.status})"), flush=True)
        fail = None if ok else dict(cfg, failed_at_s=float(sim.time[-1]), steps=int(sim.steps), cuts=int(sim.cuts),
                                    status=str(sim.status), wall_s=wall)
        return sim.time, sim.position[:, -1, 1] - sim.position[0, -1, 1], wall, fail

    failures = []
    for cand in ref_cfg:
        t_ref, uy_ref, wall, fail = run(cand)
        if fail is None:
            ref_cfg = cand
            break
        failures.append(fail)
    else:
        raise RuntimeError(f"every P3 reference candidate failed: {failures}")
    scale = np.max(np.abs(uy_ref))
    meta = dict(key=key, label=(f"N={ref_cfg['N']}, dt={ref_cfg['dt']:g}, {ref_cfg['integrator']} rho_inf="
                                f"{ref_cfg['rho']}, {ref_cfg['inertia']} inertia"), config=ref_cfg,
                wall_s=wall, max_abs_uy=float(scale), checks=[], failed_candidates=failures)
    for chk in checks:
        chk = dict(chk, integrator=ref_cfg["integrator"], rho=ref_cfg["rho"], inertia=ref_cfg["inertia"])
        t2, uy2, w2, fail = run(chk)
        meta["checks"].append(dict(chk, wall_s=w2, failed=fail) if fail else
                              dict(chk, rel_max_diff=float(np.max(np.abs(uy2 - uy_ref)) / scale), wall_s=w2))
    meta["error_estimate"] = _ref_error_estimate(meta)
    if cache_path:
        np.savez(cache_path, t=t_ref, uy=uy_ref, meta=json.dumps(meta))
    return t_ref, uy_ref, meta


def bench_p3(cfg, uy_ref, ref_scale):
    """The work-precision grid: returns rows (one per N, inertia, integrator, rho, dt) and tip histories."""
    c = P3
    rows, hist = [], {}
    for inertia, N, kind, dts in cfg["grid"]:
        model, params, ids = p3_model(N, inertia)
        rhos = [0.6, 1.0, 0.0] if kind == "ms" else [0.6, 1.0]
        for dt in dts:
            se = int(round(c["out_dt"] / dt))
            try:
                res, comp = timed_runs(model, params, c["t_end"], dt, kind, rhos, se)
            except Exception as e:  # a failure is a result too
                rows.append(dict(inertia=inertia, N=N, integrator=kind, dt=dt, error=None, failed=repr(e)))
                print(f"  P3 {inertia} N={N} {kind} dt={dt:g}: FAILED {e!r}", flush=True)
                continue
            for rho, r in res.items():
                sim = r["sim"]
                uy = sim.position[:, -1, 1] - sim.position[0, -1, 1]
                ok = sim.status == jf.Status.SUCCESS and uy.shape == uy_ref.shape
                err = float(np.max(np.abs(uy - uy_ref)) / ref_scale) if ok else None
                if not ok:
                    r["failed_at_s"] = float(sim.time[-1])
                    print(f"  P3 {inertia} N={N} {kind} rho={rho} dt={dt:g}: FAILED at t = {sim.time[-1]:.4g} s "
                          f"({sim.status})", flush=True)
                hist[(inertia, N, kind, rho, dt)] = (sim.time, sim.position[:, -1].copy())
                rows.append(dict(inertia=inertia, N=N, integrator=kind, rho_inf=rho, dt=dt, error=err,
                                 compile_s=comp, s_per_sim_s=r["run_s"] / c["t_end"], **strip(r)))
            r0 = res[rhos[0]]
            print(f"  P3 {inertia:10s} N={N:2d} {kind:6s} dt={dt:<7g} compile {fmt(comp, '.1f')} s, run "
                  f"{r0['run_s']:.2f} s, its/step {r0['its_per_step']:.2f}, error(rho={rhos[0]}) "
                  f"{fmt(rows[-len(rhos)]['error'], '.2e')}", flush=True)
    return rows, hist


def semidiscrete_stability(Ns):
    """Eigenvalues omega^2 of the P3 model linearised at rest (no load): K v = omega^2 M v.

    ``K`` is the Jacobian of the beam term, ``M`` the inertia part of the step Jacobian of
    generalised-alpha with rho_inf = 1 (``da/du = 4 / h^2``; velocities are zero at rest,
    so no gyroscopic part).  A conservative model has real positive omega^2; a complex
    pair means a growing mode (rate ``|Im omega|``) that only numerical dissipation
    (rho_inf < 1) removes.  Internal API (None if it changed).
    """
    try:
        from jfvbeam import assembly, integrators
        from jfvbeam.analyses import dynamic as dyn
        from jfvbeam.state import initial_state
    except Exception as e:
        return dict(error=repr(e))
    out = []
    for inertia in ("lumped", "consistent"):
        for n in Ns:
            try:
                model, params, ids = p3_model(n, inertia)
                params = jf.set_load(model, params, "tip", force=(0.0, 0.0, 0.0))
                st = initial_state(params)
                z3 = jnp.zeros((model.n_nodes, 3))
                hist = integrators.initial_history(z3, z3, z3, z3)
                h = 1e-3
                c = integrators.coefficients("galpha", 1.0, h, h, False)
                ctx = dyn._Ctx("step", "galpha", c, jnp.float64(h))
                terms = dyn._terms(ctx, model, params, st, hist, dyn.load_amplitudes(model, params, jnp.float64(h)),
                                   dyn.derive(model, params))
                free = model.free_dofs
                z0 = jnp.zeros(model.n_unknowns)
                J, K = jax.jit(lambda z: (assembly.residual_and_jacobian(terms, z)[1],
                                          assembly.residual_and_jacobian(terms[:1], z)[1]))(z0)
                J, K = np.asarray(J)[np.ix_(free, free)], np.asarray(K)[np.ix_(free, free)]
                M = (J - K) * h * h / 4.0
                lam = np.linalg.eigvals(np.linalg.solve(M, K))
                om = np.sqrt(lam.astype(complex))
                k = int(np.argmax(np.abs(om.imag)))
                asym = lambda A: float(np.linalg.norm(A - A.T) / np.linalg.norm(A))
                out.append(dict(inertia=inertia, N=n, asym_K=asym(K), asym_M=asym(M),
                                max_rel_imag_omega2=float(np.max(np.abs(lam.imag) / np.abs(lam))),
                                max_growth_rate=float(abs(om[k].imag)), at_omega=float(abs(om[k])),
                                omega_max=float(np.max(np.abs(om))), omega_1=float(np.min(np.abs(om)))))
                r = out[-1]
                print(f"  P3 linearised at rest, {inertia} N={n}: asym K {r['asym_K']:.1e}, asym M {r['asym_M']:.1e}, "
                      f"largest growth rate {r['max_growth_rate']:.3g} 1/s at |omega| = {r['at_omega']:.3g} rad/s",
                      flush=True)
            except Exception as e:
                out.append(dict(inertia=inertia, N=n, error=repr(e)))
    return out


def pareto(rows):
    """Cheapest-first Pareto front (run time, error) of the P3 rows."""
    ok = sorted((r for r in rows if r.get("error") is not None), key=lambda r: (r["run_s"], r["error"]))
    front, best = [], np.inf
    for r in ok:
        if r["error"] < best:
            front.append(r)
            best = r["error"]
    return front


def peer_comparison(rows):
    """For each peer figure, the cheapest (CPU time) jfvbeam run of P3 with an error at most the peer's.

    ``jfvbeam``: any run of the grid; ``jfvbeam_robust``: a run whose configuration (inertia,
    N, integrator, rho_inf) also stays at or below the error at every smaller dt of the grid
    (this excludes points where the time error happens to cancel part of the spatial error).
    """
    out = []
    ok = [r for r in rows if r.get("error") is not None]
    keys = ("inertia", "N", "integrator", "rho_inf", "dt", "error", "run_s", "cpu_s", "compile_s")
    cfg = lambda r: (r["inertia"], r["N"], r["integrator"], r["rho_inf"])
    for code, N, dt, err, cpu in PEER_P3:
        cand = [r for r in ok if r["error"] <= err]
        robust = [r for r in cand if all(q.get("error") is not None and q["error"] <= err
                                         for q in rows if q.get("rho_inf") is not None and cfg(q) == cfg(r)
                                         and q["dt"] < r["dt"])]
        best = min(cand, key=lambda r: r["cpu_s"]) if cand else None
        rb = min(robust, key=lambda r: r["cpu_s"]) if robust else None
        out.append(dict(peer=code, peer_N=N, peer_dt=dt, peer_error=err, peer_cpu_s=cpu,
                        jfvbeam=None if best is None else {k: best[k] for k in keys},
                        jfvbeam_robust=None if rb is None else {k: rb[k] for k in keys}))
    return out


# --------------------------------------------------------------------------------------
# P5: cost per step against MBDyn; first frequency
# --------------------------------------------------------------------------------------
def bench_p5(Ns, probe_Ns, probe_steps, timing, probe_budget_s=300.0):
    c = P5
    rows = []
    mb = {n: mbdyn_history(f"dyn_cantilever_N{n}_tip.csv") for n in (4, 16)
          if os.path.exists(os.path.join(DATA, f"dyn_cantilever_N{n}_tip.csv"))}
    for n in list(Ns) + list(probe_Ns):
        probe = n in probe_Ns
        steps = probe_steps if probe else c["steps"]
        done = [r for r in rows if r.get("ms_per_step")]
        if probe and done:  # dense LU: cost ~ N^3 at large N; skip a probe that would take too long
            last = done[-1]
            est = 2 * steps * last["ms_per_step"] * 1e-3 * (n / last["N"]) ** 3
            if est > probe_budget_s:
                rows.append(dict(N=n, probe=True, skipped=f"estimated {est:.0f} s > {probe_budget_s:.0f} s"))
                print(f"  P5 N={n}: skipped (estimated {est:.0f} s for the probe)", flush=True)
                continue
        model, params, ids = p5_model(n)
        try:
            res, comp = timed_runs(model, params, steps * c["dt"], c["dt"], "ms", [c["rho"]], 1)
        except Exception as e:
            rows.append(dict(N=n, failed=repr(e)))
            print(f"  P5 N={n}: FAILED {e!r}", flush=True)
            continue
        r = res[c["rho"]]
        sim = r["sim"]
        z = sim.position[:, -1, 2]
        row = dict(N=n, dofs=6 * (2 * n + 1), probe=probe, compile_s=comp,
                   ms_per_step=1e3 * r["run_s"] / r["steps"], cpu_ms_per_step=1e3 * r["cpu_s"] / r["steps"],
                   mbdyn_cpu_ms_per_step=mbdyn_cpu_ms(timing, "dyn_cantilever", n), **strip(r))
        if row["mbdyn_cpu_ms_per_step"]:
            row["ratio_cpu_vs_mbdyn"] = row["cpu_ms_per_step"] / row["mbdyn_cpu_ms_per_step"]
            row["ratio_wall_vs_mbdyn_cpu"] = row["ms_per_step"] / row["mbdyn_cpu_ms_per_step"]
        if not probe:
            row["f1_hz"] = first_frequency(sim.time, z)
            row["f1_rel_vs_timoshenko"] = row["f1_hz"] / c["f1_timoshenko_hz"] - 1
            row["z_tip_max"] = float(z.max())
            if n in mb:
                h = mb[n]
                row["mbdyn_f1_hz"] = first_frequency(h["t"], h["z_tip"])
                k = min(len(h["t"]), len(sim.time))
                if np.allclose(h["t"][:k], sim.time[:k], atol=1e-9):
                    row["max_abs_dz_vs_mbdyn"] = float(np.max(np.abs(z[:k] - h["z_tip"][:k])))
                    row["rel_dz_vs_mbdyn"] = row["max_abs_dz_vs_mbdyn"] / float(np.max(np.abs(h["z_tip"])))
        rows.append(row)
        print(f"  P5 N={n:3d}{' (probe)' if probe else ''}: compile {fmt(comp, '.1f')} s, {row['ms_per_step']:.3g} ms/step "
              f"(CPU {row['cpu_ms_per_step']:.3g}), {row['its_per_step']:.2f} its/step, f1 {fmt(row.get('f1_hz'), '.5g')} Hz",
              flush=True)
    return rows


def lu_cost(sizes, max_s=20.0):
    """Wall time of one dense n x n LU factorisation inside jit (jax.scipy.linalg.lu_factor).

    ``k`` factorisations run in one jitted ``fori_loop`` (so the dispatch cost is amortised);
    the figure is the median over 3 calls divided by ``k``.
    """
    import jax.scipy.linalg as jsl

    out = []
    rng = np.random.default_rng(0)
    for n in sizes:
        k = int(max(1, min(200, 2e8 / n**3)))

        @jax.jit
        def f(A):
            return jax.lax.fori_loop(0, k, lambda i, acc: acc + jsl.lu_factor(A + i * 1e-9)[0][0, 0], 0.0)

        A = jnp.asarray(rng.standard_normal((n, n)) + n * np.eye(n))
        jax.block_until_ready(f(A))
        ts, t_start = [], time.perf_counter()
        while len(ts) < 3 and (time.perf_counter() - t_start < max_s or not ts):
            t = time.perf_counter()
            jax.block_until_ready(f(A))
            ts.append((time.perf_counter() - t) / k)
        out.append(dict(n=n, lu_ms=1e3 * float(np.median(ts)), per_call=k, repeats=len(ts)))
        print(f"  dense LU n={n}: {out[-1]['lu_ms']:.3g} ms", flush=True)
    return out


def step_breakdown(Ns, k_target_s=0.3):
    """Cost of the pieces of one Newton iteration of P5 (internal API; None if it changed).

    Times, inside one jitted fori_loop (dispatch amortised): the assembled residual and dense
    Jacobian (``assembly.residual_and_jacobian`` of the step terms: vmapped jacfwd of every
    element kernel + scatter into the dense matrix), the residual alone, and the
    equilibrated dense LU factorisation of the free block.
    """
    try:
        import jax.scipy.linalg as jsl
        from jfvbeam import assembly, integrators
        from jfvbeam.analyses import dynamic as dyn
        from jfvbeam.newton import equilibrate
        from jfvbeam.state import initial_state
    except Exception as e:  # internals moved
        return dict(error=repr(e))
    out = []
    for n in Ns:
        try:
            model, params, ids = p5_model(n)
            st = initial_state(params)
            N = model.n_nodes
            z3 = jnp.zeros((N, 3))
            hist = integrators.initial_history(z3, z3, z3, z3)
            c = integrators.coefficients("ms", 0.6, 1e-3, 1e-3, False)
            ctx = dyn._Ctx("step", "ms", c, jnp.float64(1e-3))
            dv = dyn.derive(model, params)
            lp = dyn.load_amplitudes(model, params, jnp.float64(1e-3))
            terms = dyn._terms(ctx, model, params, st, hist, lp, dv)
            free = model.free_dofs
            z0 = jnp.zeros(model.n_unknowns)

            def loop(body, k):
                return jax.jit(lambda z: jax.lax.fori_loop(0, k, lambda i, acc: acc + body(z + i * 1e-12), 0.0))

            pieces = {
                "residual_and_jacobian": lambda z: jnp.sum(assembly.residual_and_jacobian(terms, z)[1][0]),
                "residual": lambda z: jnp.sum(assembly.residual(terms, z)[0]),
            }
            J = assembly.residual_and_jacobian(terms, z0)[1]

            def lu(z):  # as in newton.factor: gather the free block, equilibrate, factorise
                B = (J + z[0])[jnp.ix_(free, free)]
                dr, dc = equilibrate(B)
                return jsl.lu_factor(B * dr[:, None] * dc[None, :])[0][0, 0]

            pieces["equilibrated_lu"] = lu
            row = dict(N=n, unknowns=int(len(free)))
            # the consistent start of every simulate call (initial accelerations and multipliers:
            # dense least squares, or a banded LU from dynamic.START_BANDED_MIN free unknowns),
            # its program alone, best of 3 after a first call
            start = jax.jit(lambda p: dyn._initial(model, "ms", p, initial_state(p))[1].a)
            jax.block_until_ready(start(params))
            ts = []
            for _ in range(3):
                t = time.perf_counter()
                jax.block_until_ready(start(params))
                ts.append(time.perf_counter() - t)
            row["consistent_start_ms"] = 1e3 * min(ts)
            for name, fn in pieces.items():
                f1 = loop(fn, 1)
                jax.block_until_ready(f1(z0))
                t = time.perf_counter()
                jax.block_until_ready(f1(z0))
                one = time.perf_counter() - t
                k = int(max(1, min(500, k_target_s / max(one, 1e-6))))
                fk = loop(fn, k)
                jax.block_until_ready(fk(z0))
                ts = []
                for _ in range(3):
                    t = time.perf_counter()
                    jax.block_until_ready(fk(z0))
                    ts.append((time.perf_counter() - t) / k)
                row[name + "_ms"] = 1e3 * float(np.median(ts))
            out.append(row)
            print(f"  P5 N={n}: residual+Jacobian {row['residual_and_jacobian_ms']:.3g} ms, residual "
                  f"{row['residual_ms']:.3g} ms, equilibrated LU {row['equilibrated_lu_ms']:.3g} ms, consistent start "
                  f"{row['consistent_start_ms']:.3g} ms (once per call)", flush=True)
        except Exception as e:
            out.append(dict(N=n, error=repr(e)))
    return out


# --------------------------------------------------------------------------------------
# P6: flexible pendulum
# --------------------------------------------------------------------------------------
def bench_p6(Ns, timing, save_every=2):
    c = P6
    rows = []
    mb = {n: mbdyn_history(f"pendulum_N{n}_tip.csv") for n in (4, 16)
          if os.path.exists(os.path.join(DATA, f"pendulum_N{n}_tip.csv"))}
    for n in Ns:
        model, params, ids = p6_model(n)
        try:
            res, comp = timed_runs(model, params, c["t_end"], c["dt"], "ms", [c["rho"]], save_every)
        except Exception as e:
            rows.append(dict(N=n, failed=repr(e)))
            print(f"  P6 N={n}: FAILED {e!r}", flush=True)
            continue
        r = res[c["rho"]]
        sim = r["sim"]
        z = sim.position[:, -1, 2]
        row = dict(N=n, dofs=6 * (2 * n + 1) + 5, compile_s=comp, z_tip_2s=float(z[-1]),
                   z_tip_minus_mbdyn256=float(z[-1] - c["z_tip_mbdyn_N256"]),
                   ms_per_step=1e3 * r["run_s"] / r["steps"], cpu_ms_per_step=1e3 * r["cpu_s"] / r["steps"],
                   mbdyn_cpu_ms_per_step=mbdyn_cpu_ms(timing, "pendulum", n),
                   max_violation=float(np.max(sim.violation)), **strip(r))
        if row["mbdyn_cpu_ms_per_step"]:
            row["ratio_cpu_vs_mbdyn"] = row["cpu_ms_per_step"] / row["mbdyn_cpu_ms_per_step"]
            row["ratio_wall_vs_mbdyn_cpu"] = row["ms_per_step"] / row["mbdyn_cpu_ms_per_step"]
        if n in mb:
            h = mb[n]
            row["mbdyn_z_tip_2s"] = float(h["z_tip"][-1])
            k = min(len(h["t"]), len(sim.time))
            if np.allclose(h["t"][:k], sim.time[:k], atol=1e-9):
                row["max_abs_dz_vs_mbdyn"] = float(np.max(np.abs(z[:k] - h["z_tip"][:k])))
        rows.append(row)
        print(f"  P6 N={n:3d}: compile {fmt(comp, '.1f')} s, {row['ms_per_step']:.3g} ms/step (CPU "
              f"{row['cpu_ms_per_step']:.3g}), {row['its_per_step']:.2f} its/step, z_tip(2 s) {z[-1]:.6f}", flush=True)
    return rows


# --------------------------------------------------------------------------------------
# diffrax reference on a small case
# --------------------------------------------------------------------------------------
def bench_diffrax(cfg, hist):
    from jfvbeam.validation import diffrax_reference

    c = P3
    N, inertia, t_end = cfg["N"], cfg["inertia"], cfg["t_end"]
    model, params, ids = p3_model(N, inertia)
    ts = np.round(np.arange(0, round(t_end / c["out_dt"]) + 1) * c["out_dt"], 12)
    refs, runs = {}, []
    for rtol, atol in cfg["tols"]:
        t = time.perf_counter()
        cpu = time.process_time()
        try:
            x, R = diffrax_reference(model, params, t_end, ts, rtol, atol)
        except Exception as e:
            runs.append(dict(rtol=rtol, atol=atol, failed=repr(e)))
            print(f"  diffrax rtol={rtol:g}: FAILED {e!r}", flush=True)
            continue
        wall, cpu = time.perf_counter() - t, time.process_time() - cpu
        refs[rtol] = x[:, -1]
        runs.append(dict(rtol=rtol, atol=atol, wall_s=wall, cpu_s=cpu))
        print(f"  diffrax Kvaerno5 N={N} {inertia} t_end={t_end} rtol={rtol:g}: {wall:.1f} s (one call, incl. "
              f"tracing and compilation)", flush=True)
    if not refs:
        return dict(config=cfg, runs=runs, agreement=[])
    best = min(refs)
    xr = refs[best]
    uy_r = xr[:, 1] - xr[0, 1]
    scale = float(np.max(np.abs(uy_r)))
    for run in runs:
        if run.get("rtol") in refs and run["rtol"] != best:
            run["rel_max_diff_uy_vs_tightest"] = float(np.max(np.abs(refs[run["rtol"]][:, 1] - xr[:, 1])) / scale)
    agree = []
    k = len(ts)
    for (inr, n, kind, rho, dt), (tt, xt) in sorted(hist.items(), key=lambda kv: (kv[0][2], kv[0][3], -kv[0][4])):
        if inr != inertia or n != N or len(tt) < k or not np.allclose(tt[:k], ts, atol=1e-9):
            continue
        d = xt[:k] - xr
        agree.append(dict(integrator=kind, rho_inf=rho, dt=dt,
                          rel_max_diff_uy=float(np.max(np.abs(d[:, 1])) / scale),
                          max_abs_diff_xyz=float(np.max(np.linalg.norm(d, axis=1)))))
    return dict(config=cfg, reference_rtol=best, max_abs_uy=scale, runs=runs, agreement=agree)


# --------------------------------------------------------------------------------------
# output
# --------------------------------------------------------------------------------------
def print_tables(res):
    p3 = res.get("P3")
    if p3:
        ref = p3["reference"]
        print(f"\nP3 reference: {ref['label']} (max |u_y| = {ref['max_abs_uy']:.6f} m; estimated own error "
              f"{fmt(ref.get('error_estimate'), '.1e')})")
        for f in ref.get("failed_candidates", []):
            print(f"  candidate N={f['N']} dt={f['dt']:g} {f['integrator']} rho={f['rho']} {f['inertia']}: FAILED at "
                  f"t = {f['failed_at_s']:.4g} s")
        for chk in ref.get("checks", []):
            print(f"  check N={chk['N']} dt={chk['dt']:g} {chk['integrator']} rho={chk['rho']} {chk['inertia']}: "
                  + (f"max |diff| / max |u_ref| = {chk['rel_max_diff']:.2e}" if "rel_max_diff" in chk else "FAILED"))
        rows = [r for r in p3["rows"] if r.get("error") is not None or r.get("failed")]
        table("P3 work-precision (run = median wall s for 1 s simulated; compile apart)",
              ["inertia", "N", "integrator", "rho", "dt", "error", "run s", "CPU s", "compile s", "its/step"],
              [[r["inertia"], r["N"], r["integrator"], fmt(r.get("rho_inf")), fmt(r["dt"]), fmt(r.get("error"), ".2e"),
                fmt(r.get("run_s")), fmt(r.get("cpu_s")), fmt(r.get("compile_s"), ".1f"), fmt(r.get("its_per_step"), ".2f")]
               for r in rows])
        def cfgs(j):
            return "-" if j is None else f"{j['inertia']} N={j['N']} {j['integrator']} rho={j['rho_inf']} dt={j['dt']:g}"

        table("P3: cheapest jfvbeam run (CPU s) at or below each peer's error (peers: earlier figures, not rerun; "
              "robust = stays below at every smaller dt)",
              ["peer", "N", "dt", "error", "CPU s", "jfvbeam", "error", "CPU s", "jfvbeam robust", "error", "CPU s"],
              [[p["peer"], p["peer_N"], fmt(p["peer_dt"]), fmt(p["peer_error"]), fmt(p["peer_cpu_s"]),
                cfgs(p["jfvbeam"]), fmt(p["jfvbeam"] and p["jfvbeam"]["error"], ".2e"),
                fmt(p["jfvbeam"] and p["jfvbeam"]["cpu_s"]), cfgs(p["jfvbeam_robust"]),
                fmt(p["jfvbeam_robust"] and p["jfvbeam_robust"]["error"], ".2e"),
                fmt(p["jfvbeam_robust"] and p["jfvbeam_robust"]["cpu_s"])] for p in p3["peer_comparison"]])
    if p3 and isinstance(p3.get("semidiscrete_stability"), list):
        table("P3 linearised at rest (no load): K v = omega^2 M v; complex omega^2 = growing mode",
              ["inertia", "N", "asym K", "asym M", "max |Im w^2|/|w^2|", "growth rate 1/s", "at |omega| rad/s",
               "omega_1 rad/s", "omega_max rad/s"],
              [[r["inertia"], r["N"], fmt(r.get("asym_K"), ".1e"), fmt(r.get("asym_M"), ".1e"),
                fmt(r.get("max_rel_imag_omega2"), ".1e"), fmt(r.get("max_growth_rate")), fmt(r.get("at_omega")),
                fmt(r.get("omega_1"), ".5g"), fmt(r.get("omega_max"))] for r in p3["semidiscrete_stability"]])
    if res.get("P5"):
        table("P5 cost per step (ms rho 0.6, dt 1e-3; MBDyn: CPU ms/step, UMFPACK, tests/data/dynamic_timing.csv)",
              ["N", "dofs", "steps", "compile s", "wall ms/step", "CPU ms/step", "its/step", "MBDyn CPU ms/step",
               "CPU ratio", "f1 Hz", "f1 rel. vs 17.6897", "MBDyn f1 Hz", "max |dz| vs MBDyn"],
              [[r["N"], r.get("dofs"), r.get("steps"), fmt(r.get("compile_s"), ".1f"), fmt(r.get("ms_per_step")),
                fmt(r.get("cpu_ms_per_step")), fmt(r.get("its_per_step"), ".2f"), fmt(r.get("mbdyn_cpu_ms_per_step")),
                fmt(r.get("ratio_cpu_vs_mbdyn"), ".2f"), fmt(r.get("f1_hz"), ".6g"),
                fmt(r.get("f1_rel_vs_timoshenko"), ".2e"), fmt(r.get("mbdyn_f1_hz"), ".6g"),
                fmt(r.get("max_abs_dz_vs_mbdyn"), ".2e")] for r in res["P5"]])
    if res.get("dense_lu"):
        p5 = {r["dofs"] - 6: r for r in res.get("P5", []) if r.get("dofs")}
        table("Dense LU factorisation alone (jax.scipy.linalg.lu_factor, one call) against the P5 cost per step",
              ["free unknowns", "LU ms", "P5 wall ms/step", "P5 its/step"],
              [[d["n"], fmt(d["lu_ms"]), fmt(p5.get(d["n"], {}).get("ms_per_step")),
                fmt(p5.get(d["n"], {}).get("its_per_step"), ".2f")] for d in res["dense_lu"]])
    if isinstance(res.get("step_breakdown"), list):
        p5 = {r["N"]: r for r in res.get("P5", []) if r.get("ms_per_step")}
        table("Where a P5 step goes (pieces timed alone inside jit; a step = ~1 Jacobian + LU and ~2 residuals "
              "with the default modified Newton)",
              ["N", "free unknowns", "residual+Jacobian ms", "residual ms", "gather + equilibrate + LU ms",
               "consistent start ms (once per call)", "P5 wall ms/step"],
              [[r["N"], r.get("unknowns"), fmt(r.get("residual_and_jacobian_ms")), fmt(r.get("residual_ms")),
                fmt(r.get("equilibrated_lu_ms")), fmt(r.get("consistent_start_ms")),
                fmt(p5.get(r["N"], {}).get("ms_per_step"))]
               for r in res["step_breakdown"]])
    if res.get("P6"):
        table("P6 flexible pendulum (ms rho 0.6, dt 1e-3, 2 s; MBDyn N=256 z_tip(2 s) = -0.032499)",
              ["N", "compile s", "z_tip(2 s)", "minus MBDyn256", "MBDyn same N", "max |dz| vs MBDyn", "wall ms/step",
               "CPU ms/step", "its/step", "MBDyn CPU ms/step", "CPU ratio"],
              [[r["N"], fmt(r.get("compile_s"), ".1f"), fmt(r.get("z_tip_2s"), ".6f"),
                fmt(r.get("z_tip_minus_mbdyn256"), ".2e"), fmt(r.get("mbdyn_z_tip_2s"), ".6f"),
                fmt(r.get("max_abs_dz_vs_mbdyn"), ".2e"), fmt(r.get("ms_per_step")), fmt(r.get("cpu_ms_per_step")),
                fmt(r.get("its_per_step"), ".2f"), fmt(r.get("mbdyn_cpu_ms_per_step")),
                fmt(r.get("ratio_cpu_vs_mbdyn"), ".2f")] for r in res["P6"]])
    d = res.get("diffrax")
    if d:
        c = d["config"]
        table(f"diffrax Kvaerno5 reference, P3 N={c['N']} {c['inertia']} over {c['t_end']} s",
              ["rtol", "atol", "wall s (one call)", "CPU s", "rel. diff vs tightest"],
              [[fmt(r["rtol"]), fmt(r["atol"]), fmt(r.get("wall_s"), ".1f"), fmt(r.get("cpu_s"), ".1f"),
                fmt(r.get("rel_max_diff_uy_vs_tightest"), ".2e")] for r in d["runs"]])
        table("jfvbeam against diffrax (same model): max |u_y - u_dfx| / max |u_dfx| over t_k = 0.01 k",
              ["integrator", "rho", "dt", "rel. diff u_y", "max |dx| m"],
              [[a["integrator"], fmt(a["rho_inf"]), fmt(a["dt"]), fmt(a["rel_max_diff_uy"], ".2e"),
                fmt(a["max_abs_diff_xyz"], ".2e")] for a in d["agreement"]])


def plots(res, out, tag, load_note):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return []
    files = []
    p3 = res.get("P3")
    if p3:
        fig, axes = plt.subplots(1, 2, figsize=(13, 5.2), sharex=True, sharey=True)
        colors = {("ms", 0.6): "C0", ("ms", 1.0): "C1", ("ms", 0.0): "C2", ("galpha", 0.6): "C3", ("galpha", 1.0): "C4"}
        markers = {4: "o", 8: "s", 16: "^", 32: "D"}
        for ax, inertia in zip(axes, ("lumped", "consistent")):
            rows = [r for r in p3["rows"] if r["inertia"] == inertia and r.get("error")]
            for (kind, rho), col in colors.items():
                for N, mk in markers.items():
                    rr = sorted([r for r in rows if r["integrator"] == kind and r["rho_inf"] == rho and r["N"] == N],
                                key=lambda r: r["dt"])
                    if rr:
                        ax.loglog([r["error"] for r in rr], [r["cpu_s"] / P3["t_end"] for r in rr], marker=mk, color=col,
                                  ls="-", lw=1, ms=5, label=f"{kind} rho={rho:g}, N={N}")
            for code, N, dt, err, cpu in PEER_P3:
                if "PyElastica" in code:
                    continue
                ax.loglog(err, cpu, "k*" if "Exudyn" in code else "kP", ms=9)
                ax.annotate(f"{code.split()[0]} N={N} dt={dt:g}", (err, cpu), fontsize=7, xytext=(4, 2),
                            textcoords="offset points")
            ax.axvline(2e-3, color="0.6", ls=":", lw=1)
            est = p3["reference"].get("error_estimate")
            if est:
                ax.axvspan(1e-5, 2 * est, color="0.85", zorder=0)
                ax.text(1.1e-4, 0.03, "below 2x the\nreference's\nown error", fontsize=7, color="0.4",
                        transform=ax.get_xaxis_transform())
            ax.set_xlim(1e-4, 5e-2)
            ax.set(xlabel="error: max_k |u_y - u_ref| / max |u_ref|", title=f"{inertia} beam inertia")
            ax.grid(True, which="both", alpha=0.3)
        axes[0].set_ylabel("CPU time per simulated second [s] (compile apart)")
        h, lab = axes[0].get_legend_handles_labels()
        h2, lab2 = axes[1].get_legend_handles_labels()
        seen = dict(zip(lab, h))
        seen.update(dict(zip(lab2, h2)))
        fig.legend(list(seen.values()), list(seen.keys()), loc="center right", fontsize=7)
        fig.suptitle(f"P3 work-precision (jfvbeam process CPU time; black: peers' earlier CPU figures, not rerun)\n"
                     f"measured under load on a shared 2-core machine ({load_note})", fontsize=10)
        fig.tight_layout(rect=(0, 0, 0.82, 0.93))
        f = os.path.join(out, f"p3_work_precision{tag}.png")
        fig.savefig(f, dpi=110)
        plt.close(fig)
        files.append(f)
    if res.get("P5") or res.get("P6"):
        fig, ax = plt.subplots(figsize=(7.5, 5.2))
        for key, col, case in (("P5", "C0", "dyn_cantilever"), ("P6", "C3", "pendulum")):
            rows = [r for r in res.get(key) or [] if r.get("ms_per_step")]
            if not rows:
                continue
            ax.loglog([r["N"] for r in rows], [r["ms_per_step"] for r in rows], "o-", color=col,
                      label=f"jfvbeam {key} wall")
            ax.loglog([r["N"] for r in rows], [r["cpu_ms_per_step"] for r in rows], "o:", color=col, mfc="none",
                      label=f"jfvbeam {key} CPU")
            mb = res["mbdyn_timing"].get(case, {})
            ns = sorted(mb)
            ax.loglog(ns, [min(x["cpu_ms_per_step"] for x in mb[n]) for n in ns], "s--", color=col, alpha=0.6,
                      label=f"MBDyn {key} CPU (UMFPACK)")
        for lab, d in PEER_SCALING.items():
            ns = sorted(d)
            ax.loglog(ns, [1e3 * d[n] for n in ns], "k*--", alpha=0.5, label=lab + " (earlier figure)")
        ax.set(xlabel="number of elements N", ylabel="ms per time step",
               title=f"Cost per step, dt = 1e-3, ms rho 0.6\nmeasured under load on a shared 2-core machine ({load_note})")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        f = os.path.join(out, f"p5_p6_cost_per_step{tag}.png")
        fig.savefig(f, dpi=110)
        plt.close(fig)
        files.append(f)
    d = res.get("diffrax")
    if d and d["agreement"]:
        fig, ax = plt.subplots(figsize=(6.5, 4.8))
        for (kind, rho), col in {("ms", 0.6): "C0", ("ms", 1.0): "C1", ("ms", 0.0): "C2", ("galpha", 0.6): "C3",
                                 ("galpha", 1.0): "C4"}.items():
            a = sorted([a for a in d["agreement"] if a["integrator"] == kind and a["rho_inf"] == rho],
                       key=lambda a: a["dt"])
            if a:
                ax.loglog([x["dt"] for x in a], [x["rel_max_diff_uy"] for x in a], "o-", color=col,
                          label=f"{kind} rho={rho:g}")
        c = d["config"]
        ax.set(xlabel="dt [s]", ylabel="max |u_y - u_diffrax| / max |u_diffrax|",
               title=f"P3 N={c['N']} {c['inertia']}, 0-{c['t_end']} s: jfvbeam vs diffrax Kvaerno5\n"
                     f"(same spatial model; measured under load, {load_note})")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        f = os.path.join(out, f"p3_vs_diffrax{tag}.png")
        fig.savefig(f, dpi=110)
        plt.close(fig)
        files.append(f)
    return files


# --------------------------------------------------------------------------------------
# configurations
# --------------------------------------------------------------------------------------
DTS = [2e-3, 1e-3, 5e-4, 2.5e-4]
# galpha rho_inf = 1 (and 0.9, and ms rho_inf = 1) diverge on P3 with consistent inertia at dt = 1.25e-4 (energy
# grows from t ~ 0.15 s; see the README), so the reference uses rho_inf = 0.6; the next candidates are fallbacks.
REF = [dict(N=32, dt=1.25e-4, integrator="galpha", rho=0.6, inertia="consistent"),
       dict(N=32, dt=1.25e-4, integrator="galpha", rho=0.6, inertia="lumped")]
REF_CHECKS = [dict(N=16, dt=1.25e-4), dict(N=32, dt=2.5e-4)]  # same integrator, rho and inertia as the reference


def configs(mode):
    if mode == "quick":
        return dict(
            ref=[dict(N=16, dt=5e-4, integrator="galpha", rho=0.6, inertia="consistent")], ref_checks=[],
            grid=[("lumped", 4, "ms", [1e-3]), ("lumped", 4, "galpha", [1e-3])],
            p5_N=[4], p5_probe_N=[], p5_probe_steps=0, p6_N=[4], stability_N=[16],
            diffrax=dict(N=4, inertia="lumped", t_end=0.05, tols=[(1e-6, 1e-9)]))
    if mode == "all":  # the complete requested grid (about 45 minutes on the busy 2-core machine)
        grid = [(inr, N, kind, DTS) for inr in ("lumped", "consistent") for N in (4, 8, 16) for kind in ("ms", "galpha")]
        return dict(ref=REF, ref_checks=REF_CHECKS, grid=grid, p5_N=[4, 16, 64], p5_probe_N=[128, 256], p5_probe_steps=4,
                    breakdown_extra_N=[128, 256], p6_N=[4, 16, 64], stability_N=[4, 8, 16, 32],
                    diffrax=dict(N=4, inertia="lumped", t_end=0.2, tols=[(1e-6, 1e-9), (1e-8, 1e-10)]))
    # full (default): every new dt compiles again (~10-35 s each), so the grid is cut to fit 20 minutes
    dts3 = DTS[:3]
    grid = [("lumped", N, "ms", dts3) for N in (4, 8, 16)] + [("consistent", N, "ms", dts3) for N in (4, 8)] + \
           [("consistent", 4, "galpha", dts3), ("lumped", 4, "galpha", [1e-3])]
    return dict(ref=REF, ref_checks=REF_CHECKS, grid=grid, p5_N=[4, 16, 64], p5_probe_N=[], p5_probe_steps=4,
                breakdown_extra_N=[256], p6_N=[4, 16, 64], stability_N=[8, 16, 32],
                diffrax=dict(N=4, inertia="lumped", t_end=0.2, tols=[(1e-6, 1e-9)]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--quick", action="store_true", help="reduced sizes (under 3 minutes)")
    g.add_argument("--all", action="store_true", help="the complete P3 grid (about 45 minutes)")
    ap.add_argument("--out", default=os.path.join(HERE, "results"), help="output folder")
    ap.add_argument("--parts", default="p3,p5,p6,diffrax", help="comma-separated subset of p3,p5,p6,diffrax")
    args = ap.parse_args(argv)
    mode = "quick" if args.quick else ("all" if args.all else "full")
    parts = set(args.parts.split(","))
    cfg = configs(mode)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()
    tag = {"quick": "_quick", "all": "_all", "full": ""}[mode]
    nopt = inspect.signature(jf.simulate).parameters["newton_options"].default
    print(f"jfvbeam dynamic benchmarks ({mode}); OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}, "
          f"XLA_FLAGS={os.environ.get('XLA_FLAGS')!r}, JFVBEAM_NO_CACHE={os.environ.get('JFVBEAM_NO_CACHE')}, "
          f"load {load_avg()}", flush=True)
    res = {
        "meta": {
            "command": "python benchmarks/bench_dynamics.py" + {"quick": " --quick", "all": " --all", "full": ""}[mode],
            "date": time.strftime("%Y-%m-%d %H:%M:%S"), "git": git_info(),
            "python": sys.version.split()[0], "jax": jax.__version__, "numpy": np.__version__,
            "jfvbeam": getattr(jf, "__version__", "?"), "platform": platform.platform(),
            "cpu_count": os.cpu_count(), "cpu_affinity": sorted(os.sched_getaffinity(0)),
            "device": str(jax.devices()[0]), "load_avg_start": load_avg(),
            "env": {k: os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "XLA_FLAGS",
                                                     "JFVBEAM_NO_CACHE")},
            "newton_options_default": dict(nopt._asdict()) if hasattr(nopt, "_asdict") else str(nopt),
            "config": json.loads(json.dumps(cfg)),
            "timing": "first call = trace + compile + run; compile = first call - median run; run = median wall "
                      "time of repeated jf.simulate calls (3 if < 0.3 s, 2 if < 1.5 s, else 1) incl. numpy conversion; "
                      "CPU = process CPU time of the same calls",
        },
        "peer_reference": {"source": PEER_SOURCE, "P3": [dict(zip(("code", "N", "dt", "error", "cpu_s_per_sim_s"), p))
                                                          for p in PEER_P3], "scaling": PEER_SCALING},
        "mbdyn_timing": mbdyn_timing(),
    }
    hist = {}
    if "p3" in parts or "diffrax" in parts:
        print("\nP3 reference", flush=True)
        cache = os.path.join(args.out, "p3_reference.npz")
        if mode == "quick":  # reuse the full run's reference when there is one
            t_ref, uy_ref, ref_meta = p3_reference(REF, REF_CHECKS, cache, read_only=True)
            if t_ref is None:
                t_ref, uy_ref, ref_meta = p3_reference(cfg["ref"], [], None)
        else:
            t_ref, uy_ref, ref_meta = p3_reference(cfg["ref"], cfg["ref_checks"], cache)
        print("\nP3 work-precision grid", flush=True)
        rows, hist = bench_p3(cfg, uy_ref, ref_meta["max_abs_uy"])
        res["P3"] = {"definition": P3, "reference": ref_meta, "rows": rows, "pareto": pareto(rows),
                     "peer_comparison": peer_comparison(rows)}
        print("\nP3 linearised at rest: is the semi-discrete model stable?", flush=True)
        res["P3"]["semidiscrete_stability"] = semidiscrete_stability(cfg.get("stability_N", []))
    if "p5" in parts:
        print("\nP5", flush=True)
        res["P5"] = bench_p5(cfg["p5_N"], cfg["p5_probe_N"], cfg["p5_probe_steps"], res["mbdyn_timing"])
        sizes = [r["dofs"] - 6 for r in res["P5"] if r.get("dofs")]  # free unknowns (root clamped)
        res["dense_lu"] = lu_cost(sizes)
        res["step_breakdown"] = step_breakdown(cfg["p5_N"] + cfg.get("breakdown_extra_N", []))
    if "p6" in parts:
        print("\nP6", flush=True)
        res["P6"] = bench_p6(cfg["p6_N"], res["mbdyn_timing"])
    if "diffrax" in parts:
        print("\ndiffrax reference", flush=True)
        res["diffrax"] = bench_diffrax(cfg["diffrax"], hist)
    res["meta"]["total_wall_s"] = time.perf_counter() - t0
    res["meta"]["load_avg_end"] = load_avg()
    print_tables(res)
    la = [x for x in (res["meta"]["load_avg_start"] or [None])[:1] + (res["meta"]["load_avg_end"] or [None])[:1] if x]
    load_note = "load average " + "-".join(f"{x:.1f}" for x in la) if la else "load unknown"
    files = plots(res, args.out, tag, load_note)
    res["meta"]["plots"] = [os.path.relpath(f, ROOT) for f in files]
    path = os.path.join(args.out, f"bench_dynamics{tag}.json")
    with open(path, "w") as fh:
        json.dump(res, fh, indent=1, default=float)
    print(f"\nwrote {path} and {len(files)} plots; total {res['meta']['total_wall_s']:.1f} s")


if __name__ == "__main__":
    main()
