"""Stress: 10^5 steps of a free flexible rotor (issue 7, item 5).

Run from the repository root::

    python benchmarks/stress/rotor_drift.py           # 10^5 steps (2000 rev) per run: ~10 min
    python benchmarks/stress/rotor_drift.py --quick   # 10^4 steps (200 revolutions)
    python benchmarks/stress/rotor_drift.py --revolutions 10000 --runs ms:1   # 5 x 10^5 steps

Model: the P3 beam of ``benchmark-problems.md`` (L = 1 m, m = 1 kg/m, EA = 1e5 N,
GA = 5e4 N, EI = GJ = 10 N m^2, section inertia 1e-4 / 2e-4 kg m, 4 elements, lumped
inertia) clamped to a hub body (1 kg, 0.1 kg m^2) on a revolute hinge to the ground about
z, with no drive, no load and no damping: a free rotor.  It starts as a rigid rotation at
20 rad/s, unstretched, so it carries the free axial and lead-lag vibration the sudden
centrifugal load excites.  Fifty steps per revolution (dt = 2 pi / 1000 = 6.3 ms, hub
rotation 0.126 rad per step), 10^5 steps = 2000 revolutions.

Why not ten steps per revolution (10^4 revolutions in 10^5 steps)?  Nodes move in
Cartesian coordinates, so a blade point's circular motion at Omega is, to the integrator,
an oscillation at Omega: at Omega h = 0.63 rho_inf < 1 damps the spin itself (rho_inf = 0:
the hub slows from 20 to 11.5 rad/s in four revolutions) and at rho_inf = 1 Newton needs
step cuts at every step (the ``coarse`` rows, 100 steps each, show both).  MBDyn's nodes
behave the same way; rotor runs use 40-200 steps per revolution (the windmill: 42-63).

Conserved by the continuous system: the total energy (kinetic + strain) and the angular
momentum about the shaft.  Measured per run:

* energy: largest and final relative change of ``kinetic + strain`` (rho_inf = 1 keeps
  every mode undamped; rho_inf = 0.6 dissipates the unresolved axial vibration);
* hub speed: mean over the last 100 revolutions against the first 100;
* constraint drift: the largest revolute-hinge violation over the run;
* rotations: the hub's rotation matrix stays orthonormal, and the hub angle read from it
  equals the integral of its angular velocity (no singularity, no lost turn);
* the mean radial elongation of the tip against linear theory (1.33e-3 m at 20 rad/s);
* run time per step (compile apart).

Writes ``benchmarks/results/stress_rotor_drift.json`` (``_quick``).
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

HERE = os.path.dirname(os.path.abspath(__file__))
OMEGA = 20.0
STEPS_PER_REV = 50
COARSE_STEPS_PER_REV = 10
DT = 2 * np.pi / OMEGA / STEPS_PER_REV
N_EL = 4


def build():
    b = jf.ModelBuilder()
    b.add_node("hub", (0.0, 0.0, 0.0))
    b.add_body("hub", 1.0, inertia=np.diag([0.1, 0.1, 0.1]))
    sec = jf.Section.from_constants(1e5, 5e4, 5e4, 10.0, 10.0, 10.0,
                                    mass=jf.MassProperties(1.0, (0.0, 0.0), np.diag([2e-4, 1e-4, 1e-4])))
    ids = b.add_beam_line("blade", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), N_EL, sec, first_node="hub")
    b.add_revolute_hinge("shaft", "hub", None, axis=(0.0, 0.0, 1.0))
    b.set_rigid_motion_velocities((0.0, 0.0, 0.0), (0.0, 0.0, OMEGA))
    model, params = b.build(beam_inertia="lumped")
    return model, params, ids


def run(model, params, ids, integrator, rho, steps, save_every, steps_per_rev=STEPS_PER_REV, repeat=True):
    dt = 2 * np.pi / OMEGA / steps_per_rev
    kw = dict(integrator=integrator, rho_inf=rho, save_every=save_every, raise_on_failure=False)
    t0 = time.perf_counter()
    sim = jf.simulate(model, params, steps * dt, dt, **kw)
    first = wall = time.perf_counter() - t0
    if repeat:
        t0 = time.perf_counter()
        sim = jf.simulate(model, params, steps * dt, dt, **kw)
        wall = time.perf_counter() - t0
    ih, it = model.node("hub"), model.node(ids[-1])
    E = sim.kinetic_energy + sim.strain_energy
    dE = E / E[0] - 1.0
    w = sim.angular_velocity[:, ih, 2]
    per_rev = max(1, steps_per_rev // save_every)
    n100 = min(100 * per_rev, len(w) // 2)
    R = sim.rotation[:, ih]
    ortho = float(np.max(np.abs(np.einsum("tki,tkj->tij", R, R) - np.eye(3))))
    angle = np.unwrap(np.arctan2(R[:, 1, 0], R[:, 0, 0]))
    # trapezoidal integral of the saved hub speed (outputs every save_every steps)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(sim.time))])
    tip = sim.position[:, it]
    radius = np.linalg.norm(tip[:, :2] - sim.position[:, ih, :2], axis=1)
    half = len(radius) // 2
    return dict(integrator=integrator, rho_inf=rho, steps_per_rev=steps_per_rev, dt=dt, steps=int(sim.steps),
                cuts=int(sim.cuts), status=sim.status.name,
                t_end=float(sim.time[-1]), revolutions=float(angle[-1] / (2 * np.pi)),
                energy_max_rel=float(np.max(np.abs(dE))), energy_final_rel=float(dE[-1]),
                speed_first100=float(w[:n100].mean()), speed_last100=float(w[-n100:].mean()),
                max_violation=float(np.max(sim.violation)), rotation_orthonormality=ortho,
                angle_vs_integral_rad=float(np.max(np.abs(angle - angle[0] - integral))),
                mean_elongation_m=float(radius[half:].mean() - 1.0),
                compile_s=first - wall if repeat else None, run_s=wall, us_per_step=1e6 * wall / max(sim.steps, 1),
                iterations_per_step=float(sim.iterations[1:].sum() / max(sim.steps, 1)))


def line(r):
    return (f"{r['integrator']:6s} rho {r['rho_inf']} {r['steps_per_rev']:3d} steps/rev: {r['status']}, {r['steps']} steps"
            f" ({r['cuts']} cuts), {r['revolutions']:.1f} rev, energy max {r['energy_max_rel']:.2e} final"
            f" {r['energy_final_rel']:+.2e}, speed {r['speed_first100']:.4f} -> {r['speed_last100']:.4f},"
            f" violation {r['max_violation']:.1e}, |R'R - I| {r['rotation_orthonormality']:.1e},"
            f" angle - int(w) {r['angle_vs_integral_rad']:.1e} rad, elongation {r['mean_elongation_m']:.3e} m,"
            f" {r['us_per_step']:.0f} us/step, {r['iterations_per_step']:.2f} its/step")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="200 revolutions instead of 2000")
    ap.add_argument("--revolutions", type=int, default=None)
    ap.add_argument("--runs", default="ms:1,galpha:1,ms:0.6,galpha:0.6", help="integrator:rho_inf,...")
    ap.add_argument("--out", default=os.path.join(HERE, "..", "results"))
    a = ap.parse_args(argv)
    revs = a.revolutions or (200 if a.quick else 2000)
    steps = revs * STEPS_PER_REV
    save_every = 10  # five outputs per revolution (the hub angle is unwrapped from them)
    runs = [(k.split(":")[0], float(k.split(":")[1])) for k in a.runs.split(",")]
    model, params, ids = build()
    cmd = "python benchmarks/stress/rotor_drift.py" + (" " + " ".join(argv) if argv else "")
    res = dict(meta=dict(command=cmd, date=time.strftime("%Y-%m-%d %H:%M:%S"), dt=DT, omega=OMEGA,
                         n_elements=N_EL, revolutions=revs, steps=steps, load_avg_start=os.getloadavg(),
                         linear_elongation_m=1.0 * OMEGA**2 * 1.0**3 / (3 * 1e5)), rows=[], coarse=[])
    t_all = time.perf_counter()
    for integ, rho in runs:
        r = run(model, params, ids, integ, rho, steps, save_every)
        res["rows"].append(r)
        print(line(r), flush=True)
    print(f"coarse: {COARSE_STEPS_PER_REV} steps per revolution, 100 steps", flush=True)
    for integ, rho in (("ms", 1.0), ("galpha", 1.0), ("ms", 0.6), ("ms", 0.0)):
        r = run(model, params, ids, integ, rho, 100, 2, COARSE_STEPS_PER_REV, repeat=False)
        res["coarse"].append(r)
        print(line(r), flush=True)
    res["meta"]["total_wall_s"] = time.perf_counter() - t_all
    os.makedirs(a.out, exist_ok=True)
    path = os.path.join(a.out, "stress_rotor_drift" + ("_quick" if a.quick else "") + ".json")
    with open(path, "w") as fh:
        json.dump(res, fh, indent=1)
    print(f"linear-theory elongation {res['meta']['linear_elongation_m']:.3e} m; wrote {os.path.normpath(path)}"
          f" ({res['meta']['total_wall_s']:.0f} s)")


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
