"""Probe of the pendulum scene's simulate program: jaxpr equations by primitive, StableHLO
lines, trace / lower / XLA compile times of the whole program (consistent start and stepping
loop as one jit, private API) (``python benchmarks/probes/program_size.py``)."""

import collections
import time

from first_call_pendulum import jf, pendulum

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

from jfvbeam.analyses.dynamic import _runner  # noqa: E402
from jfvbeam.state import initial_state  # noqa: E402


def count(jaxpr, c):
    """Equations by primitive, sub-jaxprs (loops, branches, nested jits) included."""
    for e in jaxpr.eqns:
        c[e.primitive.name] += 1
        for p in e.params.values():
            for sub in (p if isinstance(p, (list, tuple)) else [p]):
                if hasattr(sub, "jaxpr") and hasattr(sub.jaxpr, "eqns"):
                    count(sub.jaxpr, c)
                elif hasattr(sub, "eqns"):
                    count(sub, c)
    return c


if __name__ == "__main__":
    model, params = pendulum()
    opts = jf.NewtonOptions(xtol=1e-10, max_iter=25, jacobian_reuse=4)
    n_steps = 20
    go = _runner(model, "ms", opts, 1, n_steps + 1, n_steps, 6, False, False)
    args = (params, initial_state(params), jnp.float64(1e-3), jnp.float64(0.6))
    t = time.perf_counter()
    tr = jax.jit(go).trace(*args)
    print("trace", time.perf_counter() - t)
    c = count(tr.jaxpr.jaxpr, collections.Counter())
    print("total eqns", sum(c.values()))
    print(c.most_common(25))
    t = time.perf_counter()
    lo = tr.lower()
    print("lower", time.perf_counter() - t)
    print("stablehlo lines", lo.as_text().count("\n"))
    t = time.perf_counter()
    lo.compile()
    print("xla compile", time.perf_counter() - t)
