"""Size and quick-compile cost of the windmill's stepping loop as ``simulate`` builds it
with its default Newton options (``python benchmarks/probes/loop_program.py
elastic|rigid [air]``; windmills as ``bench_compile.py`` builds them, 1 s at dt = 0.005 s,
outputs every 2 steps): CPU seconds of the trace, the lowering and the quick (level 0)
XLA compilation, and the compiled program's HLO: lines, computations, fusions, while
loops and conditionals.  The HLO counts are deterministic, so they compare two trees
exactly (``PYTHONPATH=<tree> python ...``) where the machine's drift (up to 1.7x within
minutes) hides compile-time differences of 10-20 %."""
import os
import re
import sys
import time

os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

import jfvbeam as jf  # noqa: E402
from jfvbeam import _config  # noqa: E402
from jfvbeam.analyses import dynamic as D  # noqa: E402
from jfvbeam.state import initial_state  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_compile import _windmill  # noqa: E402

blades, air = sys.argv[1], "air" in sys.argv[2:]
model, params, ids = _windmill(blades, air)
n_steps, n_out = D._check_run("ms", 0.005, 0.6, 1.0, 2)
st0, h = initial_state(params), jnp.float64(0.005)
opts = jf.NewtonOptions()
kept = D.kept_factorization(model, opts)
carry = jax.eval_shape(lambda p, s, hh: D._initial_carry(model, "ms", p, s, hh, kept), params, st0, h)
go = D._runner(model, "ms", opts, 2, n_out, n_steps, 6, False, False)
args = (params, carry, h, jnp.float64(0.6), jnp.int32(0), jnp.float64(jnp.inf), jnp.int32(n_steps))
c0 = time.process_time()
traced = jax.jit(go.resume).trace(*args)
c1 = time.process_time()
lowered = traced.lower()
c2, w2 = time.process_time(), time.perf_counter()
exe = lowered.compile(compiler_options=_config.options(quick=True))
c3, w3 = time.process_time(), time.perf_counter()
hlo = exe.as_text()
print(f"{jf.__file__.split('/jfvbeam/')[0]} {blades}{' in air' if air else ''}: trace {c1 - c0:.2f}, lower "
      f"{c2 - c1:.2f}, quick compile {c3 - c2:.2f} CPU s ({w3 - w2:.2f} s wall); HLO {hlo.count(chr(10))} lines, "
      f"{len(re.findall(r'^[^ ].*[{]$', hlo, re.M))} computations, {hlo.count(' fusion(')} fusions, "
      f"{hlo.count(' while(')} while loops, {hlo.count(' conditional(')} conditionals")
