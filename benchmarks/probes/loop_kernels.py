"""Kernels of the windmill's compiled time loop by element kind
(``python benchmarks/probes/loop_kernels.py [rigid|elastic]``): the instructions of the
optimised HLO outside fusions (each fusion, copy, scatter loop... is one kernel XLA's CPU
backend compiles and launches), counted by the element scope in their ``op_name``
(``jfvbeam.beam``, ``.joint``, ``.inertia``, ``.aero``) or else by opcode; and the
loop's trace + lowering time.  ``simulate``'s default Newton, 1 s at dt = 0.005 s,
outputs every 2 steps.  Deterministic counts: compare trees with ``PYTHONPATH=<tree>``."""
import collections
import os
import re
import sys
import time

os.environ["JFVBEAM_NO_CACHE"] = "1"
import jax  # noqa: E402
import numpy as np  # noqa: E402

import jfvbeam as jf  # noqa: E402
from jfvbeam import _config  # noqa: E402
from jfvbeam.analyses import dynamic as D  # noqa: E402
from jfvbeam.examples import windmill as W  # noqa: E402
from jfvbeam.state import initial_state  # noqa: E402

blades = sys.argv[1] if len(sys.argv) > 1 else "rigid"
model, params, ids = W.build_windmill(blades, omega=30.0)
n_steps, n_out = D._check_run("ms", 0.005, 0.6, 1.0, 2)
opts = jf.NewtonOptions(rtol=1e-8, xtol=1e-8, max_iter=25, jacobian_reuse=30, keep_across_steps=True)
kept = D.kept_factorization(model, opts)
st0, h = initial_state(params), np.float64(0.005)
carry = jax.eval_shape(lambda p, s, hh: D._initial_carry(model, "ms", p, s, hh, kept), params, st0, h)
go = D._runner(model, "ms", opts, 2, n_out, n_steps, 6, False, False)
t = time.perf_counter()
lowered = _config.jit(go.resume).lower(params, carry, h, np.float64(0.6), np.int32(0), np.float64(np.inf),
                                       np.int32(n_steps))
traced = time.perf_counter() - t
text = lowered.compile().as_text()
comps = {}
for block in re.split(r"\n(?=\S)", text):
    m = re.match(r"(?:ENTRY )?%?(\S+)", block)
    if m:
        comps[m.group(1)] = block
inner = set()  # computations inside a kernel: fusions' bodies, reductions' and scatters' ops
for b in comps.values():
    inner.update(re.findall(r"kind=k\w+, calls=%?([\w.\-]+)", b))
    inner.update(re.findall(r"to_apply=%?([\w.\-]+)", b))
counts = collections.Counter()
for name, b in comps.items():
    if name in inner or name.startswith("HloModule"):
        continue
    for line in b.split("\n")[1:]:
        m = re.match(r"\s+(?:ROOT )?\S+ = .*? ([a-z][\w-]*)\(", line)
        if not m or m.group(1) in ("parameter", "get-tuple-element", "tuple", "constant", "bitcast"):
            continue
        op_name = re.search(r'op_name="([^"]+)"', line)
        scope = re.search(r"jfvbeam\.(\w+)", op_name.group(1)) if op_name else None
        counts[scope.group(1) if scope else f"({m.group(1)})"] += 1
print(f"{jf.__file__.split('/jfvbeam/')[0]} {blades} windmill ({kept} factors kept): loop trace + lowering "
      f"{traced:.2f} s, {sum(counts.values())} kernels: " + ", ".join(f"{k} {v}" for k, v in counts.most_common(8)))
