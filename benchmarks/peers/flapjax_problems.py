"""flapjax side of the peer benchmarks (P1 static cantilever, P3 dynamic cantilever), one case per call.

Run with the flapjax virtual environment (Python >= 3.12; not the jfvbeam one, not the
Exudyn / PyElastica one)::

    /work/flapjax_venv/bin/python benchmarks/peers/flapjax_problems.py '{"problem": "P1", "N": 4}'
    /work/flapjax_venv/bin/python benchmarks/peers/flapjax_problems.py '{"problem": "P3", "N": 8, "dt": 1e-3}'

The case is a JSON object (the first command-line argument).  The script prints ONE JSON
line on stdout (prefixed ``RESULT``): the inputs of the error measure (P1: the tip
deflection ``tip_uy``; P3: the tip history ``t``, ``uy`` sampled every ``out_dt`` = 0.01 s),
the wall and CPU (process) time of the solve, and the setup time (building the
``BeamStructure`` + ``set_design_variables``) apart.

Model: ``flapjax.structure.BeamStructure``, flapjax's geometrically exact SE(3) beam (2-node
elements, the strain constant over an element: the nodal frames are interpolated by the
SE(3) exponential of the relative configuration), N elements and N + 1 nodes along x,
``y_vector`` (0, 1, 0), cross-section stiffness ``k_cs = diag(EA, GA, GA, GJ, EI, EI)``
(axial, the two shears, torsion, the two bendings) and, for P3, mass ``m_cs = diag(m, m, m,
rho J, rho I, rho I)`` per unit length (consistent element mass matrix, Gauss-Lobatto
integrated).  Clamp: the six degrees of freedom of node 0 prescribed (``prescribed_dofs``
0..5).  Load: a dead force (global direction y) on the tip node; in P3 the same force at
every time step from t = 0 (a step load from rest, the reference configuration with zero
velocity and acceleration as the initial state, flapjax's default).  Statics: Newton
(``static_solve``, one load step).  Dynamics: ``dynamic_solve``, flapjax's Lie-group
generalised-alpha (Chung-Hulbert parameters from the spectral radius ``rho_inf``, 0.6 here;
full Newton with the tangent rebuilt every iteration, dense ``jnp.linalg.solve``).  Newton
tolerances: flapjax's defaults (``DEFAULT_STRUCT_CONVERGENCE_SETTINGS``: at most 25
iterations, converged when ANY of relative displacement 1e-5, absolute displacement 1e-7,
relative force 1e-6, absolute force 1e-8 is met); a case can override them (``rel_disp_tol``,
``abs_disp_tol``, ``rel_force_tol``, ``abs_force_tol``, ``max_n_iter``).  No damping.

Timing: flapjax's solvers are JAX loops (``fori_loop`` / ``while_loop``) that are traced and
compiled on every call unless wrapped in ``jax.jit``; the solve is wrapped in ``jax.jit``
(returning only the tip results), the FIRST call (tracing + XLA compilation + one solve) is
timed apart (``first_call_s``), and ``run_s`` / ``cpu_s`` are the median wall / process
CPU time of ``repeats`` further calls (P1: 5, P3: 1 by default); ``compile_s`` = first call
- run.  Single-threaded: ``--xla_cpu_multi_thread_eigen=false`` (added to ``XLA_FLAGS``) and
``OPENBLAS_NUM_THREADS=1`` etc. before jax is imported (``bench_peers.py`` also pins the
process to one core), float64 (flapjax enables ``jax_enable_x64`` itself on import; set here too).

Case keys (defaults in brackets): problem ("P3"), N (16), dt (1e-3, P3), rho_inf (0.6, P3),
t_end (1.0, P3), out_dt (0.01, P3), repeats (5 for P1, 1 for P3), the tolerances above.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
if "xla_cpu_multi_thread_eigen" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_cpu_multi_thread_eigen=false").strip()

import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

warnings.filterwarnings("ignore")
import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402

import flapjax  # noqa: E402,F401  (enables x64 too)
from flapjax.structure import BeamStructure  # noqa: E402
from flapjax.structure.beam import DEFAULT_STRUCT_CONVERGENCE_SETTINGS  # noqa: E402
from flapjax.utils.data_structures import ConvergenceSettings  # noqa: E402
from flapjax.utils.print_utils import set_verbosity  # noqa: E402

set_verbosity("silent")  # flapjax prints convergence tables by default

P1 = dict(L=1.0, EA=1e8, GA=1e7, EI=1e4, GJ=1e4, P=1.0)
P3 = dict(L=1.0, m=1.0, EA=1e5, GA=5e4, EI=10.0, GJ=10.0, rhoI=1e-4, rhoJ=2e-4, F=5.0)
TOL_KEYS = ("max_n_iter", "rel_disp_tol", "abs_disp_tol", "rel_force_tol", "abs_force_tol")


def convergence_settings(case):
    d = {k: getattr(DEFAULT_STRUCT_CONVERGENCE_SETTINGS, k) for k in TOL_KEYS}
    for k in TOL_KEYS:
        if k in case:
            d[k] = None if case[k] is None else (int(case[k]) if k == "max_n_iter" else float(case[k]))
    return ConvergenceSettings(**d), d


def build_cantilever(N, c, mass, case, rho_inf=0.9):
    """Clamped-free straight beam along x (N elements, N + 1 nodes), the tip force along y.

    Returns the structure, the (N + 1, 6) dead-force array and the convergence settings used."""
    n = N + 1
    conn = jnp.stack([jnp.arange(N), jnp.arange(1, N + 1)], axis=1)
    coords = jnp.zeros((n, 3)).at[:, 0].set(jnp.linspace(0.0, c["L"], n))
    conv, conv_d = convergence_settings(case)
    s = BeamStructure(num_nodes=n, connectivity=conn, y_vector=jnp.array([0.0, 1.0, 0.0]), spectral_radius=rho_inf,
                      struct_convergence_settings=conv)
    k_cs = jnp.diag(jnp.array([c["EA"], c["GA"], c["GA"], c["GJ"], c["EI"], c["EI"]]))
    m_cs = None
    if mass:
        m_cs = jnp.diag(jnp.array([c["m"], c["m"], c["m"], c["rhoJ"], c["rhoI"], c["rhoI"]]))
    s.set_design_variables(coords, k_cs, m_cs)
    f = jnp.zeros((n, 6)).at[-1, 1].set(c["P"] if "P" in c else c["F"])
    return s, f, conv_d


CLAMP = tuple(range(6))  # the six dofs of node 0


def timed(fn, arg, repeats):
    """First call apart (trace + compile + one solve), then the median of ``repeats`` calls."""
    w, cpu = time.perf_counter(), time.process_time()
    out = jax.block_until_ready(fn(arg))
    first_w, first_cpu = time.perf_counter() - w, time.process_time() - cpu
    ws, cs = [], []
    for _ in range(repeats):
        w, cpu = time.perf_counter(), time.process_time()
        out = jax.block_until_ready(fn(arg))
        ws.append(time.perf_counter() - w)
        cs.append(time.process_time() - cpu)
    return out, first_w, first_cpu, float(np.median(ws)), float(np.median(cs))


def run_p1(case):
    c = P1
    N = int(case.get("N", 4))
    t0 = time.perf_counter()
    s, f, conv = build_cantilever(N, c, False, case)
    setup = time.perf_counter() - t0

    @jax.jit
    def solve(f_dead):
        r = s.static_solve(prescribed_dofs=CLAMP, f_ext_dead=f_dead, print_header=False,
                           postprocess_constraints=False)
        return r.hg[-1, :3, 3] - s.hg0[-1, :3, 3]

    u, first_w, first_cpu, w, cpu = timed(solve, f, int(case.get("repeats", 5)))
    u = np.asarray(u)
    return dict(ok=bool(np.all(np.isfinite(u))), tip_uy=float(u[1]), tip_ux=float(u[0]), setup_s=setup,
                first_call_s=first_w, first_call_cpu_s=first_cpu, compile_s=first_w - w, run_s=w, cpu_s=cpu,
                repeats=int(case.get("repeats", 5)), newton=conv)


def run_p3(case):
    c = P3
    N, dt = int(case.get("N", 16)), float(case.get("dt", 1e-3))
    t_end, out_dt, rho = float(case.get("t_end", 1.0)), float(case.get("out_dt", 0.01)), float(case.get("rho_inf", 0.6))
    steps = int(round(t_end / dt))
    every = max(1, int(round(out_dt / dt)))
    t0 = time.perf_counter()
    s, f, conv = build_cantilever(N, c, True, case, rho_inf=rho)
    setup = time.perf_counter() - t0

    @jax.jit
    def solve(f_dead):
        # n_tstep includes t = 0 (the initial state): steps + 1 entries, t_k = k dt
        r = s.dynamic_solve(init_state=None, n_tstep=steps + 1, dt=dt, prescribed_dofs=CLAMP, f_ext_dead=f_dead)
        return r.hg[::every, -1, :3, 3] - s.hg0[None, -1, :3, 3], jnp.any(~jnp.isfinite(r.hg))

    (u, bad), first_w, first_cpu, w, cpu = timed(solve, f, int(case.get("repeats", 1)))
    u = np.asarray(u)
    tt = np.arange(u.shape[0]) * every * dt
    ok = not bool(bad) and bool(np.all(np.isfinite(u)))
    return dict(ok=ok, t=tt.tolist(), uy=u[:, 1].tolist(), setup_s=setup, first_call_s=first_w,
                first_call_cpu_s=first_cpu, compile_s=first_w - w, run_s=w, cpu_s=cpu,
                repeats=int(case.get("repeats", 1)), steps=steps, newton=conv, t_last=float(steps * dt))


def _versions():
    from importlib.metadata import version

    out = {}
    for k in ("flapjax", "jax", "jaxlib", "numpy", "equinox"):
        try:
            out[k] = version(k)
        except Exception:
            out[k] = "?"
    return out


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    case = json.loads(argv[0]) if argv else {}
    prob = case.get("problem", "P3")
    t0 = time.perf_counter()
    res = {"P1": run_p1, "P3": run_p3}[prob](case)
    v = _versions()
    res.update(code="flapjax", version=v["flapjax"], versions=v,
               element="BeamStructure (SE(3) geometrically exact, 2-node)", case=case,
               total_s=time.perf_counter() - t0, solver="dense jnp.linalg.solve, full Newton")
    if prob == "P3":
        res["integrator"] = f"Lie-group generalised-alpha rho_inf={case.get('rho_inf', 0.6)}"
    print("RESULT " + json.dumps(res), flush=True)


if __name__ == "__main__":
    main()
