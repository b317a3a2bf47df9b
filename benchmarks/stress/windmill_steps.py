"""Stress: the windmill under large time steps and every rho_inf (issue 7, item 5).

Run from the repository root::

    python benchmarks/stress/windmill_steps.py --cases rigid-vacuo           # 62 runs, ~6 min
    python benchmarks/stress/windmill_steps.py --cases elastic-vacuo,rigid-air \
        --dts 0.005,0.02,0.05 --rhos 0,0.5,1 --tag _elastic_air                # 40 runs
    python benchmarks/stress/windmill_steps.py --quick   # rigid blades, ms only: ~2.5 min
    python benchmarks/stress/windmill_steps.py --cases rigid-vacuo --dts 0.01,0.015,0.02,0.03,0.05 \
        --rhos 0.25,0.5,0.75 --error-tol 0.01 --tag _error_tol   # local error control on

The paper's windmill (``jfvbeam.examples.windmill``) at 20 rad/s, stable in vacuo (every
mode neutral without structural damping), with rigid and elastic blades, and in air at
20 m/s (the gust case's model, trimmed).  Each run takes ``STEPS`` steps, so one
compilation per model and integrator serves every time step and ``rho_inf`` (both are
traced): dt = 0.005 (the paper's) to 0.05 s, rho_inf = 0, 0.25, 0.5, 0.75, 1.

What is checked per run (and summarised at the end):

* the run ends with a known status: SUCCESS, or a failure that ``simulate`` turns into a
  message naming time and step (here ``raise_on_failure=False`` keeps the partial result);
* everything the run returns up to the reached time is finite (never NaN);
* bounded: the hub's largest in-plane excursion stays below ``BOUND`` times that of the
  reference run of the same model and integrator (dt = 0.005 s, rho_inf = 0.6);
* accurate enough to keep the rotor turning: its speed stays within 5 % of 20 rad/s (large
  steps with rho_inf < 1 dissipate the spin itself: node positions move in Cartesian
  coordinates, so a circular motion at Omega is an oscillation the integrator damps at
  Omega h).

Writes ``benchmarks/results/stress_windmill_steps.json`` (``_quick``).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("JFVBEAM_NO_CACHE", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

import jfvbeam as jf  # noqa: E402
from jfvbeam.examples import windmill as W  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
STEPS = 200
DTS = (0.005, 0.01, 0.015, 0.02, 0.03, 0.05)
RHOS = (0.0, 0.25, 0.5, 0.75, 1.0)
BOUND = 3.0  # hub excursion / that of the reference run (dt 0.005 s, rho_inf 0.6)
REFERENCE = (0.005, 0.6)
OPTS = jf.NewtonOptions(jacobian_reuse=2)


def model_of(blades, air):
    if not air:
        return W.build_windmill(blades, omega=20.0)
    m0, p0, i0 = W.build_windmill(blades, 20.0, 0.0, wind=20.0, collective=np.deg2rad(2.0))
    Q, _ = W.aerodynamic_torque(m0, p0, i0)
    return W.build_windmill(blades, 20.0, -0.01, wind=20.0, collective=np.deg2rad(2.0), generator_torque=Q)


def finite(sim, upto):
    arrays = (sim.position, sim.rotation, sim.velocity, sim.angular_velocity, sim.section_force,
              sim.section_moment, sim.reactions, sim.kinetic_energy, sim.strain_energy)
    return bool(all(np.all(np.isfinite(np.asarray(a)[:upto])) for a in arrays))


def one(model, params, ids, integrator, dt, rho, error_tol=None):
    t0 = time.perf_counter()
    sim = jf.simulate(model, params, t_end=STEPS * dt, dt=dt, integrator=integrator, rho_inf=rho,
                      newton_options=OPTS, save_every=1, raise_on_failure=False, error_tol=error_tol)
    wall = time.perf_counter() - t0
    upto = len(sim.time)  # a failed run returns the steps before the failure
    out = W.windmill_outputs(sim, ids)
    excursion = float(np.linalg.norm(out["hub_path"][:upto], axis=1).max())
    speed = out["hub_speed"][:upto]
    row = dict(integrator=integrator, dt=dt, rho_inf=rho, status=sim.status.name, t_reached=float(sim.time[-1]),
               finite=finite(sim, upto), hub_excursion_m=excursion,
               speed_dev=float(np.max(np.abs(speed / 20.0 - 1.0))),
               max_violation=float(np.nanmax(np.asarray(sim.violation)[:upto])),
               iterations_per_step=float(np.asarray(sim.iterations)[1:].sum() / max(sim.steps, 1)),
               cuts=int(sim.cuts), steps=int(sim.steps), error_tol=error_tol, wall_s=wall,
               message=None if sim.status == jf.Status.SUCCESS else sim.status.describe())
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--cases", default="rigid-vacuo,elastic-vacuo,rigid-air", help="blades-vacuo|air, comma-separated")
    ap.add_argument("--integrators", default="ms,galpha")
    ap.add_argument("--dts", default=",".join(map(str, DTS)))
    ap.add_argument("--rhos", default=",".join(map(str, RHOS)))
    ap.add_argument("--error-tol", type=float, default=None,
                    help="simulate(error_tol=...) for every run but the reference (local error control)")
    ap.add_argument("--tag", default="", help="suffix of the JSON file name")
    ap.add_argument("--out", default=os.path.join(HERE, "..", "results"))
    a = ap.parse_args(argv)
    cases = [(c.split("-")[0], c.split("-")[1] == "air") for c in a.cases.split(",")]
    integrators = tuple(a.integrators.split(","))
    dts, rhos = [float(x) for x in a.dts.split(",")], [float(x) for x in a.rhos.split(",")]
    if a.quick:
        cases, integrators = [("rigid", False)], ("ms",)
    t_all = time.perf_counter()
    res = dict(meta=dict(command="python benchmarks/stress/windmill_steps.py" + (" " + " ".join(argv) if argv else ""),
                         date=time.strftime("%Y-%m-%d %H:%M:%S"), steps=STEPS, bound=BOUND,
                         load_avg_start=os.getloadavg()), rows=[])
    for blades, air in cases:
        model, params, ids = model_of(blades, air)
        for integ in integrators:
            t0 = time.perf_counter()
            ref = one(model, params, ids, integ, *REFERENCE)
            ref_x = ref["hub_excursion_m"]
            for dt in dts:
                for rho in rhos:
                    r = one(model, params, ids, integ, dt, rho, a.error_tol)
                    r.update(blades=blades, air=air, reference_excursion_m=ref_x)
                    r["bounded"] = bool(r["finite"] and r["hub_excursion_m"] <= BOUND * ref_x)
                    r["speed_ok"] = bool(r["speed_dev"] < 0.05)
                    res["rows"].append(r)
                    flag = (("ok  " if r["speed_ok"] else "SLOW") if r["bounded"] else "GROW") if r["status"] == "SUCCESS" else (
                        "STOP" if r["finite"] else "NaN!")
                    print(f"{flag} {blades:7s} air={air!s:5s} {integ:6s} dt {dt:<5} rho {rho:<4}: {r['status']:>14s}"
                          f" t {r['t_reached']:6.2f}  hub {1e3 * r['hub_excursion_m']:9.3g} mm (ref {1e3 * ref_x:.3g})  speed {r['speed_dev']:.1e}"
                          f"  viol {r['max_violation']:.1e}  its/step {r['iterations_per_step']:.2f}  steps {r['steps']}", flush=True)
            print(f"  ({blades}, air={air}, {integ}: {time.perf_counter() - t0:.0f} s incl. compile)", flush=True)
    rows = res["rows"]
    summary = dict(runs=len(rows), success=sum(r["status"] == "SUCCESS" for r in rows),
                   bounded=sum(r["bounded"] for r in rows), speed_ok=sum(r.get("speed_ok", False) for r in rows),
                   nonfinite=sum(not r["finite"] for r in rows),
                   stopped=[(r["blades"], r["air"], r["integrator"], r["dt"], r["rho_inf"], r["status"], r["t_reached"])
                            for r in rows if r["status"] != "SUCCESS"])
    res["summary"] = summary
    res["meta"]["total_wall_s"] = time.perf_counter() - t_all
    print(f"\n{summary['runs']} runs: {summary['success']} SUCCESS, {summary['bounded']} bounded, "
          f"{summary['speed_ok']} with the rotor speed within 5 %, "
          f"{summary['nonfinite']} with non-finite output; stopped with a status: {summary['stopped']}")
    os.makedirs(a.out, exist_ok=True)
    path = os.path.join(a.out, "stress_windmill_steps" + ("_quick" if a.quick else "") + a.tag + ".json")
    with open(path, "w") as fh:
        json.dump(res, fh, indent=1)
    print(f"wrote {os.path.normpath(path)} ({res['meta']['total_wall_s']:.0f} s)")
    return 0 if summary["nonfinite"] == 0 else 1


if __name__ == "__main__":
    import sys

    raise SystemExit(main(sys.argv[1:]))
