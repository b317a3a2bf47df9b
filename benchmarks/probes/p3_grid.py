"""P3 error and run time of extra jfvbeam grid points, measured as ``bench_peers.py`` does
(same reference, error measure and timing), without the peers:
``python benchmarks/probes/p3_grid.py consistent:8:ms:8e-4 lumped:10:ms:1e-3 ...``
(inertia:N:integrator:dt; rho_inf 0.6; dt must divide 1 s)."""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import bench_peers as bp  # noqa: E402  (sets the benchmark environment)

if __name__ == "__main__":
    t_ref, uy_ref = bp.load_reference()[:2]
    cases = [(i, int(n), k, float(dt)) for i, n, k, dt in (a.split(":") for a in sys.argv[1:])]
    bp.jf_p3(cases, t_ref, uy_ref)
