"""First-call cost of the windmill (``python benchmarks/probes/first_call_windmill.py rigid
[air] [defaults]``; ``air``: in air as ``bench_compile.py`` builds it, 20 m/s, 2 deg collective,
the generator torque balancing the aerodynamic one; ``defaults``: ``simulate``'s Newton
options, as ``windmill.run_case`` runs it, instead of ``NewtonOptions(jacobian_reuse=2)``):
1 s at dt = 0.005 s (a tiered loop: on its quick executable), then, once the optimised
executable compiled in the background is ready (the wait printed), a run of the same length, one of a nearby length (1.1 s: 110 outputs, in the same output
bucket as 100, no compilation) and of a new length (2 s, another bucket: the loop
recompiles).  Compare two
trees side by side with ``PYTHONPATH=<tree> python ...``.  The persistent compilation cache
is off unless ``JFVBEAM_CACHE_DIR`` is set: run twice with a new directory for the cached
first call.  The first call's CPU time (both cores) is printed beside its wall time: on a
VM whose speed drifts, the steadier of the two."""
import os, sys, time
if not os.environ.get("JFVBEAM_CACHE_DIR"):
    os.environ["JFVBEAM_NO_CACHE"] = "1"
t0 = time.perf_counter()
import jfvbeam as jf
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_compile import _windmill  # noqa: E402
blades, air, defaults = sys.argv[1], "air" in sys.argv[2:], "defaults" in sys.argv[2:]
model, params, ids = _windmill(blades, air)  # as bench_compile.py builds them
opts = {} if defaults else dict(newton_options=jf.NewtonOptions(jacobian_reuse=2))
t, c = time.perf_counter(), time.process_time(); s = jf.simulate(model, params, 1.0, 0.005, save_every=2, **opts); first, cpu = time.perf_counter()-t, time.process_time()-c
from jfvbeam import programs
t = time.perf_counter()
if hasattr(programs, "optimise"):  # tiered loops: wait for the optimised code (compiled in the background)
    programs.optimise()
wait = time.perf_counter() - t
t = time.perf_counter(); s = jf.simulate(model, params, 1.0, 0.005, save_every=2, **opts); run = time.perf_counter()-t
t = time.perf_counter(); s1 = jf.simulate(model, params, 1.1, 0.005, save_every=2, **opts); near = time.perf_counter()-t
t = time.perf_counter(); s2 = jf.simulate(model, params, 2.0, 0.005, save_every=2, **opts); other = time.perf_counter()-t
print(f"{jf.__file__.split('/jfvbeam/')[0]} {blades}{' in air' if air else ''}{' (defaults)' if defaults else ''}: first call {first:.1f} s (CPU {cpu:.1f} s), optimised code {wait:.1f} s later, run {run:.2f} s, compile {first-run:.1f} s; 1.1 s run {near:.2f} s; new length first call {other:.1f} s; hub {s.position[-1, model.node(ids['hub'])]}")
