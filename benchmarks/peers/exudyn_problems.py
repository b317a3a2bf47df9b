"""Exudyn side of the peer benchmarks (P1 static cantilever, P3 dynamic cantilever, P4 spinning blade).

Run with the PEER virtual environment (not the jfvbeam one), one case per call::

    /work/peers_venv/bin/python benchmarks/peers/exudyn_problems.py '{"problem": "P3", "N": 16, "dt": 1e-3}'
    /work/peers_venv/bin/python benchmarks/peers/exudyn_problems.py '{"problem": "P1", "N": 4}'

The case is a JSON object (the first command-line argument).  The script prints ONE JSON
line on stdout (prefixed ``RESULT``): the inputs of the error measure (P1: the tip
deflection; P3: the tip history ``t``, ``uy`` sampled every 0.01 s; P4: the hub-frame tip
displacement ``ur`` (radial) and ``ut`` (lead-lag) every 0.01 s), the wall and CPU
(process) time of the solve, and the setup time (model building + ``mbs.Assemble``) apart.

Model: Exudyn's 2D geometrically exact (Simo / Reissner) shear-deformable beam
``ObjectBeamGeometricallyExact2D`` (two ``NodeRigidBody2D`` nodes per element, linear
interpolation); P1 and P3 are planar (beam along x, load along y).  The root node's three
coordinates are fixed by ``CoordinateConstraint`` objects to a ground node; the tip load
is a ``Force`` on a ``MarkerNodeRigid`` of the tip node (constant from t = 0: a step load
from rest).  P3 uses Exudyn's implicit generalised-alpha (``SolveDynamic``, default
``spectralRadius`` overridden by ``rho_inf``), Exudyn's default modified Newton, and the
sparse linear solver (``EigenSparse``) unless the case says ``"solver": "dense"``.

Case keys (defaults in brackets): problem ("P3"), N (16), dt (1e-3, P3), rho_inf (0.6, P3),
t_end (1.0, P3), out_dt (0.01, P3), dim (2: the 2D element; 3: Exudyn's 3D geometrically exact
beam ``ObjectBeamGeometricallyExact`` with Euler-parameter nodes and GJ = EI, polar rho J = 2 rho I), solver ("sparse"), repeats (1: the solve is repeated on a
freshly built model and the median time is reported), rel_tol / abs_tol (Newton tolerances;
see ``P1_TOL`` for P1's).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import json  # noqa: E402
import warnings  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

warnings.filterwarnings("ignore", category=DeprecationWarning)
import exudyn as exu  # noqa: E402
from exudyn.itemInterface import (  # noqa: E402
    CoordinateConstraint,
    Force,
    GenericJoint,
    MarkerNodeCoordinate,
    MarkerNodeRigid,
    NodePointGround,
    NodeRigidBody2D,
    NodeRigidBodyEP,
    ObjectBeamGeometricallyExact,
    ObjectBeamGeometricallyExact2D,
    SensorNode,
)

P1 = dict(L=1.0, EA=1e8, GA=1e7, EI=1e4, P=1.0)
P3 = dict(L=1.0, m=1.0, EA=1e5, GA=5e4, EI=10.0, rhoI=1e-4, F=5.0)
# Exudyn's default static Newton tolerances (relative 1e-8, absolute 1e-10) fail on P1 for N >= 2:
# with EA = 1e8 the residual does not get below its round-off floor.  P1 uses these instead (the
# tip deflection is 3.3e-5 m; with relative 1e-6 N = 64 still failed; the converged tip deflections
# agree with those of relative 1e-6 and 1e-4 to all printed digits).
P1_TOL = dict(rel_tol=1e-5, abs_tol=1e-6)


def build_cantilever(N, L, EA, GA, EI, m, rhoI, force_y, root_angle=None):
    """Clamped-free straight beam along x with N elements and a tip force along y.

    ``root_angle``: a function t -> angle (rad) imposed on the root node's rotation coordinate
    (P4: the beam clamped to a driven hub at the origin), through the constraint's
    ``offsetUserFunction``; None: a fixed clamp."""
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    le = L / N
    nodes = [mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[le * i, 0.0, 0.0], initialCoordinates=[0.0, 0.0, 0.0],
                                         initialVelocities=[0.0, 0.0, 0.0])) for i in range(N + 1)]
    for i in range(N):
        mbs.AddObject(ObjectBeamGeometricallyExact2D(
            nodeNumbers=[nodes[i], nodes[i + 1]], physicsLength=le, physicsMassPerLength=m,
            physicsCrossSectionInertia=rhoI, physicsBendingStiffness=EI, physicsAxialStiffness=EA,
            physicsShearStiffness=GA))
    ground = mbs.AddNode(NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    mg = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))
    for k in range(3):  # x, y, rotation of the root node
        mk = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=k))
        if k == 2 and root_angle is not None:
            mbs.AddObject(CoordinateConstraint(markerNumbers=[mg, mk],
                                               offsetUserFunction=lambda mbs_, t, item, off: root_angle(t)))
        else:
            mbs.AddObject(CoordinateConstraint(markerNumbers=[mg, mk]))
    if force_y:
        tip = mbs.AddMarker(MarkerNodeRigid(nodeNumber=nodes[-1]))
        mbs.AddLoad(Force(markerNumber=tip, loadVector=[0.0, force_y, 0.0]))
    return SC, mbs, nodes


def build_cantilever_3d(N, L, EA, GA, EI, GJ, m, rhoI, force_y):
    """The same cantilever with Exudyn's 3D geometrically exact beam (``ObjectBeamGeometricallyExact``,
    2 nodes, Euler-parameter rigid-body nodes ``NodeRigidBodyEP``), root clamped by a ``GenericJoint``
    (all six relative coordinates fixed) to a ground node."""
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    le = L / N
    sec = exu.BeamSection()
    sec.stiffnessMatrix = np.diag([EA, GA, GA, GJ, EI, EI])
    sec.inertia = np.diag([2.0 * rhoI, rhoI, rhoI])  # polar, bending, bending (kg m)
    sec.massPerLength = m
    ep0 = [1.0, 0.0, 0.0, 0.0]
    nodes = [mbs.AddNode(NodeRigidBodyEP(referenceCoordinates=[le * i, 0.0, 0.0] + ep0)) for i in range(N + 1)]
    for i in range(N):
        mbs.AddObject(ObjectBeamGeometricallyExact(nodeNumbers=[nodes[i], nodes[i + 1]], physicsLength=le,
                                                   sectionData=sec))
    ground = mbs.AddNode(NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    mbs.AddObject(GenericJoint(markerNumbers=[mbs.AddMarker(MarkerNodeRigid(nodeNumber=ground)),
                                              mbs.AddMarker(MarkerNodeRigid(nodeNumber=nodes[0]))]))
    tip = mbs.AddMarker(MarkerNodeRigid(nodeNumber=nodes[-1]))
    mbs.AddLoad(Force(markerNumber=tip, loadVector=[0.0, force_y, 0.0]))
    return SC, mbs, nodes


def build(case, c, m, rhoI, force):
    if int(case.get("dim", 2)) == 3:
        return build_cantilever_3d(int(case["N"]), c["L"], c["EA"], c["GA"], c["EI"], c["EI"], m, rhoI, force)
    return build_cantilever(int(case["N"]), c["L"], c["EA"], c["GA"], c["EI"], m, rhoI, force)


def settings(case, static):
    s = exu.SimulationSettings()
    s.solutionSettings.writeSolutionToFile = False
    s.displayComputationTime = False
    s.displayStatistics = False
    s.parallel.numberOfThreads = 1
    solver = exu.LinearSolverType.EigenSparse if case.get("solver", "sparse") == "sparse" else exu.LinearSolverType.EXUdense
    try:
        s.linearSolver.solverType = solver
    except AttributeError:  # older Exudyn
        s.linearSolverType = solver
    newton = s.staticSolver.newton if static else s.timeIntegration.newton
    if "rel_tol" in case:
        newton.relativeTolerance = float(case["rel_tol"])
    if "abs_tol" in case:
        newton.absoluteTolerance = float(case["abs_tol"])
    if static:
        s.staticSolver.verboseMode = 0
        s.staticSolver.numberOfLoadSteps = int(case.get("load_steps", 1))
    else:
        s.timeIntegration.verboseMode = 0
    return s


def tol_used(s, static):
    n = s.staticSolver.newton if static else s.timeIntegration.newton
    return dict(relativeTolerance=n.relativeTolerance, absoluteTolerance=n.absoluteTolerance,
                useModifiedNewton=bool(n.useModifiedNewton))


def run_p1(case):
    c = P1
    case = dict(P1_TOL, **case)
    N = int(case.get("N", 4))
    out = []
    for _ in range(int(case.get("repeats", 3))):
        t0 = time.perf_counter()
        SC, mbs, nodes = build(dict(case, N=N), c, 1.0, 1e-4, c["P"])
        mbs.Assemble()
        setup = time.perf_counter() - t0
        s = settings(case, static=True)
        w, cpu = time.perf_counter(), time.process_time()
        ok = exu.SolveStatic(mbs, s)
        w, cpu = time.perf_counter() - w, time.process_time() - cpu
        u = mbs.GetNodeOutput(nodes[-1], exu.OutputVariableType.Displacement)
        out.append(dict(ok=bool(ok), tip_uy=float(u[1]), tip_ux=float(u[0]), setup_s=setup, run_s=w, cpu_s=cpu))
    r = dict(out[len(out) // 2])
    r.update(run_s=float(np.median([o["run_s"] for o in out])), cpu_s=float(np.median([o["cpu_s"] for o in out])),
             repeats=len(out), ok=all(o["ok"] for o in out), newton=tol_used(s, True))
    return r


def run_p3(case):
    c = P3
    N, dt = int(case.get("N", 16)), float(case.get("dt", 1e-3))
    t_end, out_dt, rho = float(case.get("t_end", 1.0)), float(case.get("out_dt", 0.01)), float(case.get("rho_inf", 0.6))
    steps = int(round(t_end / dt))
    runs = []
    for _ in range(int(case.get("repeats", 1))):
        t0 = time.perf_counter()
        SC, mbs, nodes = build(dict(case, N=N), c, c["m"], c["rhoI"], c["F"])
        sens = mbs.AddSensor(SensorNode(nodeNumber=nodes[-1], storeInternal=True, writeToFile=False,
                                        outputVariableType=exu.OutputVariableType.Displacement))
        mbs.Assemble()
        setup = time.perf_counter() - t0
        s = settings(case, static=False)
        s.timeIntegration.numberOfSteps = steps
        s.timeIntegration.endTime = t_end
        s.timeIntegration.generalizedAlpha.spectralRadius = rho
        try:
            s.solution.sensors.writePeriod = out_dt
        except AttributeError:
            s.solutionSettings.sensorsWritePeriod = out_dt
        w, cpu = time.perf_counter(), time.process_time()
        ok = exu.SolveDynamic(mbs, s, solverType=exu.DynamicSolverType.GeneralizedAlpha)
        w, cpu = time.perf_counter() - w, time.process_time() - cpu
        data = np.asarray(mbs.GetSensorStoredData(sens))  # columns: t, ux, uy, uz
        runs.append(dict(ok=bool(ok), t=data[:, 0], uy=data[:, 2], setup_s=setup, run_s=w, cpu_s=cpu))
    k = int(np.argsort([r["run_s"] for r in runs])[len(runs) // 2])
    r = runs[k]
    return dict(ok=all(x["ok"] for x in runs), t=r["t"].tolist(), uy=r["uy"].tolist(), setup_s=r["setup_s"],
                run_s=float(np.median([x["run_s"] for x in runs])), cpu_s=float(np.median([x["cpu_s"] for x in runs])),
                repeats=len(runs), steps=steps, newton=tol_used(s, False),
                t_last=float(r["t"][-1]) if len(r["t"]) else None)


P4 = dict(P3, F=0.0, omega=20.0, t_spin=2.0, revolutions=100)


def hub_angle(t, omega=20.0, T=2.0):
    """Integral of the cosine spin-up omega (1 - cos(pi t / T)) / 2 (t < T), then omega."""
    s = min(t, T)
    return 0.5 * omega * (s - T / np.pi * np.sin(np.pi * s / T)) + omega * max(t - T, 0.0)


def run_p4(case):
    """P4: the P3 beam clamped to a hub at the origin turning about z; cosine spin-up 0 -> 20 rad/s
    over 2 s, then 100 revolutions, no load (2D element only)."""
    c = P4
    N, dt = int(case.get("N", 16)), float(case.get("dt", 1e-3))
    om, T = c["omega"], c["t_spin"]
    n_rev = float(case.get("revolutions", c["revolutions"]))
    t_end = T + n_rev * 2 * np.pi / om
    steps = int(round(t_end / dt))
    t_end = steps * dt
    out_dt = float(case.get("out_dt", 0.01))
    t0 = time.perf_counter()
    SC, mbs, nodes = build_cantilever(N, c["L"], c["EA"], c["GA"], c["EI"], c["m"], c["rhoI"], 0.0,
                                      root_angle=lambda t: hub_angle(t, om, T))
    sens = mbs.AddSensor(SensorNode(nodeNumber=nodes[-1], storeInternal=True, writeToFile=False,
                                    outputVariableType=exu.OutputVariableType.Position))
    mbs.Assemble()
    setup = time.perf_counter() - t0
    s = settings(case, static=False)
    s.timeIntegration.numberOfSteps = steps
    s.timeIntegration.endTime = t_end
    s.timeIntegration.generalizedAlpha.spectralRadius = float(case.get("rho_inf", 0.6))
    try:
        s.solution.sensors.writePeriod = out_dt
    except AttributeError:
        s.solutionSettings.sensorsWritePeriod = out_dt
    w, cpu = time.perf_counter(), time.process_time()
    ok = exu.SolveDynamic(mbs, s, solverType=exu.DynamicSolverType.GeneralizedAlpha)
    w, cpu = time.perf_counter() - w, time.process_time() - cpu
    d = np.asarray(mbs.GetSensorStoredData(sens))  # t, x, y, z of the tip
    t = d[:, 0]
    th = np.array([hub_angle(x, om, T) for x in t])
    ur = d[:, 1] * np.cos(th) + d[:, 2] * np.sin(th) - c["L"]  # hub-frame radial tip displacement
    ut = -d[:, 1] * np.sin(th) + d[:, 2] * np.cos(th)  # hub-frame lead-lag tip displacement
    return dict(ok=bool(ok) and bool(np.all(np.isfinite(d))), t=t.tolist(), ur=ur.tolist(), ut=ut.tolist(),
                setup_s=setup, run_s=w, cpu_s=cpu, steps=steps, t_end=t_end, repeats=1, newton=tol_used(s, False),
                t_last=float(t[-1]) if len(t) else None)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    case = json.loads(argv[0]) if argv else {}
    prob = case.get("problem", "P3")
    t0 = time.perf_counter()
    res = {"P1": run_p1, "P3": run_p3, "P4": run_p4}[prob](case)
    dim = int(case.get("dim", 2))
    res.update(code=f"Exudyn {dim}D", version=exu.__version__,
               element=("ObjectBeamGeometricallyExact2D (2-node, NodeRigidBody2D)" if dim == 2 else
                        "ObjectBeamGeometricallyExact (3D, 2-node, NodeRigidBodyEP)"),
               case=case, total_s=time.perf_counter() - t0,
               solver=("EigenSparse" if case.get("solver", "sparse") == "sparse" else "EXUdense"))
    if prob in ("P3", "P4"):
        res["integrator"] = f"generalised-alpha rho_inf={case.get('rho_inf', 0.6)}"
    print("RESULT " + json.dumps(res), flush=True)


if __name__ == "__main__":
    main()
