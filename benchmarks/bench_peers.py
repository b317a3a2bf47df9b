"""jfvbeam against peer codes (Exudyn, PyElastica, flapjax), side by side in ONE run: P1, P3 and P4.

Run from the repository root::

    .venv/bin/python benchmarks/bench_peers.py                 # full run (about 16 min on 2 quiet cores, flapjax about 3 of them)
    .venv/bin/python benchmarks/bench_peers.py --quick         # reduced sizes (about 2 min)
    .venv/bin/python benchmarks/bench_peers.py --peer-python /work/peers_venv/bin/python
    .venv/bin/python benchmarks/bench_peers.py --flapjax-python /work/flapjax_venv/bin/python

jfvbeam's rows run in this process; the peers' rows run as subprocesses of the PEER
python (a separate virtual environment, not a project dependency; see
``benchmarks/peers/README.md``), one subprocess per case, one after the other, so that
nothing else of this script runs at the same time.  flapjax (P1, P3) needs Python >= 3.12
and has its own python (``--flapjax-python``, ``benchmarks/peers/requirements-flapjax.txt``).
If a peer python is missing, the script says so and skips that peer's rows.

Problems (``benchmark-problems.md``): P1 static cantilever (error: tip deflection against
the exact 3.343333e-5 m, relative) and P3 dynamic cantilever step load over 1 s (error:
max over t_k = 0.01 k of |u_y - u_ref| / max |u_ref|, with u_ref the converged jfvbeam run
stored in ``benchmarks/results/p3_reference.npz``, the same reference and measure as
``bench_dynamics.py``; the peers' tip histories are interpolated at t_k).  P4 spinning blade
(the P3 beam on a hub turning about z, cosine spin-up 0 -> 20 rad/s over 2 s, then 100
revolutions, no load; jfvbeam and Exudyn 2D over grids of N and dt): work-precision with
the error max over t_k of |u_t - u_t,ref| / max |u_t,ref|, u_t the hub-frame lead-lag tip
history (the spin-up excites a 2.6 cm lead-lag oscillation that lasts the 100
revolutions), u_ref a fine jfvbeam run stored in ``benchmarks/results/p4_reference.npz``
(checked by a mesh of half its elements, a step twice as long, and Exudyn's N = 64 run at
the same step); with it stability, the mean radial tip elongation after the spin-up
(linear theory 1.333e-3 m) and the cost per step.

Timing
------
* jfvbeam: *compile* = first call - median run; *run* = median wall time of repeated public
  calls (``bench_dynamics.timed_runs`` / ``bench_static.median_time``), *CPU* = process CPU
  time of the same calls.
* Exudyn: *setup* = building the model + ``mbs.Assemble()``; *run* / *CPU* = wall / process
  CPU time of ``SolveStatic`` / ``SolveDynamic`` (median over a few freshly built models
  when a solve is short).  No compilation (C++).
* PyElastica: *setup* = rod, simulator, ``finalize``; *compile* = the first time step
  (numba compilation, or loading numba's on-disk cache); *run* / *CPU* = the other steps,
  scaled to all steps.
* flapjax: *setup* = ``BeamStructure`` + ``set_design_variables``; the solve
  (``static_solve`` / ``dynamic_solve``, Lie-group generalised-alpha rho_inf = 0.6) wrapped
  in ``jax.jit``; *compile* = first call - run; *run* / *CPU* = median of later calls.
* Single-threaded: ``OPENBLAS_NUM_THREADS=1`` etc. and ``--xla_cpu_multi_thread_eigen=false``
  here (set before numpy / jax are imported) and in the peers' environment, Exudyn with
  ``parallel.numberOfThreads = 1``.  jfvbeam's compilation cache is off (``JFVBEAM_NO_CACHE=1``).
* The machine is a shared 2-core CPU machine: the times are indicative; the ratios between
  codes are measured in the same run.

Writes ``benchmarks/results/bench_peers.json`` (``bench_peers_quick.json`` with
``--quick``) and the work-precision plots ``bench_peers_p3.png`` and ``bench_peers_p4.png``
(``_quick``).
"""

from __future__ import annotations

import os

import _bench_env  # noqa: E402,F401  (single-threaded BLAS / Eigen, cache off; before numpy)

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)

import jax  # noqa: E402

import jfvbeam as jf  # noqa: E402
import bench_dynamics as bd  # noqa: E402  (P3 model builder, timed runs)
import bench_static as bs  # noqa: E402  (P1 model builder, median timing)

PEERS_DIR = os.path.join(HERE, "peers")
DEFAULT_PEER_PYTHON = "/work/peers_venv/bin/python"
DEFAULT_FLAPJAX_PYTHON = "/work/flapjax_venv/bin/python"  # Python >= 3.12 (requirements-flapjax.txt)
P1_EXACT = bs.P1["P"] * bs.P1["L"] / bs.P1["GA"] + bs.P1["P"] * bs.P1["L"] ** 3 / (3 * bs.P1["EI"])
GOAL_ERROR = 2e-3  # the P3 target error

# --------------------------------------------------------------------------------------
# configurations
# --------------------------------------------------------------------------------------
def configs(quick):
    if quick:
        return dict(
            jf_p1=[4],
            jf_p3=[("consistent", 4, "galpha", 2e-3), ("consistent", 8, "ms", 1e-3)],
            exudyn_p1=[dict(N=4), dict(N=16)],
            exudyn_p3=[dict(N=16, dt=1e-3, repeats=3), dict(N=32, dt=1e-3, repeats=3),
                       dict(N=16, dt=1e-3, dim=3)],
            elastica_p3=[dict(N=16, dt=5e-5)],
            flapjax_p1=[dict(N=4)], flapjax_p3=[dict(N=8, dt=1e-3)],
            jf_p4=[(4, 1e-3)], p4_revolutions=5, exudyn_p4=[dict(N=16, dt=1e-3)],
        )
    return dict(
        jf_p1=[1, 4],
        # (inertia, N, integrator, dt), rho_inf = 0.6; each (N, dt) compiles once
        jf_p3=[("lumped", 2, "ms", 4e-3), ("lumped", 2, "ms", 2e-3),
               ("lumped", 4, "ms", 5e-3), ("lumped", 4, "ms", 4e-3), ("lumped", 4, "ms", 2e-3),
               ("consistent", 4, "galpha", 2e-3), ("consistent", 4, "galpha", 1e-3),
               ("consistent", 8, "ms", 1e-3), ("consistent", 8, "ms", 5e-4),
               ("consistent", 8, "galpha", 1e-3), ("consistent", 8, "galpha", 8e-4),
               ("consistent", 8, "galpha", 6.25e-4), ("consistent", 8, "galpha", 5e-4),
               ("lumped", 8, "ms", 1e-3), ("lumped", 8, "ms", 5e-4),
               ("lumped", 10, "ms", 1e-3), ("lumped", 10, "ms", 5e-4),
               ("lumped", 12, "ms", 1e-3), ("lumped", 12, "ms", 5e-4)],
        exudyn_p1=[dict(N=1), dict(N=4), dict(N=16), dict(N=64), dict(N=4, dim=3), dict(N=16, dim=3), dict(N=64, dim=3)],
        exudyn_p3=[dict(N=8, dt=1e-3, repeats=3), dict(N=16, dt=1e-3, repeats=3), dict(N=32, dt=1e-3, repeats=3),
                   dict(N=64, dt=1e-3, repeats=3), dict(N=64, dt=5e-4, repeats=3), dict(N=128, dt=1e-3, repeats=3),
                   dict(N=8, dt=1e-3, dim=3), dict(N=16, dt=1e-3, dim=3), dict(N=32, dt=1e-3, dim=3)],
        elastica_p3=[dict(N=16, dt=5e-5), dict(N=32, dt=2.5e-5), dict(N=64, dt=1.25e-5)],
        # flapjax: about 10 s (P1) and 25-40 s (P3) per case, mostly JAX compilation
        flapjax_p1=[dict(N=4), dict(N=8), dict(N=16), dict(N=32)],
        flapjax_p3=[dict(N=8, dt=1e-3), dict(N=16, dt=1e-3), dict(N=32, dt=1e-3), dict(N=64, dt=1e-3)],
        # P4 (N, dt): lumped inertia, ms rho_inf = 0.6; Exudyn 2D generalised-alpha 0.6; Exudyn's
        # N = 64, dt = 2.5e-4 run checks the reference independently; each dt divides the
        # 0.01 s output interval, or nearly
        jf_p4=[(2, 3e-3), (2, 2e-3), (2, 1e-3), (3, 2e-3), (3, 1.25e-3), (3, 1e-3), (3, 5e-4), (4, 2e-3),
               (4, 1e-3), (4, 5e-4), (4, 4e-4), (8, 1e-3), (8, 5e-4)],
        p4_revolutions=100,
        exudyn_p4=[dict(N=4, dt=2e-3), dict(N=4, dt=1e-3), dict(N=8, dt=1e-3), dict(N=16, dt=1e-3), dict(N=32, dt=1e-3),
                   dict(N=16, dt=5e-4), dict(N=32, dt=5e-4), dict(N=64, dt=2.5e-4)],
    )


# --------------------------------------------------------------------------------------
# P3 reference and error measure (the same as bench_dynamics.py)
# --------------------------------------------------------------------------------------
def load_reference():
    path = os.path.join(HERE, "results", "p3_reference.npz")
    z = np.load(path, allow_pickle=False)
    meta = json.loads(str(z["meta"]))
    meta.pop("key", None)
    return z["t"], z["uy"], meta, os.path.relpath(path, ROOT)


def p3_error(t, uy, t_ref, uy_ref):
    """max_k |u_y(t_k) - u_ref(t_k)| / max |u_ref|; u_y interpolated at t_k (None if it does not cover them)."""
    t, uy = np.asarray(t, float), np.asarray(uy, float)
    if len(t) < 2 or t[-1] < t_ref[-1] - 1e-9 or not np.all(np.isfinite(uy)):
        return None
    return float(np.max(np.abs(np.interp(t_ref, t, uy) - uy_ref)) / np.max(np.abs(uy_ref)))


# --------------------------------------------------------------------------------------
# jfvbeam rows (in this process)
# --------------------------------------------------------------------------------------
def jf_p1(Ns):
    c = bs.P1
    rows = []
    for n in Ns:
        model, params, ids = bs.cantilever(n, c["L"], c["EA"], c["GA"], c["GJ"], c["EI"], force=(0.0, c["P"], 0.0))
        t = time.perf_counter()
        sol = jf.solve_static(model, params)
        first = time.perf_counter() - t
        cpu0 = time.process_time()
        run, nrep, _ = bs.median_time(lambda: jf.solve_static(model, bs.fresh(params)).position, 5)
        cpu = (time.process_time() - cpu0) / nrep
        u = float(sol.node_displacement(ids[-1])[1])
        rows.append(dict(problem="P1", code="jfvbeam", variant="nonlinear solve_static", N=n, tip_uy=u,
                         error=(u - P1_EXACT) / P1_EXACT, compile_s=first - run, run_s=run, cpu_s=cpu, repeats=nrep,
                         iterations=int(sol.iterations)))
        print(f"  jfvbeam P1 N={n}: rel. error {rows[-1]['error']:.2e}, run {run * 1e3:.2f} ms, compile "
              f"{first - run:.1f} s", flush=True)
    return rows


def jf_p3(cases, t_ref, uy_ref):
    c = bd.P3
    rows = []
    for inertia, N, kind, dt in cases:
        model, params, ids = bd.p3_model(N, inertia)
        se = int(round(c["out_dt"] / dt))
        try:
            res, comp = bd.timed_runs(model, params, c["t_end"], dt, kind, [0.6], se)
        except Exception as e:  # a failure is a result too
            rows.append(dict(problem="P3", code="jfvbeam", N=N, dt=dt, inertia=inertia, integrator=kind, error=None,
                             failed=repr(e)))
            print(f"  jfvbeam P3 {inertia} N={N} {kind} dt={dt:g}: FAILED {e!r}", flush=True)
            continue
        r = res[0.6]
        sim = r["sim"]
        uy = sim.position[:, -1, 1] - sim.position[0, -1, 1]
        ok = sim.status == jf.Status.SUCCESS
        err = p3_error(sim.time, uy, t_ref, uy_ref) if ok else None
        rows.append(dict(problem="P3", code="jfvbeam", variant=f"{inertia} inertia, {kind} rho_inf=0.6", N=N, dt=dt,
                         inertia=inertia, integrator=kind, rho_inf=0.6, error=err, compile_s=comp, run_s=r["run_s"],
                         cpu_s=r["cpu_s"], cpu_per_sim_s=r["cpu_s"] / c["t_end"], repeats=r["repeats"],
                         its_per_step=r["its_per_step"], steps=r["steps"], status=r["status"]))
        print(f"  jfvbeam P3 {inertia:10s} N={N:2d} {kind:6s} dt={dt:<7g} error {bd.fmt(err, '.2e')}, run "
              f"{r['run_s']:.3f} s (CPU {r['cpu_s']:.3f}), compile {bd.fmt(comp, '.1f')} s", flush=True)
    return rows


P4 = dict(omega=20.0, t_spin=2.0, out_dt=0.01)
P4_LINEAR = bd.P3["m"] * P4["omega"] ** 2 * bd.P3["L"] ** 3 / (3 * bd.P3["EA"])  # 1.333e-3 m
_k = P4["omega"] * np.sqrt(bd.P3["m"] / bd.P3["EA"])
P4_BAR = float(np.tan(_k * bd.P3["L"]) / _k - bd.P3["L"])  # uniform bar spinning about one end (axial only)
# the P4 reference (lumped inertia, ms rho_inf = 0.6) and its checks: a mesh of half the
# elements and a step twice as long
P4_REFERENCE = dict(N=16, dt=2.5e-4)
P4_CHECKS = [dict(N=8, dt=2.5e-4), dict(N=16, dt=5e-4)]


def p4_t_end(n_rev):
    return P4["t_spin"] + n_rev * 2 * np.pi / P4["omega"]


def p4_summary(t, ur, ut):
    """After the spin-up (t >= 2 s): mean radial tip elongation, lead-lag mean and half peak-to-peak."""
    t, ur, ut = (np.asarray(a, float) for a in (t, ur, ut))
    k = t >= P4["t_spin"] - 1e-9
    if not np.all(np.isfinite(ur)) or not np.all(np.isfinite(ut)) or k.sum() < 2:
        return dict(stable=False)
    return dict(stable=True, mean_radial_m=float(ur[k].mean()), radial_half_p2p_m=float(np.ptp(ur[k]) / 2),
                mean_radial_vs_linear=float(ur[k].mean() / P4_LINEAR - 1), leadlag_mean_m=float(ut[k].mean()),
                leadlag_half_p2p_m=float(np.ptp(ut[k]) / 2), leadlag_max_abs_m=float(np.max(np.abs(ut[k]))))


def p4_errors(t, ur, ut, ref):
    """P4's error measure: max_k |u_t(t_k) - u_t,ref(t_k)| / max |u_t,ref| over the whole run (the
    hub-frame lead-lag tip history, interpolated at the reference's t_k); with it the same for
    the radial history and the relative error of the mean radial elongation after the spin-up."""
    t, ur, ut = (np.asarray(a, float) for a in (t, ur, ut))
    # a run ends at round(t_end / dt) steps, so up to half a step before the reference: accept
    # an end within one output interval, and compare over the reference outputs it covers
    if len(t) < 2 or t[-1] < ref["t"][-1] - P4["out_dt"] or not (np.all(np.isfinite(ur)) and np.all(np.isfinite(ut))):
        return dict(error=None)
    c = ref["t"] <= t[-1] + 1e-9
    tr, rr, rt = ref["t"][c], ref["ur"][c], ref["ut"][c]
    k = tr >= P4["t_spin"] - 1e-9
    ur_i, ut_i = np.interp(tr, t, ur), np.interp(tr, t, ut)
    return dict(error=float(np.max(np.abs(ut_i - rt)) / np.max(np.abs(rt))),
                radial_error=float(np.max(np.abs(ur_i - rr)) / np.max(np.abs(rr))),
                mean_radial_error=float(abs(ur_i[k].mean() - rr[k].mean()) / abs(rr[k].mean())))


def p4_model(N):
    """P4: P3's beam on a hub spun up about z by a velocity-driven revolute hinge, lumped inertia."""
    import jfvbeam.timefunctions as tf

    c = bd.P3
    b = jf.ModelBuilder()
    b.add_node("hub", (0.0, 0.0, 0.0))
    ids = b.add_beam_line("blade", (0.0, 0.0, 0.0), (c["L"], 0.0, 0.0), N, bd._section(c), first_node="hub")
    b.add_revolute_hinge("drive", "hub", None, axis=(0.0, 0.0, 1.0),
                         drive=tf.cosine(0.0, P4["t_spin"], 0.0, P4["omega"]), drive_type="velocity")
    model, params = b.build(beam_inertia="lumped")
    return model, params, ids


def p4_hub_frame_tip(model, ids, sim):
    """Tip displacement in the hub frame (radial, lead-lag, out of plane), m, at the saved times."""
    ih = model.node("hub")
    x, _ = sim.node(ids[-1])
    return np.einsum("tji,tj->ti", sim.rotation[:, ih], x - sim.position[:, ih]) - np.array([bd.P3["L"], 0.0, 0.0])


def p4_steps(n_rev, dt):
    steps = int(round(p4_t_end(n_rev) / dt))
    return steps, steps * dt


def p4_reference(n_rev, cache_path=None):
    """Hub-frame tip history of the fine jfvbeam run (P4_REFERENCE) and its distance to the checks
    (P4_CHECKS), read from ``cache_path`` when it holds the same definition."""
    key = dict(reference=P4_REFERENCE, checks=P4_CHECKS, revolutions=n_rev, problem=P4, beam=bd.P3)
    key = json.loads(json.dumps(key))
    if cache_path and os.path.exists(cache_path):
        z = np.load(cache_path, allow_pickle=False)
        meta = json.loads(str(z["meta"]))
        if meta.get("key") == key:
            print(f"  P4 reference read from {os.path.relpath(cache_path, ROOT)} ({meta['label']})", flush=True)
            return dict(t=z["t"], ur=z["ur"], ut=z["ut"]), dict(meta, file=os.path.relpath(cache_path, ROOT))

    def run(cfg):
        model, params, ids = p4_model(cfg["N"])
        steps, t_end = p4_steps(n_rev, cfg["dt"])
        w = time.perf_counter()
        sim = jf.simulate(model, params, t_end, cfg["dt"], integrator="ms", rho_inf=0.6,
                          save_every=int(round(P4["out_dt"] / cfg["dt"])))
        u = p4_hub_frame_tip(model, ids, sim)
        print(f"  P4 reference run N={cfg['N']} dt={cfg['dt']:g}: {time.perf_counter() - w:.1f} s (incl. compile)",
              flush=True)
        return dict(t=np.asarray(sim.time), ur=u[:, 0], ut=u[:, 1])

    ref = run(P4_REFERENCE)
    meta = dict(key=key, label=f"jfvbeam N={P4_REFERENCE['N']}, dt={P4_REFERENCE['dt']:g}, ms rho_inf=0.6, lumped "
                               f"inertia, {n_rev:g} revolutions", checks=[])
    for chk in P4_CHECKS:
        meta["checks"].append(dict(chk, **p4_errors(**run(chk), ref=ref)))
    # the mesh check bounds the spatial error; the step check / 3 the time error (second order)
    meta["error_estimate"] = float(np.hypot(*[c["error"] / (3.0 if c["dt"] > P4_REFERENCE["dt"] else 1.0)
                                              for c in meta["checks"]]))
    if cache_path:
        np.savez(cache_path, t=ref["t"], ur=ref["ur"], ut=ref["ut"], meta=json.dumps(meta))
        meta["file"] = os.path.relpath(cache_path, ROOT)
    return ref, meta


def jf_p4(cases, n_rev, ref):
    rows = []
    for N, dt in cases:
        model, params, ids = p4_model(N)
        steps, t_end = p4_steps(n_rev, dt)
        try:
            res, comp = bd.timed_runs(model, params, t_end, dt, "ms", [0.6], int(round(P4["out_dt"] / dt)))
        except Exception as e:
            rows.append(dict(problem="P4", code="jfvbeam", N=N, dt=dt, failed=repr(e), stable=False, error=None))
            print(f"  jfvbeam P4 N={N} dt={dt:g}: FAILED {e!r}", flush=True)
            continue
        r = res[0.6]
        sim = r["sim"]
        u = p4_hub_frame_tip(model, ids, sim)
        ok = sim.status == jf.Status.SUCCESS
        summ = p4_summary(sim.time, u[:, 0], u[:, 1]) if ok else dict(stable=False, failed_at_s=float(sim.time[-1]))
        errs = p4_errors(sim.time, u[:, 0], u[:, 1], ref) if ok else dict(error=None)
        rows.append(dict(problem="P4", code="jfvbeam", variant="lumped inertia, ms rho_inf=0.6", N=N, dt=dt,
                         inertia="lumped", integrator="ms", rho_inf=0.6,
                         revolutions=n_rev, t_end=t_end, steps=r["steps"], compile_s=comp, run_s=r["run_s"],
                         cpu_s=r["cpu_s"], ms_per_step=1e3 * r["run_s"] / r["steps"],
                         cpu_ms_per_step=1e3 * r["cpu_s"] / r["steps"], its_per_step=r["its_per_step"],
                         jacobians_per_step=float(sim.jacobians) / max(int(sim.steps), 1),
                         status=r["status"], **summ, **errs))
        print(f"  jfvbeam P4 N={N:2d} dt={dt:<7g}: error {bd.fmt(errs.get('error'), '.2e')}, run {r['run_s']:.3f} s "
              f"({rows[-1]['ms_per_step']:.3f} ms/step), compile {bd.fmt(comp, '.1f')} s, mean radial "
              f"{bd.fmt(summ.get('mean_radial_m'), '.4e')} m, lead-lag +-{bd.fmt(summ.get('leadlag_half_p2p_m'), '.3e')} m",
              flush=True)
    return rows


# --------------------------------------------------------------------------------------
# peer rows (subprocesses of the peer python)
# --------------------------------------------------------------------------------------
def peer_env():
    env = dict(os.environ)
    for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        env[k] = "1"
    env.pop("PYTHONPATH", None)
    return env


def run_peer(python, script, case, timeout=900):
    cmd = [python, os.path.join(PEERS_DIR, script), json.dumps(case)]
    t = time.perf_counter()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=peer_env(), cwd=ROOT)
    except subprocess.TimeoutExpired:
        return dict(case=case, failed=f"timeout after {timeout} s")
    wall = time.perf_counter() - t
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")]
    if p.returncode != 0 or not lines:
        tail = (p.stderr or p.stdout).strip().splitlines()[-3:]
        return dict(case=case, failed=f"exit {p.returncode}: " + " | ".join(tail), process_wall_s=wall)
    out = json.loads(lines[-1][len("RESULT "):])
    out["process_wall_s"] = wall  # interpreter start + imports + setup + solve
    return out


def peer_rows(python, cfg, t_ref, uy_ref, p4_ref=None, flapjax_python=None):
    rows = []
    for prob, script, cases, py in (("P1", "exudyn_problems.py", cfg["exudyn_p1"], python),
                                    ("P1", "flapjax_problems.py", cfg.get("flapjax_p1", []), flapjax_python),
                                    ("P3", "exudyn_problems.py", cfg["exudyn_p3"], python),
                                    ("P3", "elastica_problems.py", cfg["elastica_p3"], python),
                                    ("P3", "flapjax_problems.py", cfg.get("flapjax_p3", []), flapjax_python),
                                    ("P4", "exudyn_problems.py", cfg.get("exudyn_p4", []), python)):
        for case in cases if py else []:
            case = dict(case, problem=prob)
            if prob == "P4":
                case["revolutions"] = cfg["p4_revolutions"]
            r = run_peer(py, script, case)
            code = r.get("code") or ("Exudyn" if "exudyn" in script else "flapjax" if "flapjax" in script else "PyElastica")
            row = dict(problem=prob, code=code, N=case.get("N"), dt=case.get("dt"), case=case)
            if r.get("failed") or not r.get("ok", False):
                if prob == "P4":
                    row["stable"] = False
                row.update(error=None, failed=r.get("failed") or "solver reported failure",
                           **{k: r.get(k) for k in ("run_s", "cpu_s", "setup_s", "t_last")})
                print(f"  {code} {prob} {case}: FAILED {row['failed']}", flush=True)
                rows.append(row)
                continue
            if prob == "P1":
                row.update(tip_uy=r["tip_uy"], error=(r["tip_uy"] - P1_EXACT) / P1_EXACT)
            elif prob == "P4":
                row.update(p4_summary(r["t"], r["ur"], r["ut"]), revolutions=case["revolutions"],
                           **(p4_errors(r["t"], r["ur"], r["ut"], p4_ref) if p4_ref else dict(error=None)),
                           t_end=r.get("t_end"), steps=r["steps"], ms_per_step=1e3 * r["run_s"] / r["steps"],
                           cpu_ms_per_step=1e3 * r["cpu_s"] / r["steps"])
            else:
                row.update(error=p3_error(r["t"], r["uy"], t_ref, uy_ref), cpu_per_sim_s=r["cpu_s"] / case.get("t_end", 1.0),
                           steps=r.get("steps"))
            row.update(variant=r.get("element"), integrator=r.get("integrator"), version=r.get("version"),
                       run_s=r["run_s"], cpu_s=r["cpu_s"], setup_s=r.get("setup_s"),
                       compile_s=r.get("first_step_s", r.get("compile_s")), repeats=r.get("repeats", 1), solver=r.get("solver"),
                       newton=r.get("newton"), process_wall_s=r.get("process_wall_s"))
            rows.append(row)
            if prob == "P4":
                print(f"  {code:10s} P4 N={case['N']:3d} dt={case['dt']:<7g}: error {bd.fmt(row.get('error'), '.2e')}, "
                      f"run {row['run_s']:.3f} s ({row['ms_per_step']:.3f} ms/step), mean radial "
                      f"{bd.fmt(row.get('mean_radial_m'), '.4e')} m, lead-lag +-{bd.fmt(row.get('leadlag_half_p2p_m'), '.3e')} m",
                      flush=True)
                continue
            print(f"  {code:10s} {prob} N={case.get('N'):3d} dt={case.get('dt', '-')!s:<8} error {bd.fmt(row['error'], '.2e')}, "
                  f"run {row['run_s']:.4f} s (CPU {row['cpu_s']:.4f}), setup {bd.fmt(row['setup_s'], '.3f')} s"
                  + (f", {'compile' if code == 'flapjax' else 'first step (numba)'} {row['compile_s']:.1f} s"
                     if row.get("compile_s") is not None else ""),
                  flush=True)
    return rows


# --------------------------------------------------------------------------------------
# comparison at equal error, tables, plot
# --------------------------------------------------------------------------------------
def _robust(r, rows):
    """True if every jfvbeam run of the same configuration at a SMALLER dt also has an error <= r's
    (excludes points where the time error happens to cancel part of the spatial error)."""
    same = [q for q in rows if q["code"] == "jfvbeam" and q.get("inertia") == r.get("inertia") and q["N"] == r["N"]
            and q.get("integrator") == r.get("integrator") and q["dt"] < r["dt"]]
    return all(q.get("error") is not None and q["error"] <= r["error"] * 1.0001 for q in same)


def _checked(r, rows):
    """True if the grid has a run of r's configuration at a smaller dt (else 'robust' is vacuous)."""
    return any(q["code"] == "jfvbeam" and q.get("inertia") == r.get("inertia") and q["N"] == r["N"]
               and q.get("integrator") == r.get("integrator") and q["dt"] < r["dt"] for q in rows)


def comparison(rows, problem="P3"):
    """For every peer row of ``problem`` (P3 or P4): the cheapest jfvbeam run (run time, compile
    apart) with an error at most the peer's.  Every run of a problem simulates the same time."""
    jfr = [r for r in rows if r["problem"] == problem and r["code"] == "jfvbeam" and r.get("error") is not None]
    out = []
    for p in rows:
        if p["problem"] != problem or p["code"] == "jfvbeam" or p.get("error") is None:
            continue
        cand = [r for r in jfr if r["error"] <= p["error"]]
        rob = [r for r in cand if _robust(r, jfr)]
        best = min(cand, key=lambda r: r["run_s"]) if cand else None
        rb = min(rob, key=lambda r: r["run_s"]) if rob else None
        keys = ("variant", "N", "dt", "error", "run_s", "cpu_s", "compile_s")
        out.append(dict(problem=problem, peer=p["code"], peer_N=p["N"], peer_dt=p["dt"], peer_error=p["error"], peer_run_s=p["run_s"],
                        peer_cpu_s=p["cpu_s"],
                        jfvbeam=None if best is None else {k: best[k] for k in keys},
                        jfvbeam_robust=None if rb is None else dict({k: rb[k] for k in keys},
                                                                    checked_at_smaller_dt=_checked(rb, jfr)),
                        ratio_run=None if best is None else best["run_s"] / p["run_s"],
                        ratio_run_robust=None if rb is None else rb["run_s"] / p["run_s"]))
    return out


def at_goal(rows, err=GOAL_ERROR):
    """Cheapest run time per code with error <= err (P3), jfvbeam also robust-only."""
    out = {}
    for r in rows:
        if r["problem"] != "P3" or r.get("error") is None or r["error"] > err:
            continue
        key = r["code"]
        if key not in out or r["run_s"] < out[key]["run_s"]:
            out[key] = {k: r.get(k) for k in ("variant", "N", "dt", "error", "run_s", "cpu_s", "compile_s")}
    jfr = [r for r in rows if r["problem"] == "P3" and r["code"] == "jfvbeam" and r.get("error") is not None]
    rob = [r for r in jfr if r["error"] <= err and _robust(r, jfr)]
    if rob:
        b = min(rob, key=lambda r: r["run_s"])
        out["jfvbeam (robust)"] = {k: b.get(k) for k in ("variant", "N", "dt", "error", "run_s", "cpu_s", "compile_s")}
    return out


def print_tables(res):
    fmt = bd.fmt
    for prob in ("P1", "P3"):
        rows = [r for r in res["rows"] if r["problem"] == prob]
        if not rows:
            continue
        title = ("P1 static cantilever: relative tip-deflection error vs the exact 3.343333e-5 m" if prob == "P1" else
                 "P3 dynamic cantilever, 1 s: error max_k |u_y - u_ref| / max|u_ref| (u_ref: p3_reference.npz)")
        hdr = ["code", "variant", "N", "dt", "error", "run s", "compile s", "setup s", "CPU s" if prob == "P1" else "CPU s/sim s"]
        tab = []
        for r in rows:
            tab.append([r["code"], (r.get("variant") or "")[:44], r["N"], fmt(r.get("dt")),
                        "FAILED" if r.get("error") is None else f"{r['error']:.2e}", fmt(r.get("run_s"), ".4g"),
                        fmt(r.get("compile_s"), ".2g"), fmt(r.get("setup_s"), ".2g"),
                        fmt(r.get("cpu_s") if prob == "P1" else r.get("cpu_per_sim_s"), ".4g")])
        bd.table(title, hdr, tab)
    p4 = [r for r in res["rows"] if r["problem"] == "P4"]
    if p4:
        ref = res.get("p4_reference") or {}
        bd.table(f"P4 spinning blade (hub 0 -> 20 rad/s cosine over 2 s, then {p4[0].get('revolutions')} revolutions; "
                 f"error: max_k |u_t - u_t,ref| / max |u_t,ref| of the hub-frame lead-lag tip history, u_ref: "
                 f"{ref.get('label', '-')}, estimated own error {fmt(ref.get('error_estimate'), '.1e')}; means after "
                 f"the spin-up; linear theory {P4_LINEAR:.4e} m, spinning bar {P4_BAR:.4e} m)",
                 ["code", "N", "dt", "error", "radial err", "mean radial m", "(rel. err)", "lead-lag +- m", "run s",
                  "ms/step", "its/step", "compile s"],
                 [[r["code"], r["N"], fmt(r.get("dt")), fmt(r.get("error"), ".2e"), fmt(r.get("radial_error"), ".1e"),
                   fmt(r.get("mean_radial_m"), ".5e"), fmt(r.get("mean_radial_error"), ".1e"),
                   fmt(r.get("leadlag_half_p2p_m"), ".4e"), fmt(r.get("run_s"), ".3g"), fmt(r.get("ms_per_step"), ".3f"),
                   fmt(r.get("its_per_step"), ".2f"), fmt(r.get("compile_s"), ".2g")] for r in p4])
    for prob in ("P3", "P4"):
        comp = [c for c in res.get("comparison", []) if c.get("problem", "P3") == prob]
        if not comp:
            continue
        bd.table(f"{prob} at equal error: cheapest jfvbeam run (run time, compile apart) with error <= the peer's; robust: "
                 "its configuration is no worse at every smaller dt of this grid ('unchecked': the grid has no smaller dt)",
                 ["peer", "N", "dt", "peer error", "peer run s", "jfvbeam run s", "(config, error)", "ratio",
                  "robust run s", "(config, error)", "ratio"],
                 [[c["peer"], c["peer_N"], fmt(c["peer_dt"]), f"{c['peer_error']:.2e}", fmt(c["peer_run_s"], ".3g"),
                   fmt((c["jfvbeam"] or {}).get("run_s"), ".3g"),
                   "-" if not c["jfvbeam"] else f"{c['jfvbeam']['variant'].split(',')[0]} N={c['jfvbeam']['N']} "
                   f"dt={c['jfvbeam']['dt']:g}, {c['jfvbeam']['error']:.1e}", fmt(c["ratio_run"], ".2f"),
                   fmt((c["jfvbeam_robust"] or {}).get("run_s"), ".3g"),
                   "-" if not c["jfvbeam_robust"] else f"{c['jfvbeam_robust']['variant'].split(',')[0]} "
                   f"N={c['jfvbeam_robust']['N']} dt={c['jfvbeam_robust']['dt']:g}, {c['jfvbeam_robust']['error']:.1e}"
                   + ("" if c["jfvbeam_robust"].get("checked_at_smaller_dt") else " (unchecked)"),
                   fmt(c["ratio_run_robust"], ".2f")] for c in comp])
    g = res.get("at_goal_error")
    if g:
        bd.table(f"P3: cheapest run per code with error <= {GOAL_ERROR:g}", ["code", "config", "error", "run s", "CPU s"],
                 [[k, f"{v.get('variant') or ''} N={v['N']} dt={v['dt']:g}"[:70], f"{v['error']:.2e}", fmt(v["run_s"], ".3g"),
                   fmt(v["cpu_s"], ".3g")] for k, v in g.items()])


def _pyplot():
    """matplotlib's pyplot on the Agg backend, or None where matplotlib is missing."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    return plt


def plot(res, path):
    plt = _pyplot()
    if plt is None:
        return None
    rows = [r for r in res["rows"] if r["problem"] == "P3" and r.get("error") is not None]
    if not rows:
        return None
    fig, ax = plt.subplots(figsize=(8, 5.5))
    styles = {"jfvbeam": ("C0", "o"), "Exudyn 2D": ("C3", "s"), "Exudyn 3D": ("C1", "D"), "PyElastica": ("C2", "^"),
              "flapjax": ("C4", "v")}
    for code in dict.fromkeys(r["code"] for r in rows):
        rr = sorted([r for r in rows if r["code"] == code], key=lambda r: r["run_s"])
        col, mk = styles.get(code, ("k", "x"))
        if code == "jfvbeam":  # points per configuration, a line through the Pareto front
            front, best = [], np.inf
            for r in rr:
                if r["error"] < best:
                    front.append(r)
                    best = r["error"]
            ax.loglog([r["run_s"] for r in front], [r["error"] for r in front], "-", color=col, lw=1.5,
                      label="jfvbeam (3-node FV, 6 dof/node; Pareto front)")
            ax.loglog([r["run_s"] for r in rr], [r["error"] for r in rr], mk, color=col, ms=6)
            for r in rr:
                ax.annotate(f"{r['inertia'][:4]} N={r['N']} {r['integrator']} dt={r['dt']:g}", (r["run_s"], r["error"]),
                            fontsize=6, xytext=(4, 2), textcoords="offset points", color=col)
        else:
            label = code + {"Exudyn 2D": " (GeomExact2D, generalised-alpha 0.6)",
                            "Exudyn 3D": " (GeomExact 3D, generalised-alpha 0.6)",
                            "PyElastica": " (CosseratRod, PositionVerlet)",
                            "flapjax": " (SE(3) beam, generalised-alpha 0.6)"}.get(code, "")
            if code == "PyElastica":  # dt goes with N (stability limit): one line
                groups = [sorted(rr, key=lambda r: r["N"])]
            else:  # one line per dt, N increasing
                groups = [sorted([r for r in rr if r["dt"] == dt], key=lambda r: r["N"])
                          for dt in sorted({r["dt"] for r in rr}, reverse=True)]
            for j, g in enumerate(groups):
                ax.loglog([r["run_s"] for r in g], [r["error"] for r in g], mk + ("-" if j == 0 else "--"), color=col,
                          lw=1, ms=6, label=label if j == 0 else None)
            for r in rr:
                ax.annotate(f"N={r['N']} dt={r['dt']:g}", (r["run_s"], r["error"]), fontsize=6, xytext=(4, -8),
                            textcoords="offset points", color=col)
    ax.axhline(GOAL_ERROR, color="0.5", ls=":", lw=1)
    est = res["reference"].get("error_estimate")
    if est:
        ax.axhspan(1e-6, 2 * est, color="0.9", zorder=0)
    ax.set(xlabel="run time [s] for 1 s simulated (wall, compile / setup apart)",
           ylabel="error: max_k |u_y - u_ref| / max |u_ref|",
           title=f"P3 work-precision, all codes in one run ({res['meta']['date']}, load {res['meta']['load_note']})\n"
                 "grey band: below 2x the reference's own error estimate")
    ax.set_ylim(bottom=min(1e-4, min(r["error"] for r in rows) / 2))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_p4(res, path):
    """P4 work-precision: run time against the lead-lag history error, one line per code and N."""
    plt = _pyplot()
    if plt is None:
        return None
    rows = [r for r in res["rows"] if r["problem"] == "P4" and r.get("error") is not None]
    if not rows:
        return None
    fig, ax = plt.subplots(figsize=(8, 5.5))
    styles = {"jfvbeam": ("C0", "o"), "Exudyn 2D": ("C3", "s")}
    for code in dict.fromkeys(r["code"] for r in rows):
        col, mk = styles.get(code, ("k", "x"))
        for j, N in enumerate(sorted({r["N"] for r in rows if r["code"] == code})):
            g = sorted([r for r in rows if r["code"] == code and r["N"] == N], key=lambda r: r["run_s"])
            ax.loglog([r["run_s"] for r in g], [r["error"] for r in g], mk + "-", color=col, lw=1, ms=6,
                      alpha=0.5 + 0.5 / (j + 1), label=f"{code} N={N}")
            for r in g:
                ax.annotate(f"dt={r['dt']:g}", (r["run_s"], r["error"]), fontsize=6, xytext=(4, 2),
                            textcoords="offset points", color=col)
    est = (res.get("p4_reference") or {}).get("error_estimate")
    if est:
        ax.axhspan(min(r["error"] for r in rows) / 2, 2 * est, color="0.9", zorder=0)
    ax.set(xlabel=f"run time [s] for the spin-up and {rows[0].get('revolutions')} revolutions (compile apart)",
           ylabel="error: max_k |u_t - u_t,ref| / max |u_t,ref| (lead-lag)",
           title=f"P4 spinning blade work-precision, in one run ({res['meta']['date']})\n"
                 "grey band: below 2x the reference's own error estimate")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="lower left", ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def peer_versions(python, packages=("exudyn", "pyelastica", "numpy", "numba")):
    try:
        p = subprocess.run([python, "-c", "import importlib.metadata as m, sys, json; print(json.dumps({k: m.version(k) "
                            f"for k in {tuple(packages)!r}}} | {{'python': sys.version.split()[0]}}))"],
                           capture_output=True, text=True, timeout=60, env=peer_env())
        return json.loads(p.stdout.strip().splitlines()[-1])
    except Exception as e:
        return {"error": repr(e)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="reduced sizes (about 2 min)")
    ap.add_argument("--peer-python", default=DEFAULT_PEER_PYTHON, help="python of the peer virtual env")
    ap.add_argument("--flapjax-python", default=DEFAULT_FLAPJAX_PYTHON,
                    help="python of the flapjax virtual env (Python >= 3.12)")
    ap.add_argument("--parts", default="p1,p3,p4", help="comma-separated subset of p1,p3,p4")
    ap.add_argument("--out", default=os.path.join(HERE, "results"), help="output folder")
    ap.add_argument("--replot", action="store_true", help="redraw the PNG (and reprint the tables) from the stored JSON")
    args = ap.parse_args(argv)
    if args.replot:
        tag = "_quick" if args.quick else ""
        path = os.path.join(args.out, f"bench_peers{tag}.json")
        with open(path) as fh:
            res = json.load(fh)
        res["comparison"] = comparison(res["rows"]) + comparison(res["rows"], "P4")  # from the stored rows
        res["at_goal_error"] = at_goal(res["rows"])
        with open(path, "w") as fh:
            json.dump(res, fh, indent=1, default=float)
        print_tables(res)
        print("wrote", plot(res, os.path.join(args.out, f"bench_peers_p3{tag}.png")),
              plot_p4(res, os.path.join(args.out, f"bench_peers_p4{tag}.png")))
        return
    parts = set(args.parts.split(","))
    cfg = configs(args.quick)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()
    have_peers = os.path.isfile(args.peer_python) and os.access(args.peer_python, os.X_OK)
    if not have_peers:
        print(f"\n*** peer python {args.peer_python!r} not found: no Exudyn / PyElastica rows. Create it with\n"
              f"***   python3 -m venv /work/peers_venv && /work/peers_venv/bin/pip install -r "
              f"benchmarks/peers/requirements.txt\n", flush=True)
    have_flapjax = os.path.isfile(args.flapjax_python) and os.access(args.flapjax_python, os.X_OK)
    if not have_flapjax:
        print(f"\n*** flapjax python {args.flapjax_python!r} not found: no flapjax rows. Create it with\n"
              f"***   /root/.pyenv/versions/3.12.1/bin/python -m venv /work/flapjax_venv && /work/flapjax_venv/bin/pip "
              f"install -r benchmarks/peers/requirements-flapjax.txt\n", flush=True)
    t_ref, uy_ref, ref_meta, ref_path = load_reference()
    la = bd.load_avg()
    res = {"meta": {
        "command": "python benchmarks/bench_peers.py" + (" --quick" if args.quick else "")
                   + ("" if args.peer_python == DEFAULT_PEER_PYTHON else f" --peer-python {args.peer_python}")
                   + ("" if args.flapjax_python == DEFAULT_FLAPJAX_PYTHON else f" --flapjax-python {args.flapjax_python}"),
        "date": time.strftime("%Y-%m-%d %H:%M:%S"), "git": bd.git_info(), "python": sys.version.split()[0],
        "jax": jax.__version__, "numpy": np.__version__, "jfvbeam": getattr(jf, "__version__", "?"),
        "platform": platform.platform(), "cpu_count": os.cpu_count(), "cpu_affinity": sorted(os.sched_getaffinity(0)),
        "load_avg_start": la,
        "env": {k: os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "XLA_FLAGS", "JFVBEAM_NO_CACHE")},
        "peer_python": args.peer_python if have_peers else None,
        "peer_versions": peer_versions(args.peer_python) if have_peers else None,
        "flapjax_python": args.flapjax_python if have_flapjax else None,
        "flapjax_versions": peer_versions(args.flapjax_python, ("flapjax", "jax", "jaxlib", "numpy", "equinox"))
                            if have_flapjax else None,
        "config": json.loads(json.dumps(cfg)),
        "timing": "jfvbeam: run = median wall of repeated public calls, compile = first call - run; Exudyn: run = wall "
                  "of SolveStatic/SolveDynamic (median of `repeats` freshly built models), setup = build + Assemble; "
                  "PyElastica: run = steps 2..n scaled to n steps, compile = first step (numba), setup = rod + finalize; "
                  "flapjax: solve wrapped in jax.jit, compile = first call - run, run = median of later calls, "
                  "setup = BeamStructure + set_design_variables; "
                  "CPU = process CPU time of the same part"},
        "reference": dict(ref_meta, file=ref_path), "rows": []}
    p4_ref = None
    if "p4" in parts:
        print("\nP4 reference", flush=True)
        p4_ref, res["p4_reference"] = p4_reference(
            cfg["p4_revolutions"], os.path.join(args.out, f"p4_reference{'_quick' if args.quick else ''}.npz"))
    print(f"jfvbeam vs peers ({'quick' if args.quick else 'full'}); P3 reference {ref_path} ({ref_meta['label']}); "
          f"load {la}", flush=True)
    if have_peers or have_flapjax:
        print("\npeers (subprocesses)", flush=True)
        sub = dict(cfg)
        if "p1" not in parts:
            sub["exudyn_p1"], sub["flapjax_p1"] = [], []
        if "p3" not in parts:
            sub["exudyn_p3"], sub["elastica_p3"], sub["flapjax_p3"] = [], [], []
        if "p4" not in parts:
            sub["exudyn_p4"] = []
        res["rows"] += peer_rows(args.peer_python if have_peers else None, sub, t_ref, uy_ref, p4_ref,
                                 flapjax_python=args.flapjax_python if have_flapjax else None)
    print("\njfvbeam (in process)", flush=True)
    if "p1" in parts:
        res["rows"] += jf_p1(cfg["jf_p1"])
    if "p3" in parts:
        res["rows"] += jf_p3(cfg["jf_p3"], t_ref, uy_ref)
    if "p4" in parts:
        res["rows"] += jf_p4(cfg["jf_p4"], cfg["p4_revolutions"], p4_ref)
    res["comparison"] = comparison(res["rows"]) + comparison(res["rows"], "P4")
    res["at_goal_error"] = at_goal(res["rows"])
    res["meta"]["total_wall_s"] = time.perf_counter() - t0
    res["meta"]["load_avg_end"] = bd.load_avg()
    l1 = [x[0] for x in (la, res["meta"]["load_avg_end"]) if x]
    res["meta"]["load_note"] = "-".join(f"{x:.1f}" for x in l1) if l1 else "?"
    print_tables(res)
    tag = "_quick" if args.quick else ""
    png = plot(res, os.path.join(args.out, f"bench_peers_p3{tag}.png"))
    png4 = plot_p4(res, os.path.join(args.out, f"bench_peers_p4{tag}.png"))
    res["meta"]["plot"] = os.path.relpath(png, ROOT) if png else None
    res["meta"]["plot_p4"] = os.path.relpath(png4, ROOT) if png4 else None
    path = os.path.join(args.out, f"bench_peers{tag}.json")
    with open(path, "w") as fh:
        json.dump(res, fh, indent=1, default=float)
    print(f"\nwrote {os.path.relpath(path, ROOT)}" + (f" and {os.path.relpath(png, ROOT)}" if png else "")
          + f"; total {res['meta']['total_wall_s']:.1f} s")


if __name__ == "__main__":
    main()
