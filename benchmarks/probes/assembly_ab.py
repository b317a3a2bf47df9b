"""The banded assembly (residual + element Jacobians + bands) of the bench_scaling chain and
tree, variants side by side in one process, timed in rotation (``python
benchmarks/probes/assembly_ab.py [N] [old_gather.py] [old_assembly.py]``): the library's
``gather.add_at`` and ``assembly._batched_jacobian`` against the versions in the given files
(e.g. ``git show <rev>:jfvbeam/gather.py > /tmp/g.py``), and the library's gather with the
given assembly; best of 5 calls, 5 rounds.  Also how many band slots have how many
contributions."""
import os
import sys
import time

os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from bench_scaling import best_of, chain, tree  # noqa: E402

from jfvbeam import _config, assembly, banded, gather  # noqa: E402
from jfvbeam.analyses import static  # noqa: E402
from jfvbeam.state import initial_state  # noqa: E402

N = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
new = dict(add_at=gather.add_at, batched=assembly._batched_jacobian)
old = dict(new)
if len(sys.argv) > 2:
    ns = {}
    exec(open(sys.argv[2]).read(), ns)
    old["add_at"] = ns["add_at"]
if len(sys.argv) > 3:
    src = open(sys.argv[3]).read()
    i = src.index("def _batched_jacobian")
    j = src.index("\ndef ", i + 1)
    ns = dict(vars(assembly))
    exec(src[i:j], ns)
    old["batched"] = ns["_batched_jacobian"]
variants = {"new": new, "old": old}
if len(sys.argv) > 3:
    variants["new gather, old layout"] = dict(add_at=new["add_at"], batched=old["batched"])


def use(v):
    gather.add_at, assembly._batched_jacobian = v["add_at"], v["batched"]


fns = {}
for topo in ("chain", "tree"):
    model, params = (tree if topo == "tree" else chain)(N)
    p = banded.plan(model)
    terms = static._terms(model, params, initial_state(params), params.loads)
    z = jnp.asarray(np.random.default_rng(0).normal(scale=1e-3, size=model.n_unknowns))
    total = banded._offsets(p)[-1]  # the band slots and their contributions (counts)
    f = np.concatenate([banded._positions(p, sl[:, :, None], sl[:, None, :]).reshape(-1)
                        for sl in (p.slot[np.asarray(t.idx)] for t in terms)])
    counts = np.bincount(f[f < total], minlength=total)
    print(f"{topo}: {total} band slots, contributions per slot: {np.bincount(counts).tolist()} (0, 1, 2, ...)")
    ref = None
    for name, v in variants.items():
        use(v)
        f = _config.jit(lambda z, terms=terms, p=p: assembly.residual_and_jacobian(terms, z, p)[:2])
        t = time.perf_counter()
        out = jax.block_until_ready(f(z))
        c = time.perf_counter() - t
        lines = f.lower(z).compile().as_text().count("\n")
        same = None if ref is None else all(np.array_equal(a, b) for a, b in zip(jax.tree.leaves(ref), jax.tree.leaves(out)))
        ref = out if ref is None else ref
        fns[(topo, name)] = (f, z)
        print(f"{topo} {name}: compile {c:.2f} s, {lines} HLO lines, same bits as the first: {same}", flush=True)
best = {k: np.inf for k in fns}
for _ in range(5):
    for k, (f, z) in fns.items():
        best[k] = min(best[k], best_of(lambda: f(z), 5))
for k, t in best.items():
    print(f"N = {N} {k[0]:>5} {k[1]:>24}: assemble {1e3 * t:.1f} ms")
