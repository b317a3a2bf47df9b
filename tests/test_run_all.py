"""The one command for every benchmark (``benchmarks/run_all.py``): its headline table read
from result files of known content, and its refusal of an unknown script name.  No
benchmark runs here (they time themselves; ``benchmarks/README.md``)."""
import json
import os
import subprocess
import sys

RUN_ALL = os.path.join(os.path.dirname(__file__), "..", "benchmarks", "run_all.py")


def _run(*args):
    return subprocess.run([sys.executable, RUN_ALL, *args], capture_output=True, text=True, timeout=60)


def test_headlines_come_from_the_result_files(tmp_path):
    (tmp_path / "bench_scaling.json").write_text(json.dumps(dict(
        slopes=dict(chain=1.03, tree=1.07),
        rows=[dict(topology="chain", N=10000, solver="banded", iteration_s=0.2, elements_s=0.03),
              dict(topology="chain", N=100, solver="banded", iteration_s=0.002, elements_s=0.0003)])))
    (tmp_path / "bench_windmill.json").write_text(json.dumps(dict(
        cost=[dict(blades="elastic", air=True, s_per_simulated_s=0.312)])))
    (tmp_path / "bench_compile.json").write_text(json.dumps(dict(first_call=[dict(
        blades="elastic", air=True, caches_off_median_s=4.9, caches_off_min_s=4.2, caches_off_max_s=5.9,
        new_cache_folder=[dict(first_call_s=4.8), dict(first_call_s=2.3), dict(first_call_s=0.9)]), dict(
        blades="rigid", air=False, caches_off_median_s=2.5, caches_off_min_s=2.4, caches_off_max_s=3.0,
        first_process_median_s=2.7, first_process_min_s=2.6, first_process_max_s=3.1,
        new_cache_folder=[dict(first_call_s=2.6), dict(first_call_s=0.7), dict(first_call_s=0.6)])])))
    r = _run("--summary-only", "--results", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "chain 1.03, tree 1.07" in r.stdout
    assert "chain N = 10000: Newton iteration; residual + Jacobian per element: 200 ms, 3 us" in r.stdout
    assert "elastic blades in air: s per simulated s: 0.312" in r.stdout
    assert "4.9 (4.2-5.9) / 0.9 s" in r.stdout  # median (range) with the caches off / the third process
    # since session 29 also the first process on a new cache folder, then the 2nd and 3rd
    assert "rigid windmill: first simulate call" in r.stdout and "2.5 (2.4-3) / 2.7 (2.6-3.1) / 0.7, 0.6 s" in r.stdout
    assert "dynamics" not in r.stdout  # no file, no line


def test_an_unknown_script_is_refused_by_name():
    r = _run("--only", "static,windmil")
    assert r.returncode == 2
    assert "unknown script(s) ['windmil']" in r.stderr
