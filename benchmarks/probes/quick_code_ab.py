"""The quick tier's code under XLA option variants, in one process (``python
benchmarks/probes/quick_code_ab.py <rounds> '<json>' '<json>' ...``): for each variant a new
elastic windmill in air (as ``bench_compile.py`` builds it) whose first ``simulate`` call (1 s
at dt = 0.005 s) compiles its loop quick with the variant's options on top of
``_config.options(quick=True)``; whether its outputs equal the first variant's bit for bit;
then the runs on each quick code interleaved (no upgrade to the optimised code), CPU s."""
import functools
import json
import os
import sys
import time

os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
import numpy as np  # noqa: E402

import jfvbeam as jf  # noqa: E402
from jfvbeam import _config, programs  # noqa: E402
from jfvbeam.analyses import dynamic  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_compile import _windmill  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _loop import time_interleaved  # noqa: E402

dynamic.UPGRADE_AFTER = programs.UPGRADE_AFTER = 1e9  # stay on the quick code
FIELDS = ("position", "rotation", "velocity", "angular_velocity", "section_force", "section_moment", "reactions",
          "kinetic_energy", "strain_energy", "violation", "iterations")
rounds, variants = int(sys.argv[1]), [json.loads(v) for v in sys.argv[2:]]
default_options, runs = _config.options, []
for v in variants:
    _config.options = lambda quick=False, v=v: dict(default_options(quick), **(v if quick else {}))
    model, params, _ = _windmill("elastic", True)
    t = time.perf_counter()
    s = jf.simulate(model, params, 1.0, 0.005, save_every=2)
    differ = [k for k in FIELDS if runs and not np.array_equal(getattr(runs[0][2], k), getattr(s, k))]
    print(f"{v}: first call {time.perf_counter() - t:.2f} s; fields differing from the first variant: {differ}",
          flush=True)
    runs.append((model, params, s))
_config.options = default_options
times = time_interleaved([functools.partial(jf.simulate, m, p, 1.0, 0.005, save_every=2) for m, p, _ in runs], rounds,
                         rotate=False)
for v, t in zip(variants, times):
    print(f"{v}: 1 s on the quick code, best {min(t):.3f} median {np.median(t):.3f} CPU s")
