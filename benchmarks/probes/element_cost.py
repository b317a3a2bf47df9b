"""Where the element time goes (``python benchmarks/probes/element_cost.py [Ns] [repeats]``):
per element, for chains of N beams of the bench_scaling problem (default N = 8,16,32,64,256,10000),
best of ``repeats`` (default 15) calls interleaved across the variants, compile apart, with the library's compiler options:

* the beam's residual alone (``vmap`` of ``beam3.residual``);
* residual + closed-form Jacobian per element (``vmap`` of ``beam3.residual_jacobian``);
* the same from the element-last kernel (``beam3_batched``) in the assembly's chunks of at most
  ``assembly.BATCH_CHUNK`` elements (the path taken from ``assembly.BATCHED_MIN_ELEMENTS`` beams);
* the whole assembly (residual and banded Jacobian) with the per-element and the element-last kernel.

The two kernels' Jacobians are checked equal (1e-13).  Set ``XLA_FLAGS`` to compare code
generation options."""
import os
import sys
import time

os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from bench_scaling import best_of, chain  # noqa: E402

from jfvbeam import _config, assembly, banded  # noqa: E402
from jfvbeam.analyses import static  # noqa: E402
from jfvbeam.elements import beam3  # noqa: E402
from jfvbeam.state import initial_state  # noqa: E402

Ns = [int(x) for x in (sys.argv[1] if len(sys.argv) > 1 else "8,16,32,64,256,10000").split(",")]
repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 15
print(f"XLA_FLAGS={os.environ.get('XLA_FLAGS', '')!r}, BATCH_CHUNK={assembly.BATCH_CHUNK}, "
      f"BATCHED_MIN_ELEMENTS={assembly.BATCHED_MIN_ELEMENTS}")
print(f"{'N':>6} {'residual':>9} {'per-el J':>9} {'el-last J':>9} {'assembly':>9} {'asm last':>9}   us per element "
      "(compile s: per-el J, el-last J)")
for N in Ns:
    model, params = chain(N)
    term = static._terms(model, params, initial_state(params), params.loads)[0]
    z = jnp.asarray(np.random.default_rng(0).normal(scale=1e-2, size=model.n_unknowns))
    q, data = z[term.idx].reshape(-1, 3, 6), term.data
    plan = banded.plan(model)
    per_el = term._replace(batched_jacobian=None)
    last = assembly.takes_batched_path(term)

    def compiled(fn, *args):
        f = _config.jit(fn)
        t0 = time.perf_counter()
        out = jax.block_until_ready(f(*args))
        return f, args, out, time.perf_counter() - t0

    runs = {"residual": compiled(lambda a, d: jax.vmap(beam3.residual)(a, d)[0], q, data),
            "per-el J": compiled(lambda a, d: jax.vmap(beam3.residual_jacobian)(a, d)[:1], q, data),
            "el-last J": compiled(lambda zz: assembly._batched_jacobian(term, zz)[:2], z),
            "assembly": compiled(lambda zz: assembly.residual_and_jacobian([per_el], zz, plan)[:2], z)}
    if last:
        runs["asm last"] = compiled(lambda zz: assembly.residual_and_jacobian([term], zz, plan)[:2], z)
    (J0,), (_, J1) = runs["per-el J"][2], runs["el-last J"][2]
    v = np.zeros(J0.size)
    v[J1.pos[J1.pos >= 0]] = np.asarray(J1.values)[J1.pos >= 0]
    np.testing.assert_allclose(v, np.asarray(J0).reshape(-1), rtol=0, atol=1e-13 * float(jnp.max(jnp.abs(J0))))
    best = {k: float("inf") for k in runs}
    for _ in range(repeats):  # interleaved: the machine's noise hits every variant alike
        for k, (f, args, _, _) in runs.items():
            best[k] = min(best[k], best_of(lambda: f(*args), 1))
    t = {k: best.get(k, float("nan")) / N * 1e6 for k in ("residual", "per-el J", "el-last J", "assembly", "asm last")}
    print(f"{N:>6} " + " ".join(f"{x:9.2f}" for x in t.values())
          + f"   ({runs['per-el J'][3]:.1f}, {runs['el-last J'][3]:.1f})", flush=True)
