"""Element-last beam kernel per element against the chunk size, side by side in one process
(``python benchmarks/probes/chunk_ab.py N "chunk=256;chunk=512" [chain|tree]``): each
variant sets ``assembly.BATCH_CHUNK`` (``chunk=``) and ``beam3_batched.REDUCE_BELOW``
(``rb=``, default 64), is jitted with the library's compiler options, and all are timed
interleaved, best of ``REPS`` (environment, default 15) calls; the bench_scaling problems."""
import os
import sys
import time

os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from bench_scaling import chain, tree  # noqa: E402

from jfvbeam import _config, assembly  # noqa: E402
from jfvbeam.analyses import static  # noqa: E402
from jfvbeam.elements import beam3_batched  # noqa: E402
from jfvbeam.state import initial_state  # noqa: E402

N, variants = int(sys.argv[1]), sys.argv[2].split(";")
topo = sys.argv[3] if len(sys.argv) > 3 else "chain"
model, params = (chain if topo == "chain" else tree)(N)
t = static._terms(model, params, initial_state(params), params.loads)[0]
z = jnp.asarray(np.random.default_rng(0).normal(scale=1e-3, size=model.n_unknowns))
fns = {}
for v in variants:
    kv = dict(x.split("=") for x in v.split(",")) if v else {}
    assembly.BATCH_CHUNK, beam3_batched.REDUCE_BELOW = int(kv.get("chunk", 512)), int(kv.get("rb", 64))
    f = _config.jit(lambda z: assembly._batched_jacobian(t, z)[:2])  # traced now, with these switches
    t0 = time.perf_counter()
    jax.block_until_ready(f(z))
    fns[v] = (f, time.perf_counter() - t0)
best = dict.fromkeys(variants, np.inf)
for _ in range(int(os.environ.get("REPS", 15))):
    for v in variants:
        t0 = time.perf_counter()
        jax.block_until_ready(fns[v][0](z))
        best[v] = min(best[v], time.perf_counter() - t0)
for v in variants:
    print(f"{topo} N={N} [{v}]: {1e6 * best[v] / t.idx.shape[0]:.2f} us per element, compile {fns[v][1]:.1f} s")
