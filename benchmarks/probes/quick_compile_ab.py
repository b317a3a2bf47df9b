"""XLA options of the quick tier, side by side in one process (``python
benchmarks/probes/quick_compile_ab.py <rounds> '<json>' '<json>' ...``, e.g. ``3 '{}'
'{"xla_cpu_parallel_codegen_split_count": 32}'``): the elastic windmill in air's stepping
loop (``simulate``'s default Newton, 1 s at dt = 0.005 s) traced and lowered once, then
compiled quick (``_config.options(quick=True)``) with each variant's options on top, the
variants in a rotating order every round; CPU and wall seconds per compilation and the
compiled HLO's size.  ``BLADES=rigid`` for the rigid windmill.  Run with
``TF_CPP_MIN_LOG_LEVEL=0 TF_CPP_VMODULE=cpu_compiler=1`` to get XLA's own split of each
compilation (HLO passes, LLVM) in the log."""
import json
import os
import sys

os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
import jax  # noqa: E402
import numpy as np  # noqa: E402


sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _loop import compile_rotated, windmill_loop  # noqa: E402

resume, args = windmill_loop(os.environ.get("BLADES", "elastic"), True)
lowered = jax.jit(resume).trace(*args).lower()
rounds, variants = int(sys.argv[1]), [json.loads(v) for v in sys.argv[2:]]


def show_hlo(r, i, exe):
    """Variant ``i``'s compiled HLO size, once (in round ``i``)."""
    if r == i:
        hlo = exe.as_text()
        print(f"{variants[i]}: HLO {hlo.count(chr(10))} lines, {hlo.count(' fusion(')} fusions", flush=True)


times = compile_rotated([lowered] * len(variants), variants, rounds, show_hlo)
for v, t in zip(variants, times):
    t = np.array(t)
    print(f"{v}: CPU s {' '.join(f'{x:.2f}' for x in t[:, 0])}; wall s {' '.join(f'{x:.2f}' for x in t[:, 1])}; "
          f"median wall {np.median(t[:, 1]):.2f}")
