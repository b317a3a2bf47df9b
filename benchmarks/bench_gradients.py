"""Gradient benchmarks: gradient time / forward time (static, modal, dynamic) against the
number of parameters, reverse-mode memory with and without checkpointing, and batch
throughput of vmapped designs against one at a time.

Run from the repository root::

    python benchmarks/bench_gradients.py            # about 6 minutes on 2 busy cores
    python benchmarks/bench_gradients.py --quick

Models: a uniform cantilever (EA 1e6, GA 5e5, GJ 50, EI 100 / 120, m 1 kg/m) of N
three-node beams, a 1 N m-scale nonlinear tip load (3 % deflection).  Parameters: every
entry of every 6x6 stiffness law (72 N of them: 2 points x 36 per beam).  *forward* is one
jitted call (static: the Newton path plus the one-increment re-convergence; modal:
linearisation and eigenvalues; dynamic: 200 steps of the ms integrator, full Newton),
*grad* the reverse-mode gradient of a scalar response with respect to all stiffness
entries, *jvp* one forward-mode directional derivative.  Times are medians of 5 calls after
compilation (compile times are reported apart).  Memory: XLA's temporary buffer size of
the compiled reverse-mode gradient (``compiled.memory_analysis()``).  Batches: ``vmap`` of
the static solve over B stiffness variants against B sequential calls of the compiled
single solve.  Writes ``benchmarks/results/bench_gradients.json`` and the log-log plot
``bench_gradients.png`` (``_quick`` with ``--quick``): forward, gradient and jvp times
against the number of parameters.
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
if "--cpu-devices" in sys.argv:  # split the CPU into several XLA devices (before jax loads)
    _n = sys.argv[sys.argv.index("--cpu-devices") + 1]
    os.environ["XLA_FLAGS"] = os.environ.get("XLA_FLAGS", "") + f" --xla_force_host_platform_device_count={_n}"
os.environ.setdefault("JFVBEAM_NO_CACHE", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import jfvbeam as jf  # noqa: E402
import jfvbeam.timefunctions as tf  # noqa: E402
from jfvbeam.analyses.dynamic import trajectory  # noqa: E402
from jfvbeam.analyses.modal import eigen_structure, eigenvalues  # noqa: E402
from jfvbeam.analyses.static import equilibrium  # noqa: E402
from jfvbeam.sweeps import stack, sweep  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


def cantilever(n):
    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(1e6, 5e5, 5e5, 50.0, 100.0, 120.0,
                                    mass=jf.MassProperties(1.0, (0.0, 0.0), np.diag([2e-4, 1e-4, 1e-4])))
    ids = b.add_beam_line("c", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), n, sec)
    b.add_clamp(ids[0])
    b.add_force(ids[-1], force=(0.0, 0.0, 10.0), time_function=tf.cosine(0.0, 0.05, 0.0, 1.0))
    m, p = b.build()
    return m, p, m.node(ids[-1])


def timed(fn, *args, reps=5):
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    first = time.perf_counter() - t0
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        ts.append(time.perf_counter() - t0)
    run = float(np.median(ts))
    return run, first - run


def with_stiffness(p, D):
    return p._replace(beams=p.beams._replace(stiffness=D))


def ratios(kind, n, n_steps=200):
    m, p, tip = cantilever(n)
    D0 = p.beams.stiffness
    if kind == "static":
        def resp(D):
            e = equilibrium(m, with_stiffness(p, D))
            return e.state.x[tip, 2]
    elif kind == "modal":
        S = eigen_structure(m, p)

        def resp(D):
            return jnp.abs(eigenvalues(m, with_stiffness(p, D), n_modes=1, structure=S)[0])
    else:
        def resp(D):
            out, _ = trajectory(m, with_stiffness(p, D), n_steps * 1e-3, 1e-3, save_every=10)
            return jnp.sqrt(jnp.mean(out.x[:, tip, 2] ** 2))
    f = jax.jit(resp)
    g = jax.jit(jax.grad(resp))
    dD = jnp.ones_like(D0) * 1e-3
    j = jax.jit(lambda D: jax.jvp(resp, (D,), (dD,))[1])
    tf_, cf = timed(f, D0)
    tg, cg = timed(g, D0)
    tj, cj = timed(j, D0)
    return dict(kind=kind, elements=n, parameters=int(D0.size), forward_s=tf_, grad_s=tg, jvp_s=tj,
                grad_over_forward=tg / tf_, jvp_over_forward=tj / tf_, compile_forward_s=cf, compile_grad_s=cg,
                compile_jvp_s=cj)


def memory(n, n_steps, save_every):
    m, p, tip = cantilever(n)
    out = {}
    for ck in (True, False):
        def resp(D, ck=ck):
            o, _ = trajectory(m, with_stiffness(p, D), n_steps * 1e-3, 1e-3, save_every=save_every, checkpoint=ck)
            return jnp.sqrt(jnp.mean(o.x[:, tip, 2] ** 2))

        g = jax.jit(jax.grad(resp))
        comp = g.lower(p.beams.stiffness).compile()
        ma = comp.memory_analysis()
        run, _ = timed(comp, p.beams.stiffness, reps=3)
        out["checkpoint" if ck else "no_checkpoint"] = dict(temp_bytes=int(ma.temp_size_in_bytes), grad_s=run)
    return dict(elements=n, steps=n_steps, save_every=save_every, **out)


def batches(n, sizes):
    m, p, tip = cantilever(n)
    p = p._replace(loads=jf.scale_loads(p, 1.0).loads)

    def solve(q):
        e = equilibrium(m, q)
        return e.state.x[tip], e.status

    single = jax.jit(solve)
    rows = []
    for B in sizes:
        cs = np.linspace(0.5, 2.0, B)
        members = [with_stiffness(p, p.beams.stiffness * c) for c in cs]
        batch = stack(members)
        t_batch, c_batch = timed(lambda b: sweep(solve, b), batch, reps=3)
        jax.block_until_ready(single(members[0]))
        t0 = time.perf_counter()
        for q in members:
            jax.block_until_ready(single(q))
        t_loop = time.perf_counter() - t0
        rows.append(dict(batch=B, vmap_s=t_batch, loop_s=t_loop, speedup=t_loop / t_batch, compile_s=c_batch))
    return rows


def plot(ratios, path):
    """Log-log plot of the ``ratios`` rows: forward, reverse-mode gradient and jvp times
    against the parameters, per kind of analysis.  False without matplotlib or rows."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import matplotlib.ticker  # noqa: F401
    except ImportError:
        return False
    kinds = list(dict.fromkeys(r["kind"] for r in ratios))
    if not kinds:
        return False
    fig, ax = plt.subplots(1, len(kinds), figsize=(4.2 * len(kinds), 3.8), squeeze=False)
    for a, kind in zip(ax[0], kinds):
        rs = [r for r in ratios if r["kind"] == kind]
        p = [r["parameters"] for r in rs]
        for key, style, label in (("forward_s", "o-", "forward"), ("grad_s", "s-", "gradient (reverse)"),
                                  ("jvp_s", "^--", "jvp (one direction)")):
            a.loglog(p, [r[key] for r in rs], style, label=label)
        a.set(xlabel="stiffness parameters", ylabel="time [s]", title=f"{kind}: run time (compile apart)")
        a.grid(True, which="both", alpha=0.3)
        a.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        a.set_xticks(p, [str(v) for v in p])  # the parameter counts measured
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--cpu-devices", type=int, default=1,
                    help="split the CPU into this many XLA devices: sweep() shards the batch over them")
    ap.add_argument("--only", choices=("ratios", "memory", "batches"), default=None)
    args = ap.parse_args()
    sizes = (2, 8) if args.quick else (2, 8, 32)
    res = dict(machine=f"{os.cpu_count()} cores, {len(jax.devices())} x {jax.devices()[0].platform}", ratios=[],
               memory=[], batches=[])
    todo = {args.only} if args.only else {"ratios", "memory", "batches"}
    print("gradient of one response w.r.t. every stiffness entry (reverse) and one jvp, / forward time")
    print(f"{'kind':>8} {'N':>4} {'params':>7} {'fwd ms':>9} {'grad ms':>9} {'jvp ms':>9} {'grad/fwd':>9} "
          f"{'jvp/fwd':>8} {'compile fwd/grad s':>19}")
    for kind in ("static", "modal", "dynamic") if "ratios" in todo else ():
        for n in (sizes[:2] if kind == "dynamic" else sizes):
            r = ratios(kind, n)
            res["ratios"].append(r)
            print(f"{kind:>8} {n:>4} {r['parameters']:>7} {1e3 * r['forward_s']:9.2f} {1e3 * r['grad_s']:9.2f} "
                  f"{1e3 * r['jvp_s']:9.2f} {r['grad_over_forward']:9.2f} {r['jvp_over_forward']:8.2f} "
                  f"{r['compile_forward_s']:9.1f}/{r['compile_grad_s']:.1f}")
    print("\nreverse-mode memory of a 4-element dynamic gradient (XLA temporaries)")
    for steps, se in (((200, 20), (800, 40)) if not args.quick else ((200, 20),)) if "memory" in todo else ():
        r = memory(4, steps, se)
        res["memory"].append(r)
        print(f"  {steps} steps, outputs every {se}: checkpointed {r['checkpoint']['temp_bytes'] / 1e6:.2f} MB "
              f"({1e3 * r['checkpoint']['grad_s']:.1f} ms), stored {r['no_checkpoint']['temp_bytes'] / 1e6:.2f} MB "
              f"({1e3 * r['no_checkpoint']['grad_s']:.1f} ms)")
    print(f"\nbatched static solves (8 elements): vmap over B designs on {len(jax.devices())} device(s) "
          "vs B sequential calls")
    for r in batches(8, (1, 16, 64) if args.quick else (1, 16, 64, 256)) if "batches" in todo else ():
        res["batches"].append(r)
        print(f"  B = {r['batch']:>4}: vmap {1e3 * r['vmap_s']:8.1f} ms, loop {1e3 * r['loop_s']:8.1f} ms, "
              f"speed-up {r['speedup']:.2f} (compile {r['compile_s']:.1f} s)")
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    name = "bench_gradients" + (f"_{args.only}" if args.only else "") + (
        f"_{args.cpu_devices}dev" if args.cpu_devices > 1 else "") + ("_quick" if args.quick else "")
    with open(os.path.join(HERE, "results", name + ".json"), "w") as fh:
        json.dump(res, fh, indent=1)
    if plot(res["ratios"], os.path.join(HERE, "results", name + ".png")):
        print(f"wrote {os.path.join('benchmarks', 'results', name + '.png')}")


if __name__ == "__main__":
    main()
