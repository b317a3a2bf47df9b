"""First-call cost of a small multibody scene: a 2-element arm on a revolute hinge with a
spherical link to a bob (bodies, gravity), 20 then 40 steps of 1 ms (a new run length
recompiles only the stepping loop).  Compare two trees side by side with
``PYTHONPATH=<tree> python benchmarks/probes/first_call_pendulum.py``."""

import os
import time

os.environ.setdefault("JFVBEAM_NO_CACHE", "1")

import numpy as np  # noqa: E402

import jfvbeam as jf  # noqa: E402


def pendulum():
    """``(model, params)`` of the probe scene."""
    sec = jf.Section.from_constants(1e7, 1e6, 1e6, 1e3, 1e3, 1e3,
                                    mass=jf.MassProperties(1.0, (0.0, 0.0), np.diag([2e-4, 1e-4, 1e-4])))
    b = jf.ModelBuilder()
    ids = b.add_beam_line("arm", (0, 0, 0), (1, 0, 0), 2, sec)
    b.add_node("bob", (1.2, 0, 0))
    b.add_revolute_hinge("pivot", ids[0], None, axis=(0, 1, 0))
    b.add_spherical_hinge("link", ids[-1], "bob")
    b.add_body(ids[-1], 0.5)
    b.add_body("bob", 0.2, inertia=np.diag([1e-3, 1e-3, 1e-3]))
    b.set_gravity((0, 0, -9.81))
    return b.build()


if __name__ == "__main__":
    model, params = pendulum()
    for T in (0.02, 0.04, 0.04):
        t = time.perf_counter()
        s = jf.simulate(model, params, T, 1e-3)
        print(T, s.status.name, f"{time.perf_counter() - t:.2f} s", s.position[-1, -1])
