"""Tiered time loops (jfvbeam.programs.Tiers): a new loop runs a quickly compiled
executable (XLA backend optimisation level 0) until the optimised one is ready, and the
switch, between segments of a run, changes no bit.  The test suite compiles everything at
level 0 (conftest), so these run in a fresh process with the library's defaults."""

import json
import os
import platform
import subprocess
import sys

import numpy as np
import pytest

pytestmark = pytest.mark.skipif(platform.machine().lower() not in ("x86_64", "amd64"),
                                reason="the bits agree through the x86 ISA cap")

SCRIPT = r"""
import json, sys, time
import numpy as np
mode, out = sys.argv[1], sys.argv[2]
if mode == "backend-first":  # JAX computes before jfvbeam sets its ISA cap: no tiers
    import jax
    jax.numpy.ones(2).block_until_ready()
import jfvbeam as jf
from jfvbeam import _config, programs
from jfvbeam.analyses import dynamic
sys.path.insert(0, sys.argv[3])
from test_programs import pendulum

report = {"tiered": _config.tiered()}
if mode == "backend-first":
    json.dump(report, open(out, "w")); sys.exit()
# upgrade after the first segment and wait for it: the second segment runs the optimised
# executable (deterministically, whatever the machine's speed)
dynamic.UPGRADE_AFTER = 0.0
upgrade, call, log = programs.Tiers.upgrade, programs.Tiers.__call__, []
def waited(self):
    upgrade(self)
    self.optimized.result()
def logged(self, *args):
    log.append("optimised" if self.optimized_ready() else "quick")
    return call(self, *args)
programs.Tiers.upgrade, programs.Tiers.__call__ = waited, logged
model, params = pendulum()
run = lambda: jf.simulate(model, params, 0.3, 1e-3, save_every=3)
first = run()
report["first"] = list(log)
del log[:]
again = run()  # the optimised executable, uninterrupted
report["again"] = list(log)
loop = [f for f in model._cache.values() if isinstance(f, tuple)][0][1]
report["n_tiers"] = loop._cache_size()
for name in ("time", "position", "rotation", "velocity", "section_moment", "reactions", "iterations",
             "kinetic_energy"):
    a, b = getattr(first, name), getattr(again, name)
    report[name] = [bool(np.array_equal(a, b)), a.shape == b.shape]
np.save(out + ".npy", first.position)
json.dump(report, open(out, "w"))
"""


def _run(tmp_path, mode, cache=None):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("JFVBEAM_", "XLA_FLAGS"))}
    env.update(JFVBEAM_FAST_COMPILE="0", CUDA_VISIBLE_DEVICES="", JAX_PLATFORMS="cpu")
    env.update({"JFVBEAM_CACHE_DIR": str(cache)} if cache else {"JFVBEAM_NO_CACHE": "1"})
    out = tmp_path / f"{mode}.json"
    script = tmp_path / "tiers_script.py"
    script.write_text(SCRIPT)
    subprocess.run([sys.executable, str(script), mode, str(out), os.path.dirname(__file__)], env=env, check=True,
                   timeout=600)
    return json.loads(out.read_text()), out


def test_the_switch_to_the_optimised_loop_changes_no_bit(tmp_path):
    cache = tmp_path / "cache"
    report, out = _run(tmp_path, "switch", cache)
    assert report["tiered"]
    # the first run started on the quick executable and finished on the optimised one
    assert report["first"][0] == "quick" and report["first"][-1] == "optimised" and len(report["first"]) >= 2
    assert report["again"] == ["optimised"]
    fields = {k: v for k, v in report.items() if isinstance(v, list) and len(v) == 2 and isinstance(v[0], bool)}
    assert fields and all(equal and same for equal, same in fields.values()), fields
    assert report["n_tiers"] == 1  # one signature: both runs, all segments
    # a new process finds the optimised executable was compiled once (the marker beside
    # its disk program) and compiles that one at once: it starts optimised
    assert list((cache / "programs").glob("*.optimized"))
    again, out2 = _run(tmp_path, "switch-again", cache)
    assert again["first"] == ["optimised"]
    np.testing.assert_array_equal(np.load(str(out) + ".npy"), np.load(str(out2) + ".npy"))


def test_no_tiers_when_jax_computed_before_the_isa_cap(tmp_path):
    report, _ = _run(tmp_path, "backend-first")
    assert report == {"tiered": False}
