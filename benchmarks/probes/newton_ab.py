"""Newton-option variants of the elastic windmill in air, side by side in one process
(``python benchmarks/probes/newton_ab.py <rounds> '<json>' '<json>' ...``, e.g. ``3 '{}'
'{"linear_solver": "dense"}'``; each JSON overrides ``simulate``'s default
``NewtonOptions``): each variant's stepping loop (1 s at dt = 0.005 s, outputs every 2
steps) traced and lowered (CPU s), compiled quick in a rotating order every round (wall s,
median), and its quick code run in turn (CPU s of the 1 s run, median), the positions
compared with the first variant's.  ``BLADES=rigid`` for the rigid windmill."""
import functools
import inspect
import json
import os
import sys
import time

os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
import jax  # noqa: E402
import numpy as np  # noqa: E402

import jfvbeam as jf  # noqa: E402
from jfvbeam import _config, programs  # noqa: E402
from jfvbeam.analyses import dynamic  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _loop import compile_rotated, time_interleaved, windmill_loop  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_compile import _windmill  # noqa: E402

dynamic.UPGRADE_AFTER = programs.UPGRADE_AFTER = 1e9  # stay on the quick code
blades = os.environ.get("BLADES", "elastic")
rounds, variants = int(sys.argv[1]), [json.loads(v) for v in sys.argv[2:]]
default = inspect.signature(jf.simulate).parameters["newton_options"].default
lowered = []
for v in variants:
    os.environ["LOOP_OPTS"] = json.dumps(v)
    resume, args = windmill_loop(blades, True)
    c = time.process_time()
    lowered.append(jax.jit(resume).trace(*args).lower())
    hlo = lowered[-1].compile(compiler_options=_config.options(quick=True)).as_text()
    print(f"{v}: trace and lower {time.process_time() - c:.2f} CPU s (with one compile); HLO {hlo.count(chr(10))} "
          f"lines, {hlo.count(' while(')} while loops", flush=True)
compiles = [[w for _, w in t] for t in compile_rotated(lowered, [{}] * len(variants), rounds)]
runs = []
for v in variants:
    model, params, _ = _windmill(blades, True)
    s = jf.simulate(model, params, 1.0, 0.005, save_every=2, newton_options=default._replace(**v))
    dx = np.max(np.abs(runs[0][3].position - s.position)) if runs else 0.0
    print(f"{v}: last positions summed {s.position[-1].sum():.12g} m, {int(np.sum(s.iterations))} Newton iterations"
          f", positions within {dx:.1e} m of the first variant's", flush=True)
    runs.append((model, params, default._replace(**v), s))
times = time_interleaved([functools.partial(jf.simulate, m, p, 1.0, 0.005, save_every=2, newton_options=o)
                          for m, p, o, _ in runs], rounds)
for v, c, t in zip(variants, compiles, times):
    print(f"{v}: quick compile median {np.median(c):.2f} s wall (best {min(c):.2f}); 1 s on the quick code median "
          f"{np.median(t):.3f} CPU s (best {min(t):.3f})")
