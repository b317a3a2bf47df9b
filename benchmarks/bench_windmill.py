"""Windmill benchmarks: run time per simulated second, and the time-step / rho_inf study.

Run from the repository root::

    python benchmarks/bench_windmill.py            # full: about 10 minutes on 2 busy cores
    python benchmarks/bench_windmill.py --quick    # rigid blades only, fewer time steps

Writes ``benchmarks/results/bench_windmill.json`` (``_quick`` with ``--quick``).

* **cost**: wall time per simulated second of ``jfvbeam.simulate`` (median of 2 calls
  after the first; *compile* = first call - run), the paper's dt = 0.005 s, rho_inf 0.6;
  rigid and elastic blades, in vacuo (30 rad/s case, 2.5 s) and in air (gust case, 5 s).
* **time-step study** (the paper's "Assessment of the Integration"): the in-vacuo
  unstable case (30 rad/s) with dt = 0.002, 0.005, 0.01, 0.015, 0.02 s and rho_inf 0.6 and
  0.3: growth rate and whirl frequency of the dominant component over 0.3-2.5 s, and their
  difference from dt = 0.002 s.  Every dt compiles again (its output count falls in another
  bucket, `dynamic.output_bucket`).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
os.environ.setdefault("JFVBEAM_TIERED", "0")  # the optimised time loop at once: its run time

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

import jfvbeam as jf  # noqa: E402
from jfvbeam.analyses.stability import growth_rate  # noqa: E402
from jfvbeam.examples import windmill as W  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
OPTS = jf.NewtonOptions(rtol=1e-8, xtol=1e-8, max_iter=25, jacobian_reuse=30, keep_across_steps=True)  # simulate's
# default (jacobian_reuse 12 in session 12, 30 since session 13; session 8-11 figures: NewtonOptions(jacobian_reuse=2),
# a fresh Jacobian every other iteration)


def _model(blades, air):
    if not air:
        return W.build_windmill(blades, omega=30.0)
    m0, p0, i0 = W.build_windmill(blades, 20.0, 0.0, wind=20.0, collective=np.deg2rad(2.0))
    Q, _ = W.aerodynamic_torque(m0, p0, i0)
    return W.build_windmill(blades, 20.0, -0.01, wind=20.0, collective=np.deg2rad(2.0), generator_torque=Q,
                            wind_time=jf.timefunctions.table((0.0, 3.0, 5.0, 60.0), (1.0, 1.0, 1.25, 1.25)))


def cost(blades, air, t_end, dt=0.005):
    model, params, ids = _model(blades, air)
    t0 = time.perf_counter()
    sim = jf.simulate(model, params, t_end=t_end, dt=dt, save_every=2, newton_options=OPTS, raise_on_failure=False)
    first = time.perf_counter() - t0
    runs = []
    for _ in range(2):
        t0 = time.perf_counter()
        sim = jf.simulate(model, params, t_end=t_end, dt=dt, save_every=2, newton_options=OPTS, raise_on_failure=False)
        runs.append(time.perf_counter() - t0)
    run = float(np.median(runs))
    return dict(blades=blades, air=air, t_end=t_end, dt=dt, unknowns=int(model.n_unknowns), status=sim.status.name,
                compile_s=first - run, run_s=run, s_per_simulated_s=run / t_end,
                ms_per_step=1e3 * run / round(t_end / dt), iterations_per_step=float(sim.iterations[1:].sum() / sim.steps))


def step_study(blades, dts, rhos):
    rows = []
    model, params, ids = W.build_windmill(blades, omega=30.0)
    for rho in rhos:
        for dt in dts:
            t0 = time.perf_counter()
            t_end = dt * round(2.5 / dt)  # a whole number of steps (2.52 s at dt = 0.015)
            sim = jf.simulate(model, params, t_end=t_end, dt=dt, rho_inf=rho, newton_options=OPTS,
                              save_every=max(1, int(round(0.01 / dt))), raise_on_failure=False)
            wall = time.perf_counter() - t0
            out = W.windmill_outputs(sim, ids)
            try:
                g = growth_rate(out["time"], out["hub_path"], t_start=0.3, t_stop=2.5)
                rate, freq = g.rate, abs(2 * np.pi * g.frequency)
            except ValueError:
                rate = freq = float("nan")
            rows.append(dict(blades=blades, dt=dt, rho_inf=rho, status=sim.status.name, t_reached=float(sim.time[-1]),
                             growth_rate=rate, whirl_rad_s=freq, wall_s_incl_compile=wall))
            print(f"  {blades} rho {rho} dt {dt}: {sim.status.name}, growth {rate:.4f} 1/s, whirl {freq:.3f} rad/s",
                  flush=True)
    for r in rows:
        ref = next(x for x in rows if x["rho_inf"] == r["rho_inf"] and x["dt"] == min(dts))
        r["growth_diff_vs_finest"] = r["growth_rate"] - ref["growth_rate"]
        r["whirl_diff_vs_finest"] = r["whirl_rad_s"] - ref["whirl_rad_s"]
    return rows


def table(title, head, rows):
    print("\n" + title)
    w = [max(len(h), *(len(str(r[i])) for r in rows)) for i, h in enumerate(head)]
    print("  ".join(h.rjust(n) for h, n in zip(head, w)))
    for r in rows:
        print("  ".join(str(c).rjust(n) for c, n in zip(r, w)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=os.path.join(HERE, "results"))
    a = ap.parse_args(argv)
    t_all = time.perf_counter()
    blades = ("rigid",) if a.quick else ("rigid", "elastic")
    res = dict(meta=dict(command="python benchmarks/bench_windmill.py" + (" --quick" if a.quick else ""),
                         date=time.strftime("%Y-%m-%d %H:%M:%S"), jax=jf.__version__ if False else None,
                         load_avg_start=os.getloadavg()))
    import jax

    res["meta"]["jax"] = jax.__version__
    res["cost"] = []
    for b in blades:
        for air in (False, True):
            r = cost(b, air, 5.0 if air else 2.5)
            res["cost"].append(r)
            print(f"  cost {b} air={air}: {r['s_per_simulated_s']:.3f} s per simulated s, compile {r['compile_s']:.1f} s",
                  flush=True)
    dts = (0.002, 0.005, 0.01) if a.quick else (0.002, 0.005, 0.01, 0.015, 0.02)
    res["step_study"] = []
    for b in blades:
        res["step_study"] += step_study(b, dts, (0.6, 0.3))
    res["meta"]["total_wall_s"] = time.perf_counter() - t_all
    table("Windmill cost (dt 0.005 s, rho_inf 0.6; run = median of 2 calls after the first)",
          ["blades", "air", "unknowns", "compile s", "s / simulated s", "ms / step", "Newton its / step"],
          [[r["blades"], r["air"], r["unknowns"], f"{r['compile_s']:.1f}", f"{r['s_per_simulated_s']:.3f}",
            f"{r['ms_per_step']:.2f}", f"{r['iterations_per_step']:.2f}"] for r in res["cost"]])
    table("Time-step study, in vacuo 30 rad/s (growth rate and whirl of the dominant component, 0.3-2.5 s)",
          ["blades", "rho_inf", "dt", "status", "growth 1/s", "diff vs dt=0.002", "whirl rad/s", "diff"],
          [[r["blades"], r["rho_inf"], r["dt"], r["status"], f"{r['growth_rate']:.4f}", f"{r['growth_diff_vs_finest']:+.4f}",
            f"{r['whirl_rad_s']:.3f}", f"{r['whirl_diff_vs_finest']:+.3f}"] for r in res["step_study"]])
    os.makedirs(a.out, exist_ok=True)
    path = os.path.join(a.out, "bench_windmill" + ("_quick" if a.quick else "") + ".json")
    with open(path, "w") as fh:
        json.dump(res, fh, indent=1)
    print(f"\nwrote {path} ({res['meta']['total_wall_s']:.0f} s)")


if __name__ == "__main__":
    main()
