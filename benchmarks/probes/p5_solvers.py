"""P5 per step with the dense and the banded linear solver forced, side by side
(``python benchmarks/probes/p5_solvers.py 8,16,32``): 1 s at dt = 1e-3 s, ms rho_inf 0.6,
the default Newton options, best of 3 after a compiling call; wall and CPU ms per step.
Where ``banded.AUTO_MIN_UNKNOWNS`` comes from."""
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import _bench_env  # noqa: E402,F401

import jfvbeam as jf  # noqa: E402
from bench_dynamics import fresh, p5_model  # noqa: E402

for n in [int(x) for x in (sys.argv[1] if len(sys.argv) > 1 else "8,16,32").split(",")]:
    model, params, _ = p5_model(n)
    row = [n, len(model.free_dofs)]
    for solver in ("dense", "banded"):
        opts = jf.NewtonOptions(xtol=1e-10, max_iter=25, jacobian_reuse=4, linear_solver=solver)
        jf.simulate(model, fresh(params), 1.0, 1e-3, newton_options=opts)
        wall, cpu = 1e9, 1e9
        for _ in range(3):
            t, c = time.perf_counter(), time.process_time()
            s = jf.simulate(model, fresh(params), 1.0, 1e-3, newton_options=opts)
            wall, cpu = min(wall, time.perf_counter() - t), min(cpu, time.process_time() - c)
        row += [wall / s.steps * 1e3, cpu / s.steps * 1e3]
    print("N %3d, %4d free: dense wall / CPU %.3f / %.3f ms, banded %.3f / %.3f ms" % tuple(row), flush=True)
