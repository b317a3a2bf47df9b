"""Cost of one Newton iteration against model size: dense against block-tridiagonal solves.

One iteration = residual + element Jacobians (the beam's closed form: vmapped per element, or
the element-last kernel from ``assembly.BATCHED_MIN_ELEMENTS`` beams) + assembly +
factorisation + solve, jitted with the library's compiler options, at a deformed state of
the static problem.  Two topologies:

* chain: a clamped cantilever of N elements;
* tree: a clamped tower of N/4 elements carrying three branches of N/4 elements each, welded
  to its top by total joints (the shape of a rotor on a tower).

Every program is compiled first; then ``--rounds`` rounds (3) time every case in turn, best
of ``--repeats`` (5) calls each, and the best over the rounds counts, so that the machine's
drift enters every size alike (until session 29 the sizes were timed one after another).
Prints a table (compile time apart, best-of run times), the fitted log-log slope of the
banded iteration time over N >= 100, and the element residual + Jacobian time per element
(closed form, and ``jax.jacfwd`` of the residual side by side);
writes ``results/bench_scaling.json`` and ``results/bench_scaling.png``.

    python benchmarks/bench_scaling.py            # N = 10 ... 10^4 (a few minutes)
    python benchmarks/bench_scaling.py --quick    # N <= 1000
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("JFVBEAM_NO_CACHE", "1")  # compile times are real compilations

import jax
import jax.numpy as jnp
import numpy as np

import jfvbeam as jf
from jfvbeam import _config, assembly, banded
from jfvbeam.analyses import static
from jfvbeam.newton import solve_equilibrated
from jfvbeam.state import initial_state

HERE = os.path.dirname(os.path.abspath(__file__))
SEC = jf.Section.from_constants(2e7, 1e6, 1e6, 2e3, 3e3, 4e3)
DENSE_MAX = 3000  # free unknowns: the dense LU beyond this takes seconds per iteration


def chain(n):
    b = jf.ModelBuilder()
    ids = b.add_beam_line("c", (0, 0, 0), (10.0, 0, 0), n, SEC)
    b.add_clamp(ids[0])
    b.add_force(ids[-1], (0.0, 30.0, 80.0))
    return b.build()


def tree(n):
    m = max(1, n // 4)
    b = jf.ModelBuilder()
    t = b.add_beam_line("tower", (0, 0, 0), (0, 0, 10.0), m, SEC)
    b.add_clamp(t[0])
    for k in range(3):
        a = 2 * np.pi * k / 3
        br = b.add_beam_line(f"branch{k}", (0, 0, 10.0), (0, 10.0 * np.cos(a), 10.0 + 10.0 * np.sin(a)), m, SEC)
        b.add_joint(f"weld{k}", t[-1], br[0])
        b.add_force(br[-1], (20.0, 0.0, -10.0))
    return b.build()


def best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - t0)
    return min(times)


def compiled(model, params, solver):
    """The three measured programs (iteration, closed-form elements, jacfwd elements), each
    compiled once and called once: ``(calls, compile seconds, state)``."""
    plan = banded.choose(model, solver)
    st = initial_state(params)
    terms = static._terms(model, params, st, params.loads)
    free = model.free_dofs
    z = jnp.asarray(np.random.default_rng(0).normal(scale=1e-3, size=model.n_unknowns))

    def iteration(z):
        r, J, _ = assembly.residual_and_jacobian(terms, z, plan)
        if plan is None:
            return solve_equilibrated(J[jnp.ix_(free, free)], -r[free])
        return banded.solve_free(plan, banded.factor(J), -r[free])

    def elements(z):  # element residuals and Jacobians only (no scatter, no solve): closed form,
        t = terms[0]  # the path the assembly takes (element-last from BATCHED_MIN_ELEMENTS beams)
        if assembly.takes_batched_path(t):
            return assembly._batched_jacobian(t, z)[:2]
        return jax.vmap(t.jacobian)(z[t.idx], t.data)[:2]

    def elements_jacfwd(z):  # the same by forward-mode differentiation of the residual
        t = terms[0]
        f = lambda zl, d: t.kernel(zl, d)[0]  # noqa: E731
        return jax.vmap(jax.jacfwd(f))(z[t.idx], t.data)

    calls, out = {}, {}
    for name, fn in (("iteration", iteration), ("elements", elements), ("elements_jacfwd", elements_jacfwd)):
        jf_ = _config.jit(fn)  # the library's compiler options
        t0 = time.perf_counter()
        jax.block_until_ready(jf_(z))
        out[name + "_compile_s"] = time.perf_counter() - t0
        calls[name] = functools.partial(jf_, z)
    if plan is not None:
        out["levels"], out["block"] = plan.n_levels, plan.size
    return calls, out


def timed_rounds(cases, repeats, rounds):
    """Best-of-``repeats`` times of every case's programs, in ``rounds`` rounds that visit
    every case in turn (the machine's speed drifts by up to 2x within minutes: a slope from
    sizes timed one after another measures the drift too); the best over the rounds.  The
    element kernels alone are short (tens of ms): three times the calls."""
    best = [{} for _ in cases]
    for _ in range(rounds):
        for (calls, _), b in zip(cases, best):
            for name, call in calls.items():
                t = best_of(call, repeats if name == "iteration" else 3 * repeats)
                b[name + "_s"] = min(t, b.get(name + "_s", np.inf))
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=3, help="rounds over all cases (best of them)")
    args = ap.parse_args()
    sizes = [10, 30, 100, 300, 1000] + ([] if args.quick else [3000, 10000])
    specs, cases = [], []
    for topo, build in (("chain", chain), ("tree", tree)):
        for n in sizes:
            model, params = build(n)
            nf = len(model.free_dofs)
            for solver in ("dense", "banded"):
                if solver == "dense" and nf > DENSE_MAX:
                    continue
                specs.append(dict(topology=topo, N=model.n_beams, unknowns=nf, solver=solver))
                cases.append(compiled(model, params, solver))
                print(f"compiled {topo} N = {model.n_beams} {solver}", flush=True)
    times = timed_rounds(cases, args.repeats, args.rounds)
    print(f"{'topology':>8} {'N':>6} {'unknowns':>8} {'solver':>7} {'levels x block':>14} {'compile s':>9} "
          f"{'iteration ms':>12} {'elements us/el':>14} {'jacfwd us/el':>12}")
    rows = []
    for spec, (_, m), t in zip(specs, cases, times):
        row = dict(spec, **m, **t)
        rows.append(row)
        lb = f"{m['levels']} x {m['block']}" if "levels" in m else "-"
        print(f"{row['topology']:>8} {row['N']:>6} {row['unknowns']:>8} {row['solver']:>7} {lb:>14} "
              f"{m['iteration_compile_s']:9.2f} {1e3 * row['iteration_s']:12.3f} "
              f"{1e6 * row['elements_s'] / row['N']:14.2f} {1e6 * row['elements_jacfwd_s'] / row['N']:12.2f}",
              flush=True)
    slopes = {}
    for topo in ("chain", "tree"):
        r = [x for x in rows if x["topology"] == topo and x["solver"] == "banded" and x["N"] >= 100]
        if len(r) >= 2:
            slopes[topo] = float(np.polyfit(np.log([x["N"] for x in r]), np.log([x["iteration_s"] for x in r]), 1)[0])
    print("log-log slope of the banded iteration time over N >= 100:",
          ", ".join(f"{k} {v:.2f}" for k, v in slopes.items()))
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    with open(os.path.join(HERE, "results", "bench_scaling" + ("_quick" if args.quick else "") + ".json"), "w") as fh:
        json.dump(dict(rows=rows, slopes=slopes, device=str(jax.devices()[0]), quick=args.quick,
                       repeats=args.repeats, rounds=args.rounds, date=time.strftime("%Y-%m-%d %H:%M:%S")), fh, indent=1)
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for topo, mk in (("chain", "o"), ("tree", "s")):
        for solver, ls in (("dense", "--"), ("banded", "-")):
            r = [x for x in rows if x["topology"] == topo and x["solver"] == solver]
            if r:
                ax[0].loglog([x["N"] for x in r], [1e3 * x["iteration_s"] for x in r], ls, marker=mk,
                             label=f"{topo}, {solver}")
        r = [x for x in rows if x["topology"] == topo and x["solver"] == "banded"]
        ax[1].semilogx([x["N"] for x in r], [1e6 * x["elements_s"] / x["N"] for x in r], marker=mk,
                       label=f"{topo}, closed form")
        ax[1].semilogx([x["N"] for x in r], [1e6 * x["elements_jacfwd_s"] / x["N"] for x in r], "--", marker=mk,
                       label=f"{topo}, jacfwd")
    ax[0].set(xlabel="elements N", ylabel="one Newton iteration [ms]", title="assembly + Jacobian + solve")
    ax[1].set(xlabel="elements N", ylabel="[us per element]", title="element residual + Jacobian")
    for a in ax:
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "results", "bench_scaling" + ("_quick" if args.quick else "") + ".png"), dpi=110)


if __name__ == "__main__":
    main()
