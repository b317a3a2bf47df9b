"""PyElastica side of the peer benchmarks (P3 dynamic cantilever), one case per call.

Run with the PEER virtual environment (not the jfvbeam one)::

    /work/peers_venv/bin/python benchmarks/peers/elastica_problems.py '{"problem": "P3", "N": 32, "dt": 2e-5}'

Prints ONE JSON line on stdout (prefixed ``RESULT``): the tip history ``t``, ``uy``
(sampled every ``out_dt`` = 0.01 s), the wall and CPU (process) time of the time loop, and
the setup time (rod + simulator + ``finalize``) apart.  PyElastica's kernels are numba
functions compiled on their first call, so the FIRST time step is timed apart
(``first_step_s``: numba compilation + one step); ``run_s`` / ``cpu_s`` are the remaining
steps scaled by ``n / (n - 1)``, i.e. the cost of the whole loop without compilation.

Model: ``CosseratRod.straight_rod`` (N elements, N + 1 nodes, along x, normal z, so the
load along y bends it about the rod's d1 axis); a circular section of radius r = 0.02 m
with density 1 / (pi r^2) gives m = 1 kg/m, rho I = m r^2 / 4 = 1e-4 kg m and polar
2e-4 kg m exactly.  The stiffness matrices are then overwritten with the problem's values
(shear/stretch diag(GA, GA, EA), bend/twist diag(EI, EI, GJ)), so PyElastica's shear
correction 27/28 does not enter.  Clamp: ``OneEndFixedBC`` (node 0 and element 0's
directors).  Load: a constant force on the last node from t = 0 (a step load from rest;
``EndpointForces`` ramps, so a small ``NoForces`` subclass is used).  No damping.  Time
stepper: ``PositionVerlet`` (explicit, symplectic) at the given dt, which must be below the
stability limit (about 5e-5 s at N = 32 here).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

warnings.filterwarnings("ignore")
import elastica as ea  # noqa: E402

P3 = dict(L=1.0, m=1.0, EA=1e5, GA=5e4, EI=10.0, GJ=10.0, rhoI=1e-4, F=5.0)


class _Sim(ea.BaseSystemCollection, ea.Constraints, ea.Forcing, ea.CallBacks):
    pass


class TipStepForce(ea.NoForces):
    """Constant force on the last node, from t = 0."""

    def __init__(self, force):
        super().__init__()
        self.force = np.asarray(force, dtype=np.float64)

    def apply_forces(self, system, time=np.float64(0.0)):
        system.external_forces[:, -1] += self.force


class TipRecorder(ea.CallBackBaseClass):
    def __init__(self, every, store):
        super().__init__()
        self.every, self.store = every, store

    def make_callback(self, system, time, current_step):
        if current_step % self.every == 0:
            self.store["t"].append(float(time))
            self.store["uy"].append(float(system.position_collection[1, -1]))


def run_p3(case):
    c = P3
    N, dt = int(case.get("N", 32)), float(case.get("dt", 2e-5))
    t_end, out_dt = float(case.get("t_end", 1.0)), float(case.get("out_dt", 0.01))
    steps = int(round(t_end / dt))
    every = max(1, int(round(out_dt / dt)))
    t0 = time.perf_counter()
    r = 0.02
    A, I = np.pi * r**2, np.pi * r**4 / 4
    sim = _Sim()
    rod = ea.CosseratRod.straight_rod(N, np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]), c["L"], r,
                                      c["m"] / A, youngs_modulus=c["EI"] / I, shear_modulus=c["GJ"] / (2 * I))
    rod.shear_matrix[...] = np.diag([c["GA"], c["GA"], c["EA"]])[:, :, None]
    rod.bend_matrix[...] = np.diag([c["EI"], c["EI"], c["GJ"]])[:, :, None]
    sim.append(rod)
    sim.constrain(rod).using(ea.OneEndFixedBC, constrained_position_idx=(0,), constrained_director_idx=(0,))
    sim.add_forcing_to(rod).using(TipStepForce, force=(0.0, c["F"], 0.0))
    store = {"t": [], "uy": []}
    sim.collect_diagnostics(rod).using(TipRecorder, every=every, store=store)
    sim.finalize()
    stepper = ea.PositionVerlet()
    setup = time.perf_counter() - t0
    mass_check = dict(mass_per_length=float(rod.mass.sum() / c["L"]),
                      rhoI_bend=float(rod.mass_second_moment_of_inertia[0, 0, 0] / rod.rest_lengths[0]),
                      rhoJ_polar=float(rod.mass_second_moment_of_inertia[2, 2, 0] / rod.rest_lengths[0]))
    # the first step compiles the numba kernels: timed apart
    w, cpu = time.perf_counter(), time.process_time()
    t = np.float64(0.0)
    t = stepper.step(sim, t, np.float64(dt))
    first_w, first_cpu = time.perf_counter() - w, time.process_time() - cpu
    w, cpu = time.perf_counter(), time.process_time()
    ok = True
    for _ in range(steps - 1):
        t = stepper.step(sim, t, np.float64(dt))
    w, cpu = time.perf_counter() - w, time.process_time() - cpu
    if not np.all(np.isfinite(rod.position_collection)):
        ok = False
    scale = steps / max(steps - 1, 1)
    tt, uy = np.asarray(store["t"]), np.asarray(store["uy"])
    uy = uy - uy[0] if len(uy) else uy
    return dict(ok=ok and bool(np.all(np.isfinite(uy))), t=tt.tolist(), uy=uy.tolist(), setup_s=setup,
                first_step_s=first_w, first_step_cpu_s=first_cpu, run_s=w * scale, cpu_s=cpu * scale,
                steps=steps, t_last=float(t), mass_check=mass_check)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    case = json.loads(argv[0]) if argv else {}
    t0 = time.perf_counter()
    res = {"P3": run_p3}[case.get("problem", "P3")](case)
    res.update(code="PyElastica", element="CosseratRod (straight_rod)", integrator="PositionVerlet (explicit)",
               version=getattr(ea, "__version__", None) or _version(), case=case, total_s=time.perf_counter() - t0)
    print("RESULT " + json.dumps(res), flush=True)


def _version():
    try:
        from importlib.metadata import version

        return version("pyelastica")
    except Exception:
        return "?"


if __name__ == "__main__":
    main()
