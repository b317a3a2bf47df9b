"""One switch of the time loop, side by side in one process
(``python benchmarks/probes/step_ab.py SWITCH [Ns] [rounds] [problems]``, default N = 4,16,
4 rounds, problems P5,P6): CPU ms per step on one core, best of ``rounds`` runs
interleaved between the switch's old and new setting.  Switches (read when the loop is
traced; each variant is traced with its own model, so one process holds both programs):

* ``element_last``: ``dynamic.STEP_BATCHED_MIN_ELEMENTS`` 64 (the per-element beam kernel
  below 64 beams) / 1 (the element-last kernel at every size; 2026-12-18, session 9);
* ``fused``: ``small.FUSED`` False (kinematics, rigid-body inertia and joints with ``@``
  products) / True (broadcast multiply-adds that XLA fuses; session 10);
* ``reduce``: ``small.REDUCE`` False (fused products unrolled into multiply-adds) / True
  (one broadcast multiply and a sum per product; session 15);
* ``beam_reduce``: the same for the element-last beam kernel alone
  (``beam3_batched.REDUCE_BELOW`` 0 / at every size);
* ``select_cond``: ``dynamic.SELECT_BY_COND`` False (a select per carry array to keep a
  converged step or the failed attempt) / True (one ``lax.cond``; session 11);
* ``newton_tol``: ``simulate``'s Newton tolerances (``rtol`` and ``xtol``) 1e-10 (the
  default until session 10) / 1e-8 (the default since);
* ``pivots``: ``jfvbeam.dense``'s LU with ``jax.scipy.linalg``'s pivots (each solve turns
  them into a permutation with an n-iteration loop) / with the permutation (session 12);
* ``inverse_blocks``: ``banded.INVERSE_BLOCKS`` False (the diagonal blocks' LU and
  permutation) / True (their inverses: the forward sweep is products only; session 12);
* ``banded_from``: ``banded.AUTO_MIN_UNKNOWNS_REUSED`` 120 / 48 (the time loop's banded
  path from 48 free unknowns; session 12);
* ``rotate``: ``dynamic.ROTATE_KEPT_FACTORS`` False / True (kept factors applied
  co-rotated with the nodes; session 12);
* ``keep_jacobian``: session 10's default Newton (``jacobian_reuse=4``, a fresh
  factorisation at each step's first iteration) / ``simulate``'s default since session 11
  (``keep_across_steps=True``: the factorisation carried from step to step;
  ``jacobian_reuse`` 12 in session 11, 30 since session 13).

Problems: P5 and P6 of ``bench_dynamics``, P6c (P6 with consistent beam inertia), P3 (the
step-loaded cantilever, consistent inertia, generalised-alpha at dt = 2e-3: bench_peers'
point), P3l (P3 with lumped inertia, ms at dt = 1e-3: bench_peers' robust points), P4 (bench_peers' spinning blade, 2.5 s: the spin-up and one revolution).  ``dz`` is
the largest difference of the trajectories (m), ``its`` the Newton iterations per step,
``Jacobians`` the Jacobians (and factorisations) per step."""
import inspect
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import _bench_env  # noqa: E402,F401  (one core, settings of the benchmarks)

os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
import numpy as np  # noqa: E402
from against_commit import PROBLEMS  # noqa: E402
from bench_dynamics import fresh  # noqa: E402

import jax.scipy.linalg as jsl  # noqa: E402

import jfvbeam as jf  # noqa: E402
from jfvbeam import banded, dense, small  # noqa: E402
from jfvbeam.elements import beam3_batched  # noqa: E402
from jfvbeam.analyses import dynamic  # noqa: E402

_tol = lambda t: jf.NewtonOptions(rtol=t, xtol=t, max_iter=25, jacobian_reuse=4)  # noqa: E731
SWITCHES = {"element_last": (dynamic, "STEP_BATCHED_MIN_ELEMENTS", (64, 1)),
            "fused": (small, "FUSED", (False, True)),
            "reduce": (small, "REDUCE", (False, True)),
            "beam_reduce": (beam3_batched, "REDUCE_BELOW", (0, 10**9)),
            "select_cond": (dynamic, "SELECT_BY_COND", (False, True)),
            "pivots": (dense, ("lu_factor", "lu_solve"), ((jsl.lu_factor, jsl.lu_solve), (dense.lu_factor, dense.lu_solve))),
            "inverse_blocks": (banded, "INVERSE_BLOCKS", (False, True)),
            "banded_from": (banded, "AUTO_MIN_UNKNOWNS_REUSED", (120, 48)),
            "rotate": (dynamic, "ROTATE_KEPT_FACTORS", (False, True)),
            "newton_tol": (None, "newton_options", (_tol(1e-10), _tol(1e-8))),  # None: a simulate argument
            "keep_jacobian": (None, "newton_options", (_tol(1e-8), inspect.signature(jf.simulate).parameters[
                "newton_options"].default))}


def main(argv):
    module, name, variants = SWITCHES[argv[0]]
    Ns = [int(x) for x in (argv[1] if len(argv) > 1 else "4,16").split(",")]
    rounds = int(argv[2]) if len(argv) > 2 else 4
    problems = (argv[3] if len(argv) > 3 else "P5,P6").split(",")
    names = name if isinstance(name, tuple) else (name,)

    def setting(b):  # set the module attribute(s) of variant b
        for nm, v in zip(names, b if isinstance(name, tuple) else (b,)):
            setattr(module, nm, v)

    default = tuple(getattr(module, nm) for nm in names) if module else None
    if default is not None and not isinstance(name, tuple):
        default = default[0]
    label = (lambda b: f"{b.rtol:g}/{b.jacobian_reuse}{' kept' if b.keep_across_steps else ''}") if module is None \
        else (lambda b: "jax.scipy" if b[0] is jsl.lu_factor else "permutation") if isinstance(name, tuple) else str
    for N in Ns:
        for prob in problems:
            mk, t_end, dt, kind = PROBLEMS[prob]

            def run(m, p, b):
                kw = {name: b} if module is None else {}
                return jf.simulate(m, fresh(p), t_end, dt, integrator=kind, rho_inf=0.6, raise_on_failure=False, **kw)

            runs = {}
            for i, b in enumerate(variants):
                if module:
                    setting(b)
                model, params, _ = mk(N)
                t0 = time.perf_counter()
                sim = run(model, params, b)
                runs[i] = (model, params, time.perf_counter() - t0, sim)
            if module:
                setting(default)
            best = dict.fromkeys(runs, np.inf)
            for _ in range(rounds):
                for i, b in enumerate(variants):
                    t = time.process_time()
                    sim = run(*runs[i][:2], b)
                    best[i] = min(best[i], 1e3 * (time.process_time() - t) / int(sim.steps))
            ref = runs[0][3].position
            print(f"{prob} N={N:3d}: " + ", ".join(
                f"{argv[0]}={label(b)}: first call {runs[i][2]:.1f} s, {best[i]:.3f} ms/step, "
                f"its {float(np.sum(runs[i][3].iterations)) / int(runs[i][3].steps):.2f}, "
                f"Jacobians {runs[i][3].jacobians / int(runs[i][3].steps):.2f}, "
                f"dz {float(np.max(np.abs(runs[i][3].position - ref))):.1e}" for i, b in enumerate(variants))
                + f"; ratio {best[1] / best[0]:.2f}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
