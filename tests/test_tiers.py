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

x86 = pytest.mark.skipif(platform.machine().lower() not in ("x86_64", "amd64"),
                         reason="the bits agree through the x86 ISA cap")

# both scripts: an upgrade waits for the optimised executable, and every call logs which
# executable ran ("quick" or "optimised") in ``log``
SPY = r"""
upgrade, call, log = programs.Tiers.upgrade, programs.Tiers.__call__, []
def waited(self):
    upgrade(self)
    self.optimized.result()
def logged(self, *args):
    log.append("optimised" if self.optimized_ready() else "quick")
    return call(self, *args)
programs.Tiers.upgrade, programs.Tiers.__call__ = waited, logged
"""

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
""" + SPY + r"""model, params = pendulum()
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


STATIC_SCRIPT = r"""
import json, sys
import numpy as np
import jfvbeam as jf
from jfvbeam import _config, programs
out = sys.argv[2]
mass = jf.MassProperties(0.5, (0.0, 0.0), np.diag([1e-4, 5e-5, 5e-5]))
b = jf.ModelBuilder()
ids = b.add_beam_line("c", (0, 0, 0), (1.0, 0, 0), 6, jf.Section.from_constants(2e7, 1e6, 1e6, 2e3, 3e3, 4e3,
                                                                                  mass=mass))
b.add_clamp(ids[0])
b.add_force(ids[-1], (0.0, 300.0, 800.0), couple=(5.0, 0.0, 0.0))
model, params = b.build()
# ask for the optimised code after the first call and wait for it: the second call runs it
programs.UPGRADE_AFTER = 0.0
""" + SPY + r"""report = {"tiered": _config.tiered()}
runs = [jf.solve_static(model, params) for _ in range(2)]
modes = [jf.solve_modes(model, params, runs[0]) for _ in range(2)]
report["log"] = list(log)
def arrays(r, name):
    v = getattr(r, name)
    v = vars(v) if name == "sections" else v
    return [np.asarray(x) for x in (v.values() if isinstance(v, dict) else [v])]
for name in ("position", "rotation", "sections", "reactions", "multipliers"):
    a, b = (arrays(r, name) for r in runs)
    report[name] = len(a) == len(b) > 0 and all(np.array_equal(x, y) for x, y in zip(a, b))
report["frequencies"] = bool(np.array_equal(modes[0].frequencies, modes[1].frequencies))
json.dump(report, open(out, "w"))
"""


CACHED_SCRIPT = r"""
import json, os, sys, threading, time
import jfvbeam as jf
from jfvbeam import programs
sys.path.insert(0, sys.argv[3])
from test_programs import pendulum
mode, out, cache = sys.argv[1], sys.argv[2], os.environ["JFVBEAM_CACHE_DIR"]
if mode == "first":  # a quick compilation of 2 s more: JAX keeps 2 s (whole seconds) with its entry
    from jax._src import compiler
    compile_ = compiler.backend_compile_and_load
    def slow(*a, **k):
        if threading.current_thread().name.startswith("jfvbeam-compile"):
            time.sleep(2.0)
        return compile_(*a, **k)
    compiler.backend_compile_and_load = slow
entries = lambda: sorted(f for f in os.listdir(cache) if f.endswith("-cache"))
model, params = pendulum()
report = {}
with programs.writes_after():  # as simulate itself holds them: none written in the block
    jf.simulate(model, params, 0.3, 1e-3, save_every=3)
    report["in_block"] = entries()
programs._background(lambda: None, "cache").result()  # the cache-write thread is done
report["after"] = entries()
tiers = list(programs._live)
report["n_tiers"] = len(tiers)
report["quick_compile_s"] = tiers[0].quick_compile_s
report["optimised_asked"] = tiers[0].optimized is not None
json.dump(report, open(out, "w"))
"""


@x86
def test_cache_writes_wait_for_the_run_and_a_cached_short_run_asks_for_no_optimised_code(tmp_path):
    """A new executable goes into the compilation cache after the run, not before it starts
    (``programs.deferred_cache_write``); a second process reads the quick loop and counts
    the seconds its compilation took, so that its short run does not ask for the optimised
    code (which it would wait for at exit)."""
    cache = tmp_path / "cache"
    first, _ = _run(tmp_path, "first", cache, script=CACHED_SCRIPT)
    assert first["in_block"] == [] and len(first["after"]) >= 1, first
    assert first["quick_compile_s"] >= 2.0 and not first["optimised_asked"], first
    second, _ = _run(tmp_path, "second", cache, script=CACHED_SCRIPT)
    assert second["after"] == first["after"], (first, second)  # read, none compiled anew
    assert second["n_tiers"] == 1 and second["quick_compile_s"] >= 2.0, second
    assert not second["optimised_asked"], second


def _run(tmp_path, mode, cache=None, script=SCRIPT):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("JFVBEAM_", "XLA_FLAGS"))}
    env.update(JFVBEAM_FAST_COMPILE="0", CUDA_VISIBLE_DEVICES="", JAX_PLATFORMS="cpu")
    env.update({"JFVBEAM_CACHE_DIR": str(cache)} if cache else {"JFVBEAM_NO_CACHE": "1"})
    out = tmp_path / f"{mode}.json"
    path = tmp_path / f"tiers_script_{mode}.py"
    path.write_text(script)
    subprocess.run([sys.executable, str(path), mode, str(out), os.path.dirname(__file__)], env=env, check=True,
                   timeout=600)
    return json.loads(out.read_text()), out


@x86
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


@x86
def test_static_solves_and_linearisations_upgrade_by_their_calls(tmp_path):
    """``programs.jit(..., tiered="calls")``: a static solve and a linearisation run their
    quick executable first, their optimised one after the time spent on calls (here at
    once), with the same bits."""
    report, _ = _run(tmp_path, "static", script=STATIC_SCRIPT)
    assert report["tiered"]
    # solve_static: the solve and the section evaluation, each quick then optimised;
    # solve_modes: the linearisation, quick then optimised
    assert report.pop("log") == ["quick", "quick", "optimised", "optimised", "quick", "optimised"]
    assert all(report.values()), report


@x86
def test_no_tiers_when_jax_computed_before_the_isa_cap(tmp_path):
    report, _ = _run(tmp_path, "backend-first")
    assert report == {"tiered": False}


class _Segmented:
    """A stand-in for a loop's :class:`~jfvbeam.programs.Tiers` that runs the compiled loop
    itself and reports "quick" for its first ``quick_calls`` calls (and never upgrades), so
    that ``simulate`` runs in segments of one output interval each (``SEGMENT_S = 0``)."""

    def __init__(self, loop, quick_calls):
        from concurrent.futures import Future

        self.loop, self.quick_calls, self.calls, self.steps = loop, quick_calls, 0, []
        self.quick, self.optimized = Future(), None
        self.quick.set_result(None)
        self.quick_compile_s, self.quick_run_s = float("inf"), 0.0

    def optimized_ready(self):
        return self.calls >= self.quick_calls

    def upgrade(self):
        pass

    def __call__(self, *args):
        self.calls += 1
        self.steps.append(int(args[-1]))
        return self.loop(*args)


@pytest.mark.parametrize("case", ["runs", "fails"])
def test_a_run_in_segments_is_the_uninterrupted_run(case, monkeypatch):
    """simulate's segments (dynamic._run_loop) continue one another as restarts do: the
    same history, status and counters as one call, here with a last interval shorter than
    ``save_every`` (61 steps, outputs every 4) or a run that fails part-way."""
    import jfvbeam as jf
    from jfvbeam.analyses import dynamic
    from test_programs import pendulum

    kw = dict(save_every=4, raise_on_failure=False)
    if case == "runs":
        model, params = pendulum()
    else:  # a tip force of 10 kN from t = 0.031 s, Newton at most 3 iterations, no step cut
        model, params = pendulum(kick=(1e4, 0.031))
        kw.update(newton_options=jf.NewtonOptions(max_iter=3, jacobian_reuse=1), max_cuts=0)
    ref = jf.simulate(model, params, 0.061, 1e-3, **kw)
    if case == "fails":
        assert ref.status == jf.Status.MAX_ITERATIONS and ref.steps == 30
    loop = next(f for k, f in model._cache.items() if isinstance(k, tuple) and k[0] == "dynamic")[1]
    fake = _Segmented(loop, quick_calls=6)
    monkeypatch.setattr(loop, "tiers", lambda *a: fake, raising=False)
    monkeypatch.setattr(dynamic, "SEGMENT_S", 0.0)
    sim = jf.simulate(model, params, 0.061, 1e-3, **kw)
    assert fake.calls > 2 and fake.steps[1:fake.quick_calls] == [4] * (min(fake.calls, fake.quick_calls) - 1)
    for name in ("time", "position", "rotation", "velocity", "angular_velocity", "section_force", "section_moment",
                 "reactions", "kinetic_energy", "strain_energy", "potential_energy", "violation", "iterations"):
        np.testing.assert_array_equal(getattr(sim, name), getattr(ref, name), err_msg=name)
    assert (sim.status, sim.steps, sim.cuts, sim.jacobians) == (ref.status, ref.steps, ref.cuts, ref.jacobians)


def test_the_progress_bar_spans_the_segments(monkeypatch, capsys):
    """In segments, the progress bar counts the run's output intervals, not the segment's:
    the same bar as the single call."""
    import jfvbeam as jf
    from jfvbeam.analyses import dynamic
    from test_programs import pendulum

    model, params = pendulum()
    run = lambda: jf.simulate(model, params, 0.061, 1e-3, save_every=4, progress=True)  # noqa: E731
    run()
    single = capsys.readouterr().err
    loop = next(f for k, f in model._cache.items() if isinstance(k, tuple) and k[0] == "dynamic")[1]
    fake = _Segmented(loop, quick_calls=6)
    monkeypatch.setattr(loop, "tiers", lambda *a: fake, raising=False)
    monkeypatch.setattr(dynamic, "SEGMENT_S", 0.0)
    run()
    assert fake.calls > 2
    assert capsys.readouterr().err == single and single.count("\n") == 1 and "100.0%" in single
