"""Where the element time goes (``python benchmarks/probes/element_cost.py [N] [batches]``):
the beam's residual alone, residual + closed-form Jacobian vmapped over N elements of the
bench_scaling chain (default 10 000), and the same in ``lax.map`` chunks of each batch size
(default 128,512,2048), per element, best of 7, compile apart.  Set ``XLA_FLAGS`` to compare
code generation options (e.g. ``--xla_cpu_use_fusion_emitters=false``)."""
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

from jfvbeam.analyses import static  # noqa: E402
from jfvbeam.elements import beam3  # noqa: E402
from jfvbeam.state import initial_state  # noqa: E402

N = int(sys.argv[1]) if len(sys.argv) > 1 else 10000
batches = [int(x) for x in (sys.argv[2] if len(sys.argv) > 2 else "128,512,2048").split(",")]
model, params = chain(N)
term = static._terms(model, params, initial_state(params), params.loads)[0]
z = jnp.asarray(np.random.default_rng(0).normal(scale=1e-3, size=model.n_unknowns))
q, data = z[term.idx].reshape(-1, 3, 6), term.data


def run(name, fn):
    f = jax.jit(fn)
    t0 = time.perf_counter()
    out = jax.block_until_ready(f(q, data))
    c = time.perf_counter() - t0
    print(f"{name:>26}: {best_of(lambda: f(q, data), 7) / N * 1e6:7.2f} us/el  (compile {c:.1f} s)", flush=True)
    return out


print(f"N = {N}, XLA_FLAGS={os.environ.get('XLA_FLAGS', '')!r}")
run("residual only (vmap)", lambda a, d: jax.vmap(beam3.residual)(a, d)[0])
ref = run("closed form (vmap)", lambda a, d: jax.vmap(beam3.residual_jacobian)(a, d)[0])
for bs in batches:
    out = run(f"closed form, lax.map {bs}",
              lambda a, d, bs=bs: jax.lax.map(lambda ad: beam3.residual_jacobian(*ad)[0], (a, d), batch_size=bs))
    np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-12 * float(jnp.max(jnp.abs(ref))))
