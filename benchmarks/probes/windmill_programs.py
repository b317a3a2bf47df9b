"""Trace and compile times of the windmill's two programs, apart
(``python benchmarks/probes/windmill_programs.py [rigid|elastic] [jacobian_reuse]``):
the consistent start (initial accelerations and multipliers) and the stepping loop (1 s at
dt = 0.005 s, outputs every 2 steps), each lowered and compiled on its own with
``jax.jit(...).lower(...).compile()``, so without the library's per-program options; set
``XLA_FLAGS`` to compare code generation options (``--xla_cpu_use_fusion_emitters=false``,
``--xla_backend_optimization_level=0``)."""
import os
import sys
import time

os.environ["JFVBEAM_NO_CACHE"] = "1"
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

import jfvbeam as jf  # noqa: E402
from jfvbeam.analyses import dynamic as D  # noqa: E402
from jfvbeam.examples import windmill as W  # noqa: E402
from jfvbeam.state import initial_state  # noqa: E402

blades = sys.argv[1] if len(sys.argv) > 1 else "rigid"
reuse = int(sys.argv[2]) if len(sys.argv) > 2 else 2
model, params, ids = W.build_windmill(blades, omega=30.0)
n_steps, n_out = D._check_run("ms", 0.005, 0.6, 1.0, 2)
st0, h = initial_state(params), jnp.float64(0.005)
print(f"{blades} windmill, {model.n_unknowns} unknowns, XLA_FLAGS={os.environ.get('XLA_FLAGS', '')!r}")


def timed(name, fn, *args):
    t0 = time.perf_counter()
    lowered = jax.jit(fn).lower(*args)
    t1 = time.perf_counter()
    lowered.compile()
    print(f"{name}: trace + lower {t1 - t0:.2f} s, compile {time.perf_counter() - t1:.2f} s", flush=True)


init = lambda p, s, hh: D._initial_carry(model, "ms", p, s, hh)  # noqa: E731
timed("consistent start", init, params, st0, h)
carry = jax.eval_shape(init, params, st0, h)
go = D._runner(model, "ms", jf.NewtonOptions(jacobian_reuse=reuse), 2, n_out, n_steps, 6, False, False)
timed("stepping loop", go.resume, params, carry, h, jnp.float64(0.6), jnp.int32(0), jnp.float64(jnp.inf),
      jnp.int32(n_steps))
