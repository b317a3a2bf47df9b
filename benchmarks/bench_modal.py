"""Modal-analysis benchmarks: frequency error against elements (lumped vs consistent
inertia) and the time of a modal analysis against model size.

Run from the repository root::

    python benchmarks/bench_modal.py           # about 3 minutes on 2 busy cores
    python benchmarks/bench_modal.py --quick

Uniform cantilever, L = 1 m, EA = 1e8, GA = 1e8, GJ = 1e3, EI2 = 1e3 (flap: motion along
e3), EI3 = 4e3 (chord, so flap and chord modes do not coincide), m = 1 kg/m, section
inertia diag(2e-4, 1e-7, 1e-7) kg m.  Errors against the analytic Euler-Bernoulli
frequencies ``(beta_n L)^2 sqrt(EI2 / m L^4)`` (flap bending 1-3) and the torsion
``(pi / 2) sqrt(GJ / J_p) / L``.  The FV beam is a Timoshenko beam: shear flexibility
lowers bending mode n by about ``(beta_n L)^2 EI / (2 GA L^2)`` = 2e-5, 1.1e-4, 3e-4 here,
the floor the bending errors converge to (rotary inertia is negligible, 1e-7).  *time* is the median of 3
calls of ``solve_modes`` after the first (compile = first - median); it includes the
linearisation (jacfwd, jitted) and the dense eigensolution (numpy, O(n^3)).
Writes ``benchmarks/results/bench_modal.json`` and the log-log plot ``bench_modal.png``
(``_quick`` with ``--quick``): the frequency errors against N and the time against the dofs.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
os.environ.setdefault("JFVBEAM_TIERED", "0")  # the optimised linearisation at once (time is its run)

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

import jfvbeam as jf  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
EI, GJ, M, JP = 1e3, 1e3, 1.0, 2e-4
BETA = np.array([1.875104069, 4.694091133, 7.854757438])


def cantilever(n, inertia):
    b = jf.ModelBuilder()
    sec = jf.Section.from_constants(1e8, 1e8, 1e8, GJ, EI, 4 * EI, mass=jf.MassProperties(M, (0.0, 0.0), np.diag([JP, 1e-7, 1e-7])))
    ids = b.add_beam_line("c", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), n, sec)
    b.add_clamp(ids[0])
    return b.build(beam_inertia=inertia)


def row(n, inertia):
    model, params = cantilever(n, inertia)
    t0 = time.perf_counter()
    res = jf.solve_modes(model, params)
    first = time.perf_counter() - t0
    ts = []
    for _ in range(3):
        t0 = time.perf_counter()
        res = jf.solve_modes(model, params)
        ts.append(time.perf_counter() - t0)
    f = res.frequencies * 2 * np.pi
    bend = np.sort(f[np.array([lab == "bending-3" for lab in res.labels])])[:3]
    tors = np.sort(f[np.array([lab == "torsion" for lab in res.labels])])[:1]
    exact_b = BETA**2 * np.sqrt(EI / M)
    exact_t = 0.5 * np.pi * np.sqrt(GJ / JP)
    err_b = (bend / exact_b[: bend.size] - 1).tolist()
    return dict(N=n, inertia=inertia, dofs=int(len(model.free_dofs)), compile_s=first - float(np.median(ts)),
                time_s=float(np.median(ts)), bending_rel_err=err_b,
                torsion_rel_err=float(tors[0] / exact_t - 1) if tors.size else None)


def plot(rows, path):
    """Log-log plot of ``rows``: |relative error| of bending 1-3 and torsion against N, per
    inertia, and the time of a modal analysis against the free dofs.  False without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for inertia, style in (("lumped", "o-"), ("consistent", "s--")):
        rs = [r for r in rows if r["inertia"] == inertia]
        n = [r["N"] for r in rs]
        for k in range(3):
            e = [abs(r["bending_rel_err"][k]) if len(r["bending_rel_err"]) > k else np.nan for r in rs]
            ax[0].loglog(n, e, style, label=f"bending {k + 1}, {inertia}")
        ax[0].loglog(n, [abs(r["torsion_rel_err"]) if r["torsion_rel_err"] else np.nan for r in rs], style,
                     color="k", label=f"torsion, {inertia}")
        ax[1].loglog([r["dofs"] for r in rs], [r["time_s"] for r in rs], style, label=inertia)
    ax[0].set(xlabel="elements N", ylabel="|relative frequency error|", title="cantilever modes against analytic")
    ax[1].set(xlabel="free dofs", ylabel="solve_modes time [s]", title="time of a modal analysis (compile apart)")
    ax[0].legend(fontsize=7)
    ax[1].legend(fontsize=8)
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=os.path.join(HERE, "results"))
    a = ap.parse_args(argv)
    Ns = (1, 2, 4, 8) if a.quick else (1, 2, 4, 8, 16, 32, 64)
    rows = []
    for inertia in ("lumped", "consistent"):
        for n in Ns:
            r = row(n, inertia)
            rows.append(r)
            eb = ", ".join(f"{e:+.2e}" for e in r["bending_rel_err"])
            print(f"{inertia:>10} N={n:3d} dofs={r['dofs']:4d}  bending 1-3 rel. err [{eb}]  torsion "
                  f"{r['torsion_rel_err']:+.2e}  time {1e3 * r['time_s']:.1f} ms (compile {r['compile_s']:.1f} s)",
                  flush=True)
    # observed orders of the first bending error
    for inertia in ("lumped", "consistent"):
        e = np.array([abs(r["bending_rel_err"][0]) for r in rows if r["inertia"] == inertia])
        n = np.array([r["N"] for r in rows if r["inertia"] == inertia])
        k = e > 1e-9
        if k.sum() >= 2:
            print(f"{inertia}: observed order of the first bending error {-np.polyfit(np.log(n[k]), np.log(e[k]), 1)[0]:.2f}")
    os.makedirs(a.out, exist_ok=True)
    path = os.path.join(a.out, "bench_modal" + ("_quick" if a.quick else "") + ".json")
    with open(path, "w") as fh:
        json.dump(dict(command="python benchmarks/bench_modal.py" + (" --quick" if a.quick else ""),
                       date=time.strftime("%Y-%m-%d %H:%M:%S"), rows=rows), fh, indent=1)
    print(f"wrote {path}")
    png = path[:-len(".json")] + ".png"
    if plot(rows, png):
        print(f"wrote {png}")


if __name__ == "__main__":
    main()
