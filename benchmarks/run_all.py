"""Every benchmark from one command (``python benchmarks/run_all.py [--quick] [--only a,b]
[--skip a,b]``).

The scripts below run one after another, never side by side (each one times itself), each
in a process of its own with this Python. Their tables are printed as they come. The run
ends with two tables: for each script its exit status, wall time and the result files it
wrote under ``benchmarks/results/`` (JSON, PNG); and the headline figures read back from
those JSON files. The same summary is written to ``benchmarks/results/run_all.json``
(``run_all_quick.json`` with ``--quick``, whose scripts write their ``*_quick`` files). The
peers (``bench_peers.py``) need their own virtual environment
(``benchmarks/peers/requirements.txt``, ``--peer-python``). Where it is missing they are
skipped, and the summary gives the reason.  flapjax, a peer of P1 and P3, needs Python >=
3.12 and a venv of its own (``benchmarks/peers/requirements-flapjax.txt``,
``--flapjax-python``); ``bench_peers.py`` skips its rows where that is missing.

On the 2-core development machine ``--quick`` took 10 min without the peers (2026-12-25).
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(HERE, "results")
DEFAULT_PEER_PYTHON = "/work/peers_venv/bin/python"  # bench_peers.py's defaults
DEFAULT_FLAPJAX_PYTHON = "/work/flapjax_venv/bin/python"

# name -> script (relative to benchmarks/) and its extra arguments
SCRIPTS = {
    "static": ("bench_static.py", []),
    "dynamics": ("bench_dynamics.py", []),
    "scaling": ("bench_scaling.py", []),
    "windmill": ("bench_windmill.py", []),
    "compile": ("bench_compile.py", []),
    "modal": ("bench_modal.py", []),
    "gradients": ("bench_gradients.py", []),
    "peers": ("bench_peers.py", []),
    "stress-rotor": ("stress/rotor_drift.py", []),
    "stress-windmill": ("stress/windmill_steps.py", []),
}


def _load(folder, name):
    try:
        with open(os.path.join(folder, name)) as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


def _fmt(x, spec=".3g"):
    """A number, or the largest magnitude of a list of them."""
    if isinstance(x, (list, tuple)):
        x = max((abs(v) for v in x if v is not None), default=None)
    return "-" if x is None else format(x, spec)


def headlines(quick: bool, folder: str = RESULTS):
    """(script, figure, value) rows read from the JSON files in ``folder`` (those present)."""
    q = "_quick" if quick else ""
    rows = []
    d = _load(folder, f"bench_static{q}.json")
    if d:
        el = d.get("element", {}).get("rows", [])
        if el:
            big = max(el, key=lambda r: r["E"])
            rows.append(("static", f"beam residual + jax.jacfwd Jacobian per element at E = {big['E']}",
                         f"{_fmt(big.get('us_per_element_min'))} us (best)"))
    d = _load(folder, f"bench_dynamics{q}.json")
    if d:
        for p in ("P5", "P6"):
            for r in d.get(p, []):
                if r.get("mbdyn_cpu_ms_per_step"):
                    rows.append(("dynamics", f"{p} N = {r['N']}: CPU ms per step (MBDyn's)",
                                 f"{_fmt(r['cpu_ms_per_step'])} ({_fmt(r['mbdyn_cpu_ms_per_step'])}), ratio "
                                 f"{_fmt(r['cpu_ms_per_step'] / r['mbdyn_cpu_ms_per_step'], '.2f')}"))
    d = _load(folder, f"bench_scaling{q}.json")
    if d:
        rows.append(("scaling", "log-log slope of a Newton iteration (banded, N >= 100)",
                     ", ".join(f"{k} {v:.2f}" for k, v in d.get("slopes", {}).items())))
        banded = [r for r in d.get("rows", []) if r["solver"] == "banded"]
        if banded:
            big = max(banded, key=lambda r: r["N"])
            rows.append(("scaling", f"{big['topology']} N = {big['N']}: Newton iteration; residual + Jacobian per element",
                         f"{_fmt(1e3 * big['iteration_s'])} ms, {_fmt(1e6 * big['elements_s'] / big['N'])} us"))
    d = _load(folder, f"bench_windmill{q}.json")
    if d:
        for r in d.get("cost", []):
            rows.append(("windmill", f"{r['blades']} blades{' in air' if r['air'] else ''}: s per simulated s",
                         _fmt(r.get("s_per_simulated_s"))))
    d = _load(folder, f"bench_compile{q}.json")
    if d:
        for r in d.get("first_call", []):
            if "first_process_median_s" in r:  # since session 29: the first cached process in every round
                rows.append(("compile", f"{r['blades']} windmill{' in air' if r['air'] else ''}: first simulate "
                             "call (defaults), caches off / a new cache folder, medians (ranges) / from the caches "
                             "(2nd, 3rd process)",
                             f"{_fmt(r['caches_off_median_s'])} ({_fmt(r['caches_off_min_s'])}-"
                             f"{_fmt(r['caches_off_max_s'])}) / {_fmt(r['first_process_median_s'])} "
                             f"({_fmt(r['first_process_min_s'])}-{_fmt(r['first_process_max_s'])}) / "
                             f"{_fmt(r['new_cache_folder'][1]['first_call_s'])}, "
                             f"{_fmt(r['new_cache_folder'][2]['first_call_s'])} s"))
                continue
            rows.append(("compile", f"{r['blades']} windmill{' in air' if r['air'] else ''}: first simulate call "
                         "(defaults), caches off, median (range) / from the caches (3rd process)",
                         f"{_fmt(r['caches_off_median_s'])} ({_fmt(r['caches_off_min_s'])}-"
                         f"{_fmt(r['caches_off_max_s'])}) / {_fmt(r['new_cache_folder'][-1]['first_call_s'])} s"))
        for r in d.get("windmill", []):
            rows.append(("compile", f"{r['blades']} windmill{' in air' if r['air'] else ''}: compile with "
                         "jacobian_reuse=2, empty cache / its second process",
                         f"{_fmt(r['cold']['compile_s'])} / {_fmt(r['warm']['compile_s'])} s"))
    d = _load(folder, f"bench_modal{q}.json")
    if d and d.get("rows"):
        r = max(d["rows"], key=lambda r: r["N"])
        rows.append(("modal", f"N = {r['N']} ({r['inertia']}): largest bending / torsion frequency error",
                     f"{_fmt(r['bending_rel_err'])} / {_fmt(r['torsion_rel_err'])}"))
    d = _load(folder, f"bench_gradients{q}.json")
    if d:
        for r in d.get("ratios", [])[:2]:
            rows.append(("gradients", f"{r['kind']}, {r['elements']} elements: gradient / forward time",
                         _fmt(r.get("grad_over_forward"))))
    d = _load(folder, f"bench_peers{q}.json")
    if d and d.get("at_goal_error"):
        g = d["at_goal_error"]
        for k, v in g.items():
            rows.append(("peers", f"P3 at the goal error: {k} (N = {v['N']}, error {_fmt(v['error'])})",
                         f"{_fmt(v['run_s'])} s run"))
    d = _load(folder, f"stress_rotor_drift{q}.json")
    if d:
        for r in d.get("rows", []):
            rows.append(("stress-rotor", f"{r['integrator']} rho_inf = {r['rho_inf']}, {r['revolutions']:.0f} rev: "
                         "energy drift, violation", f"{_fmt(r['energy_max_rel'])}, {_fmt(r['max_violation'])}"))
    d = _load(folder, f"stress_windmill_steps{q}.json")
    if d and d.get("summary"):
        s = d["summary"]
        rows.append(("stress-windmill", "large steps: runs / success / bounded / non-finite",
                     f"{s['runs']} / {s['success']} / {s['bounded']} / {s['nonfinite']}"))
    return rows


def _written(since):
    paths = glob.glob(os.path.join(RESULTS, "*.json")) + glob.glob(os.path.join(RESULTS, "*.png"))
    return sorted(os.path.basename(p) for p in paths if os.path.getmtime(p) >= since)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="each script's reduced sizes")
    ap.add_argument("--only", default="", help=f"comma-separated subset of {','.join(SCRIPTS)}")
    ap.add_argument("--skip", default="", help="comma-separated scripts to leave out")
    ap.add_argument("--peer-python", default=DEFAULT_PEER_PYTHON, help="python of the peers' virtual env")
    ap.add_argument("--flapjax-python", default=DEFAULT_FLAPJAX_PYTHON, help="python of flapjax's virtual env")
    ap.add_argument("--summary-only", action="store_true", help="print the headline figures of the stored JSON")
    ap.add_argument("--results", default=RESULTS, help="folder the headline figures are read from")
    a = ap.parse_args()
    names = [n for n in (a.only.split(",") if a.only else SCRIPTS) if n]
    unknown = [n for n in names + [n for n in a.skip.split(",") if n] if n not in SCRIPTS]
    if unknown:
        ap.error(f"unknown script(s) {unknown}; choose from {list(SCRIPTS)}")
    names = [n for n in names if n not in a.skip.split(",")]
    runs = []
    for name in [] if a.summary_only else names:
        script, extra = SCRIPTS[name]
        args = [sys.executable, os.path.join(HERE, script)] + extra + (["--quick"] if a.quick else [])
        if name == "peers":
            if not os.path.exists(a.peer_python):
                runs.append(dict(name=name, status="skipped", reason=f"no peer python at {a.peer_python} "
                                 "(benchmarks/peers/requirements.txt)", wall_s=0.0, written=[]))
                print(f"\n=== {name}: skipped, {runs[-1]['reason']}", flush=True)
                continue
            args += ["--peer-python", a.peer_python, "--flapjax-python", a.flapjax_python]
        print(f"\n=== {name}: {' '.join(os.path.relpath(x) if x.endswith('.py') else x for x in args[1:])}",
              flush=True)
        t0 = time.time()
        rc = subprocess.call(args, cwd=os.path.dirname(HERE))
        runs.append(dict(name=name, command=" ".join(["python"] + [os.path.relpath(args[1], os.path.dirname(HERE))]
                                                     + args[2:]),
                         status="ok" if rc == 0 else f"exit {rc}", wall_s=time.time() - t0, written=_written(t0)))
    if runs:
        print(f"\n{'script':<16} {'status':<8} {'wall s':>7}  result files")
        for r in runs:
            print(f"{r['name']:<16} {r['status']:<8} {r['wall_s']:7.0f}  {', '.join(r['written']) or r.get('reason', '-')}")
    try:
        heads = headlines(a.quick, a.results)
    except (KeyError, TypeError, ValueError) as e:  # a JSON of another layout
        heads = [("-", "headline figures unreadable", repr(e))]
    print(f"\nheadline figures ({'quick' if a.quick else 'full'} results in {os.path.relpath(a.results)})")
    width = max((len(h[0]) for h in heads), default=8)
    for script, what, value in heads:
        print(f"{script:<{width}}  {what}: {value}")
    if runs:
        os.makedirs(RESULTS, exist_ok=True)
        path = os.path.join(RESULTS, "run_all" + ("_quick" if a.quick else "") + ".json")
        with open(path, "w") as fh:
            json.dump(dict(date=time.strftime("%Y-%m-%d %H:%M:%S"), quick=a.quick, runs=runs,
                           headlines=[dict(script=s, figure=w, value=v) for s, w, v in heads]), fh, indent=1)
        print(f"\nwrote {os.path.relpath(path)}")
    sys.exit(0 if all(r["status"] in ("ok", "skipped") for r in runs) else 1)


if __name__ == "__main__":
    main()
