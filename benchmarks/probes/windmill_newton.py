"""The in-vacuo windmill (30 rad/s, 2.5 s, dt = 0.005 s) under two Newton settings, side by
side in one process: session 11's example options (``NewtonOptions(jacobian_reuse=2)``, a
fresh Jacobian every other iteration) and ``simulate``'s default (factors kept across
steps, co-rotated with the nodes); ``--no-rotate`` turns the co-rotation off
(``dynamic.ROTATE_KEPT_FACTORS``).  CPU ms per step (best of 2), iterations and Jacobians
per step, growth rate of the hub whirl (``python benchmarks/probes/windmill_newton.py
rigid,elastic [--no-rotate]``)."""
import inspect
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import _bench_env  # noqa: E402,F401

os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
import numpy as np  # noqa: E402

import jfvbeam as jf  # noqa: E402
from jfvbeam.analyses import dynamic  # noqa: E402
from jfvbeam.analyses.stability import growth_rate  # noqa: E402
from jfvbeam.examples import windmill as W  # noqa: E402

DEFAULT = inspect.signature(jf.simulate).parameters["newton_options"].default

if __name__ == "__main__":
    dynamic.ROTATE_KEPT_FACTORS = "--no-rotate" not in sys.argv
    for blades in sys.argv[1].split(","):
        times = {}
        for name, opts in (("reuse 2", jf.NewtonOptions(jacobian_reuse=2)), ("default", DEFAULT)):
            model, params, ids = W.build_windmill(blades, omega=30.0)

            def run():
                return jf.simulate(model, params, t_end=2.5, dt=0.005, save_every=2, newton_options=opts,
                                   raise_on_failure=False)

            t0 = time.perf_counter()
            sim = run()
            first = time.perf_counter() - t0
            times[name] = np.inf
            for _ in range(2):
                t0 = time.process_time()
                sim = run()
                times[name] = min(times[name], time.process_time() - t0)
            out = W.windmill_outputs(sim, ids)
            g = growth_rate(out["time"], out["hub_path"], t_start=0.3, t_stop=2.5)
            print(f"{blades} {name} (co-rotated {dynamic.ROTATE_KEPT_FACTORS}): {sim.status.name}, compile "
                  f"{first - times[name]:.1f} s, {1e3 * times[name] / sim.steps:.2f} ms/step, its "
                  f"{np.sum(sim.iterations) / sim.steps:.2f}, Jacobians {sim.jacobians / sim.steps:.2f}, growth "
                  f"{g.rate:.5f} 1/s, whirl {abs(g.frequency):.5f} Hz", flush=True)
        print(f"{blades}: default / reuse 2 = {times['default'] / times['reuse 2']:.2f}")
