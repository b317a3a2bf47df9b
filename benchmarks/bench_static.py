"""Static benchmarks of the jfvbeam beam core: P1 cantilever, P2 roll-up, element kernel cost.

Run from the repository root::

    python benchmarks/bench_static.py            # full run (a few minutes on 2 busy cores)
    python benchmarks/bench_static.py --quick    # reduced sizes (under 2 minutes)

Writes ``benchmarks/results/bench_static.json`` (``bench_static_quick.json`` with
``--quick``) and log-log PNG plots next to it.  Problem definitions: the shared benchmark
table (P1, P2), see ``benchmarks/README.md``.

Timing conventions
------------------
* *first call*: wall time of the first call on a freshly built model (tracing + XLA
  compilation + one run); *compile* = first call - median run.
* *run*: median wall time of repeated calls with new-but-equal ``Params`` (the compiled
  function is reused), results forced with ``jax.block_until_ready``.  ``api`` is the
  public call (``solve_static`` ... including the conversion of the results to numpy),
  ``core`` the jitted solver alone.
* The process is made single-threaded *before* numpy / jax are imported:
  ``OPENBLAS_NUM_THREADS=1`` (the dense LAPACK solves inside the jitted Newton loop run
  through OpenBLAS; with its default thread pool they were 30-80x slower on the 2-core
  machine) and ``XLA_FLAGS=--xla_cpu_multi_thread_eigen=false``.  The persistent JAX
  compilation cache of jfvbeam is switched off (``JFVBEAM_NO_CACHE=1``) so that compile
  times are real.  Values already set in the environment are respected.
"""

from __future__ import annotations

import os

import _bench_env  # noqa: E402,F401  (single-threaded BLAS / Eigen, cache off; before numpy)

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

import jfvbeam as jf  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))

# --------------------------------------------------------------------------------------
# Reference figures of the peer codes, copied from the shared benchmark table
# (benchmark-problems.md, "What the peers did here").  They were measured EARLIER by others
# on the 2-core development machine (busy, indicative); this script does NOT rerun them.
# --------------------------------------------------------------------------------------
PEER_FIGURES = {
    "source": "shared benchmark-problems.md, section 'What the peers did here' (measured earlier by others, not rerun)",
    "P1": [
        {"code": "Exudyn (geometrically exact beam, 2 nodes)", "figure": "error -1/(4 N^2) of the bending part: "
         "-1.6e-2 at N = 4, -9.7e-4 at N = 16; 2-7 ms; default Newton tolerance failed for N >= 2 "
         "(round-off floor with EA = 1e8)"},
        {"code": "OpenSees (Timoshenko elements)", "figure": "exact"},
        {"code": "flapjax (JAX, SE(3) beam)", "figure": "like Exudyn (-1/(4 N^2)); compile 5-10 s"},
        {"code": "MBDyn (C++ beam3)", "figure": "exact for P1 at any N"},
    ],
    "P2": [
        {"code": "Exudyn", "figure": "exact to round-off for N >= 4 in one load step (0.03-1.6 s)"},
        {"code": "OpenSees (corotational)", "figure": "needs >= 10 load steps; 1.7e-12 at N = 16, 0.06 s"},
        {"code": "flapjax (JAX, SE(3) beam)", "figure": "exact; compile 5-10 s"},
        {"code": "MBDyn (C++ beam3)", "figure": "converges at 4th order on large-deflection statics"},
    ],
}


# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------
def _block(x):
    return jax.block_until_ready(x)


def median_time(fn, repeats, min_total=0.0, max_repeats=200):
    """Median wall time of ``fn()`` over ``repeats`` calls (more while under ``min_total`` s), count, minimum."""
    ts = []
    t_start = time.perf_counter()
    while len(ts) < repeats or (time.perf_counter() - t_start < min_total and len(ts) < max_repeats):
        t = time.perf_counter()
        _block(fn())
        ts.append(time.perf_counter() - t)
    return float(np.median(ts)), len(ts), float(np.min(ts))


def fresh(params):
    """Equal but new ``Params`` arrays (so no call can reuse a previous result)."""
    return jax.tree_util.tree_map(lambda a: jnp.array(np.asarray(a)), params)


def cantilever(n, L, EA, GA, GJ, EI, force=(0.0, 0.0, 0.0), couple=(0.0, 0.0, 0.0)):
    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(EA, GA, GA, GJ, EI, EI)
    ids = b.add_beam_line("beam", (0.0, 0.0, 0.0), (L, 0.0, 0.0), n, sec)
    b.add_clamp(ids[0])
    b.add_force(ids[-1], force=force, couple=couple, load_id="tip")
    model, params = b.build()
    return model, params, ids


def _core_static(model, params, steps):
    """The jitted load-path solver of ``solve_static`` (internal cache; None if not found)."""
    try:
        from jfvbeam.state import initial_state

        fns = [v for k, v in model._cache.items() if isinstance(k, tuple) and k and k[0] == "static"]
        if len(fns) != 1:
            return None
        fn, st = fns[0], initial_state(params)
        args = (params, st, jnp.float64(1.0 / steps), jnp.float64(1e-6))
        _block(fn(*args))
        return lambda: fn(*args)
    except Exception:  # internals changed: report the API time only
        return None


def _core_linear(model, params):
    try:
        fn = model._cache["linear"]
        _block(fn(params))
        return lambda: fn(params)
    except Exception:
        return None


def loglog_rate(n, e):
    n, e = np.asarray(n, float), np.asarray(e, float)
    ok = e > 0
    if ok.sum() < 2:
        return float("nan")
    return float(-np.polyfit(np.log(n[ok]), np.log(e[ok]), 1)[0])


def table(title, header, rows):
    w = [max(len(str(h)), *(len(str(r[i])) for r in rows)) for i, h in enumerate(header)]
    print(f"\n{title}")
    print("  " + "  ".join(str(h).rjust(w[i]) for i, h in enumerate(header)))
    for r in rows:
        print("  " + "  ".join(str(c).rjust(w[i]) for i, c in enumerate(r)))


# --------------------------------------------------------------------------------------
# P1: static cantilever, Timoshenko tip load
# --------------------------------------------------------------------------------------
P1 = dict(L=1.0, EA=1e8, GA=1e7, EI=1e4, GJ=1e4, P=1.0)


def bench_p1(Ns, repeats):
    c = P1
    exact = c["P"] * c["L"] / c["GA"] + c["P"] * c["L"] ** 3 / (3 * c["EI"])
    rows = []
    for n in Ns:
        model, params, ids = cantilever(n, c["L"], c["EA"], c["GA"], c["GJ"], c["EI"], force=(0.0, c["P"], 0.0))
        tip = ids[-1]
        out = {"N": n, "dofs": 6 * (2 * n + 1), "exact": exact}
        for kind in ("linear", "nonlinear"):
            solve = (lambda p: jf.solve_linear_static(model, p)) if kind == "linear" else (lambda p: jf.solve_static(model, p))
            t = time.perf_counter()
            sol = solve(params)
            first = time.perf_counter() - t
            run, nrep, _ = median_time(lambda: solve(fresh(params)).position, repeats)
            core = _core_linear(model, params) if kind == "linear" else _core_static(model, params, 1)
            core_t, _, core_min = median_time(core, repeats) if core is not None else (None, 0, None)
            u = sol.node_displacement(tip)
            err = float(u[1] - exact)
            out[kind] = {
                "tip_deflection": float(u[1]),
                "tip_axial": float(u[0]),
                "error": err,
                "rel_error": err / exact,
                "first_call_s": first,
                "compile_s": first - run,
                "run_api_s": run,
                "run_core_s": core_t,
                "run_core_min_s": core_min,
                "repeats": nrep,
                "iterations": int(sol.iterations),
                "load_steps": int(sol.load_steps),
            }
        out["nonlinear_minus_linear_rel"] = (out["nonlinear"]["tip_deflection"] - out["linear"]["tip_deflection"]) / exact
        rows.append(out)
        print(f"  P1 N={n:3d} done", flush=True)
    return {"definition": dict(c, exact_tip_deflection=exact), "rows": rows}


# --------------------------------------------------------------------------------------
# P2: roll-up of a cantilever into a full circle by a tip couple 2 pi EI / L
# --------------------------------------------------------------------------------------
P2 = dict(L=10.0, EI=100.0, EA=1e6, GA=1e6, GJ=100.0)


def bench_p2(Ns, steps_list, repeats, study_N, study_steps):
    c = P2
    M = 2 * np.pi * c["EI"] / c["L"]
    rows = []
    models = {}
    for n in Ns:
        model, params, ids = cantilever(n, c["L"], c["EA"], c["GA"], c["GJ"], c["EI"], couple=(0.0, 0.0, M))
        models[n] = (model, params, ids)
        first_done = False
        for steps in steps_list:
            solve = lambda p, s=steps: jf.solve_static(model, p, steps=s)  # noqa: E731
            t = time.perf_counter()
            sol = solve(params)
            first = time.perf_counter() - t
            run, nrep, _ = median_time(lambda: solve(fresh(params)).position, repeats)
            core = _core_static(model, params, steps)
            core_t, _, core_min = median_time(core, repeats) if core is not None else (None, 0, None)
            err = float(np.linalg.norm(sol.node_position(ids[-1]) - sol.node_position(ids[0])) / c["L"])
            rows.append({
                "N": n, "steps": steps, "error": err,
                "iterations": int(sol.iterations), "load_steps": int(sol.load_steps),
                "first_call_s": first if not first_done else None,
                "compile_s": (first - run) if not first_done else None,
                "run_api_s": run, "run_core_s": core_t, "run_core_min_s": core_min, "repeats": nrep,
                "run_per_iteration_s": (core_t if core_t is not None else run) / max(int(sol.iterations), 1),
            })
            first_done = True
        print(f"  P2 N={n:3d} done", flush=True)
    rates = {}
    for steps in steps_list:
        r = [x for x in rows if x["steps"] == steps]
        n = [x["N"] for x in r]
        e = [x["error"] for x in r]
        pair = [float(np.log(e[i] / e[i + 1]) / np.log(n[i + 1] / n[i])) for i in range(len(n) - 1)]
        rates[str(steps)] = {"fit_all": loglog_rate(n, e), "pairwise": pair, "N": n}
    # load-step study: does the converged answer depend on the increment size?
    study = []
    if study_N is not None:
        if study_N not in models:
            models[study_N] = cantilever(study_N, c["L"], c["EA"], c["GA"], c["GJ"], c["EI"], couple=(0.0, 0.0, M))
        model, params, ids = models[study_N]
        for steps in study_steps:
            sol = jf.solve_static(model, params, steps=steps)
            err = float(np.linalg.norm(sol.node_position(ids[-1]) - sol.node_position(ids[0])) / c["L"])
            study.append({"N": study_N, "steps": steps, "error": err, "iterations": int(sol.iterations),
                          "load_steps": int(sol.load_steps)})
    return {"definition": dict(c, tip_couple=M), "rows": rows, "rates": rates, "step_study": study}


# --------------------------------------------------------------------------------------
# (c) element residual + 18x18 jacfwd Jacobian per element, no assembly
# --------------------------------------------------------------------------------------
def _beam_data(model, params):
    from jfvbeam import assembly
    from jfvbeam.state import initial_state

    st = initial_state(params)
    if hasattr(assembly, "beam_data"):
        return assembly.beam_data(model, params, st)
    from jfvbeam.analyses.static import _terms

    return _terms(model, params, st, params.loads)[0].data


def element_kernel():
    from jfvbeam.elements import beam3

    def flat(qf, d):
        out, _ = beam3.residual(qf.reshape(3, 6), d)
        return out.reshape(-1)

    def f(qe, data):  # qe (E, 18)
        r = jax.vmap(flat)(qe, data)
        J = jax.vmap(jax.jacfwd(flat))(qe, data)
        return r, J

    return f


def bench_element(Es, min_total):
    rows = []
    f = element_kernel()
    for E in Es:
        t = time.perf_counter()
        model, params, _ = cantilever(E, 1.0, 1e8, 1e7, 1e4, 1e4, force=(0.0, 1.0, 0.0))
        t_build = time.perf_counter() - t
        data = _beam_data(model, params)
        rng = np.random.default_rng(0)
        qe = jnp.asarray(1e-3 * rng.standard_normal((E, 18)))
        jf_ = jax.jit(f)
        t = time.perf_counter()
        lowered = jf_.lower(qe, data)
        t_lower = time.perf_counter() - t
        t = time.perf_counter()
        compiled = lowered.compile()
        t_compile = time.perf_counter() - t
        t = time.perf_counter()
        r, J = _block(compiled(qe, data))
        t_first = time.perf_counter() - t
        assert J.shape == (E, 18, 18) and bool(jnp.all(jnp.isfinite(J)))
        run, nrep, run_min = median_time(lambda: compiled(qe, data), 5, min_total=min_total)
        rows.append({
            "E": E, "build_s": t_build, "trace_lower_s": t_lower, "compile_s": t_compile,
            "first_run_s": t_first, "run_s": run, "run_min_s": run_min, "repeats": nrep,
            "us_per_element": run / E * 1e6, "us_per_element_min": run_min / E * 1e6,
        })
        print(f"  element E={E:6d} done", flush=True)
    # the residual alone (no Jacobian) at the largest size, for the jacfwd overhead ratio
    from jfvbeam.elements import beam3

    E = Es[-1]  # data and qe of the last (largest) size
    fr = jax.jit(lambda q, d: jax.vmap(lambda a, b: beam3.residual(a.reshape(3, 6), b)[0].reshape(-1))(q, d))
    _block(fr(qe, data))
    run_r, _, run_r_min = median_time(lambda: fr(qe, data), 5, min_total=min_total)
    return {"rows": rows, "residual_only": {"E": E, "run_s": run_r, "us_per_element": run_r / E * 1e6,
                                            "us_per_element_min": run_r_min / E * 1e6}}


# --------------------------------------------------------------------------------------
# plots
# --------------------------------------------------------------------------------------
def plots(res, outdir, tag):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not available: no plots")
        return []
    from matplotlib.ticker import NullFormatter, NullLocator

    def nticks(a, values):
        a.xaxis.set_minor_locator(NullLocator())
        a.xaxis.set_minor_formatter(NullFormatter())
        a.set_xticks(list(values))
        a.set_xticklabels([str(v) for v in values])

    files = []
    p1 = res["P1"]["rows"]
    N = [r["N"] for r in p1]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    floor = 1e-18
    ax[0].loglog(N, [max(abs(r["linear"]["rel_error"]), floor) for r in p1], "o-", label="linear")
    ax[0].loglog(N, [max(abs(r["nonlinear"]["rel_error"]), floor) for r in p1], "s-", label="nonlinear (vs linear exact)")
    ax[0].loglog(N, [0.25 / n**2 for n in N], "k:", label="1/(4 N^2) (peers' 2-node beams)")
    ax[0].set(xlabel="elements N", ylabel="|relative tip error|", title="P1 cantilever: error")
    ax[0].legend(fontsize=8)
    for kind, m in (("linear", "o"), ("nonlinear", "s")):
        ax[1].loglog(N, [r[kind]["compile_s"] for r in p1], m + "--", label=f"{kind}: compile")
        ax[1].loglog(N, [r[kind]["run_api_s"] for r in p1], m + "-", label=f"{kind}: run (API)")
        if p1[0][kind]["run_core_s"] is not None:
            ax[1].loglog(N, [r[kind]["run_core_s"] for r in p1], m + ":", label=f"{kind}: run (jitted core)")
    ax[1].set(xlabel="elements N", ylabel="time [s]", title="P1 cantilever: time")
    ax[1].legend(fontsize=7)
    for a in ax:
        nticks(a, N)
    fig.tight_layout()
    files.append(os.path.join(outdir, f"p1_cantilever{tag}.png"))
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)

    p2 = res["P2"]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for steps in sorted({r["steps"] for r in p2["rows"]}):
        r = [x for x in p2["rows"] if x["steps"] == steps]
        ax[0].loglog([x["N"] for x in r], [x["error"] for x in r], "o-",
                     label=f"{steps} load steps (rate {p2['rates'][str(steps)]['fit_all']:.2f})")
        ax[1].loglog([x["N"] for x in r], [x["run_core_s"] or x["run_api_s"] for x in r], "o-", label=f"run, {steps} steps")
    r0 = [x for x in p2["rows"] if x["compile_s"] is not None]
    ax[1].loglog([x["N"] for x in r0], [x["compile_s"] for x in r0], "k--", label="compile")
    n = np.array(sorted({r["N"] for r in p2["rows"]}), float)
    e0 = max(x["error"] for x in p2["rows"] if x["N"] == n[0])
    ax[0].loglog(n, e0 * (n / n[0]) ** -4, "k:", label="N^-4")
    if p2["step_study"]:
        s = p2["step_study"]
        ax[0].loglog([x["N"] * x["steps"] / s[0]["steps"] for x in s], [x["error"] for x in s], "x", ms=8,
                     label=f"N = {s[0]['N']} with {s[0]['steps']}..{s[-1]['steps']} steps, at N*steps/{s[0]['steps']}")
    ax[0].set(xlabel="elements N", ylabel="|tip - root| / L", title="P2 roll-up: error")
    ax[0].legend(fontsize=7)
    ax[1].set(xlabel="elements N", ylabel="time [s]", title="P2 roll-up: time")
    ax[1].legend(fontsize=7)
    ticks = sorted({int(v) for v in n} | ({int(x["N"] * x["steps"] / p2["step_study"][0]["steps"])
                                           for x in p2["step_study"]} if p2["step_study"] else set()))
    nticks(ax[0], ticks)
    nticks(ax[1], [int(v) for v in n])
    fig.tight_layout()
    files.append(os.path.join(outdir, f"p2_rollup{tag}.png"))
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)

    el = res["element"]["rows"]
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    E = [r["E"] for r in el]
    ax[0].loglog(E, [r["us_per_element"] for r in el], "o-", label="residual + 18x18 Jacobian")
    ro = res["element"]["residual_only"]
    ax[0].loglog([ro["E"]], [ro["us_per_element"]], "s", label="residual only")
    ax[0].set(xlabel="elements E", ylabel="run time per element [us]", title="beam3 kernel (vmap + jacfwd): run")
    ax[0].legend(fontsize=8)
    ax[1].loglog(E, [r["compile_s"] for r in el], "o-", label="XLA compile")
    ax[1].loglog(E, [r["trace_lower_s"] for r in el], "s--", label="trace + lower")
    ax[1].set(xlabel="elements E", ylabel="time [s]", title="beam3 kernel: compile")
    ax[1].legend(fontsize=8)
    for a in ax:
        nticks(a, E)
    fig.tight_layout()
    files.append(os.path.join(outdir, f"element_kernel{tag}.png"))
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    return files


# --------------------------------------------------------------------------------------
def print_tables(res):
    p1 = res["P1"]
    table(
        f"P1 cantilever (L=1, EA=1e8, GA=1e7, EI=GJ=1e4, tip force 1 N; exact {p1['definition']['exact_tip_deflection']:.9e} m)",
        ["N", "lin rel err", "nonlin rel err", "nl its", "lin compile s", "lin run ms", "lin core ms",
         "nl compile s", "nl run ms", "nl core ms"],
        [[r["N"], f"{r['linear']['rel_error']:.2e}", f"{r['nonlinear']['rel_error']:.3e}", r["nonlinear"]["iterations"],
          f"{r['linear']['compile_s']:.2f}", f"{r['linear']['run_api_s'] * 1e3:.2f}",
          "-" if r["linear"]["run_core_s"] is None else f"{r['linear']['run_core_s'] * 1e3:.3f}",
          f"{r['nonlinear']['compile_s']:.2f}", f"{r['nonlinear']['run_api_s'] * 1e3:.2f}",
          "-" if r["nonlinear"]["run_core_s"] is None else f"{r['nonlinear']['run_core_s'] * 1e3:.3f}"]
         for r in p1["rows"]],
    )
    p2 = res["P2"]
    table(
        f"P2 roll-up (L=10, EI=GJ=100, EA=GA=1e6, tip couple 2 pi EI/L = {p2['definition']['tip_couple']:.6f} N m)",
        ["N", "steps", "|tip-root|/L", "its", "compile s", "run ms (API)", "run ms (core)", "core min ms", "ms/iteration"],
        [[r["N"], r["steps"], f"{r['error']:.3e}", r["iterations"],
          "-" if r["compile_s"] is None else f"{r['compile_s']:.2f}", f"{r['run_api_s'] * 1e3:.2f}",
          "-" if r["run_core_s"] is None else f"{r['run_core_s'] * 1e3:.2f}",
          "-" if r["run_core_min_s"] is None else f"{r['run_core_min_s'] * 1e3:.2f}", f"{r['run_per_iteration_s'] * 1e3:.3f}"]
         for r in p2["rows"]],
    )
    for steps, v in p2["rates"].items():
        print(f"  observed rate, {steps} steps: fit {v['fit_all']:.2f}; pairwise "
              + ", ".join(f"{a}->{b}: {x:.2f}" for a, b, x in zip(v["N"][:-1], v["N"][1:], v["pairwise"])))
    if p2["step_study"]:
        table(f"P2 load-step study at N = {p2['step_study'][0]['N']} (same model, no recompile)",
              ["steps", "|tip-root|/L", "its", "accepted steps"],
              [[x["steps"], f"{x['error']:.3e}", x["iterations"], x["load_steps"]] for x in p2["step_study"]])
    el = res["element"]
    table("beam3 element: residual (18) + jacfwd Jacobian (18x18), vmapped, jitted, no assembly",
          ["E", "build s", "trace+lower s", "compile s", "run ms", "us/element", "us/element (min)"],
          [[r["E"], f"{r['build_s']:.2f}", f"{r['trace_lower_s']:.3f}", f"{r['compile_s']:.3f}",
            f"{r['run_s'] * 1e3:.3f}", f"{r['us_per_element']:.2f}", f"{r['us_per_element_min']:.2f}"] for r in el["rows"]])
    ro = el["residual_only"]
    print(f"  residual alone at E = {ro['E']}: {ro['us_per_element']:.3f} us/element (min {ro['us_per_element_min']:.3f})")
    print(f"\nPeer reference figures ({PEER_FIGURES['source']}):")
    for prob in ("P1", "P2"):
        for r in PEER_FIGURES[prob]:
            print(f"  {prob}  {r['code']:<44s} {r['figure']}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="reduced sizes (under 2 minutes)")
    ap.add_argument("--out", default=os.path.join(HERE, "results"), help="output folder")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()
    if args.quick:
        # every new model costs 10-40 s of compilation on the shared 2-core machine
        cfg = dict(p1_N=[4], p2_N=[4, 8], p2_steps=[8, 16], study_N=4, study_steps=[8, 16, 32],
                   el_E=[10, 1000], repeats=3, el_min_total=0.2)
    else:
        cfg = dict(p1_N=[1, 2, 4, 8, 16], p2_N=[2, 4, 8, 16, 32], p2_steps=[8, 16], study_N=8,
                   study_steps=[8, 16, 32, 64], el_E=[10, 100, 1000, 10000], repeats=7, el_min_total=0.5)
    print(f"jfvbeam static benchmarks ({'quick' if args.quick else 'full'}); "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}, XLA_FLAGS={os.environ.get('XLA_FLAGS')!r}, "
          f"JFVBEAM_NO_CACHE={os.environ.get('JFVBEAM_NO_CACHE')}", flush=True)
    res = {
        "meta": {
            "command": "python benchmarks/bench_static.py" + (" --quick" if args.quick else ""),
            "date": time.strftime("%Y-%m-%d %H:%M:%S"),
            "python": sys.version.split()[0], "jax": jax.__version__, "numpy": np.__version__,
            "jfvbeam": getattr(jf, "__version__", "?"), "platform": platform.platform(),
            "cpu_count": os.cpu_count(), "cpu_affinity": sorted(os.sched_getaffinity(0)), "device": str(jax.devices()[0]),
            "env": {k: os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "XLA_FLAGS", "JFVBEAM_NO_CACHE")},
            "config": cfg,
            "timing": "first call = trace + compile + run; compile = first call - median run; run = median of "
                      "repeated calls (block_until_ready); API = public call incl. numpy conversion, core = jitted solver",
        },
        "peer_reference": PEER_FIGURES,
    }
    res["P1"] = bench_p1(cfg["p1_N"], cfg["repeats"])
    res["P2"] = bench_p2(cfg["p2_N"], cfg["p2_steps"], cfg["repeats"], cfg["study_N"], cfg["study_steps"])
    res["element"] = bench_element(cfg["el_E"], cfg["el_min_total"])
    res["meta"]["total_wall_s"] = time.perf_counter() - t0
    print_tables(res)
    tag = "_quick" if args.quick else ""
    files = plots(res, args.out, tag)
    path = os.path.join(args.out, f"bench_static{tag}.json")
    res["meta"]["plots"] = [os.path.relpath(f, os.path.dirname(HERE)) for f in files]
    with open(path, "w") as fh:
        json.dump(res, fh, indent=1)
    print(f"\nwrote {path} and {len(files)} plots; total {res['meta']['total_wall_s']:.1f} s")


if __name__ == "__main__":
    main()
