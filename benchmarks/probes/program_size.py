"""Probe of the pendulum scene's simulate program: jaxpr equations by primitive, StableHLO
lines, trace / lower / XLA compile times of the whole program (consistent start and stepping
loop as one jit, private API) (``python benchmarks/probes/program_size.py``)."""
import os, time, sys, collections, re
os.environ["JFVBEAM_NO_CACHE"]="1"
import jax, jax.numpy as jnp, numpy as np
import jfvbeam as jf
from jfvbeam.analyses.dynamic import _runner
from jfvbeam.state import initial_state
SEC = jf.Section.from_constants(1e7, 1e6, 1e6, 1e3, 1e3, 1e3, mass=jf.MassProperties(1.0, (0.0, 0.0), np.diag([2e-4, 1e-4, 1e-4])))
b = jf.ModelBuilder()
ids = b.add_beam_line("arm", (0, 0, 0), (1, 0, 0), 2, SEC)
b.add_node("bob", (1.2, 0, 0))
b.add_revolute_hinge("pivot", ids[0], None, axis=(0, 1, 0))
b.add_spherical_hinge("link", ids[-1], "bob")
b.add_body(ids[-1], 0.5)
b.add_body("bob", 0.2, inertia=np.diag([1e-3, 1e-3, 1e-3]))
b.set_gravity((0, 0, -9.81))
model, params = b.build()
opts = jf.NewtonOptions(xtol=1e-10, max_iter=25, jacobian_reuse=4)
n_steps = 20; save_every = 1; n_out = n_steps // save_every + 1
go = _runner(model, "ms", opts, save_every, n_out, n_steps, 6, False, False)
args = (params, initial_state(params), jnp.float64(1e-3), jnp.float64(0.6))

t=time.perf_counter(); tr = jax.jit(go).trace(*args); print("trace", time.perf_counter()-t)


jp = tr.jaxpr
def count(jaxpr, c):
    for e in jaxpr.eqns:
        c[e.primitive.name] += 1
        for p in e.params.values():
            for sub in (p if isinstance(p, (list, tuple)) else [p]):
                if hasattr(sub, "jaxpr") and hasattr(sub.jaxpr, "eqns"): count(sub.jaxpr, c)
                elif hasattr(sub, "eqns"): count(sub, c)
    return c
c = count(jp.jaxpr, collections.Counter())
print("total eqns", sum(c.values())); print(c.most_common(25))
t=time.perf_counter(); lo = tr.lower(); print("lower", time.perf_counter()-t)
txt = lo.as_text(); print("stablehlo lines", txt.count("\n"))
t=time.perf_counter(); co = lo.compile(); print("xla compile", time.perf_counter()-t)
