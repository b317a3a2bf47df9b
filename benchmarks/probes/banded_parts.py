"""Assembly, factorisation and solve of the banded path apart, for the bench_scaling chain
and tree, the tree with and without its junction border
(``python benchmarks/probes/banded_parts.py [N]``, default 10 000; best of 5 calls each,
jitted with the library's compiler options)."""
import os
import sys

os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from bench_scaling import best_of, chain, tree  # noqa: E402

from jfvbeam import _config, assembly, banded  # noqa: E402
from jfvbeam.analyses import static  # noqa: E402
from jfvbeam.state import initial_state  # noqa: E402

N = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
for topo, border in (("chain", None), ("tree", False), ("tree", None)):
    model, params = (tree if topo == "tree" else chain)(N)
    p = banded.plan(model, border=border)
    terms = static._terms(model, params, initial_state(params), params.loads)
    free = model.free_dofs
    z = jnp.asarray(np.random.default_rng(0).normal(scale=1e-3, size=model.n_unknowns))
    asm = _config.jit(lambda z: assembly.residual_and_jacobian(terms, z, p)[:2])
    r, J = asm(z)
    fac = _config.jit(banded.factor)
    F = fac(J)
    sol = _config.jit(lambda F, b: banded.solve_free(p, F, b))
    sol(F, -r[free])
    ta, tf = best_of(lambda: asm(z), 5), best_of(lambda: fac(J), 5)
    ts = best_of(lambda: sol(F, -r[free]), 5)
    print(f"{topo:>5} border={str(border):>5} {p.n_levels} x {p.size} + {p.n_border}: assemble {1e3 * ta:.1f} ms, "
          f"factor {1e3 * tf:.1f} ms, solve {1e3 * ts:.1f} ms", flush=True)
