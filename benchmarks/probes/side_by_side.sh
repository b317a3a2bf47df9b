#!/bin/bash
# The windmill's first call and run time, two trees side by side, alternating
# (``bash benchmarks/probes/side_by_side.sh <baseline tree> [<tree>]``, e.g. a baseline from
# ``git worktree add /tmp/wt0 <rev>``; the second tree defaults to this one): four cold
# first calls of the rigid-blade windmill in a new cache folder each (the first two then
# again from the caches), two of the elastic one, two runs of windmill_runs.py, the loops'
# kernel counts.  The machine's speed drifts: compare the pairs, not the columns.
set -u
base=$1
here=${2:-$(cd "$(dirname "$0")/../.." && pwd)}
PY=${PYTHON:-python}
run() { t=$1; shift; (cd "$t" && PYTHONPATH="$t" "$@" 2>&1 | grep -v Warn | cut -c1-170); }
for i in 1 2 3 4; do for t in "$base" "$here"; do
  d=$(mktemp -d)
  run "$t" env JFVBEAM_CACHE_DIR="$d" "$PY" benchmarks/probes/first_call_windmill.py rigid
  if [ "$i" -le 2 ]; then echo -n "  cached: "; run "$t" env JFVBEAM_CACHE_DIR="$d" "$PY" benchmarks/probes/first_call_windmill.py rigid; fi
  rm -rf "$d"
done; done
for i in 1 2; do for t in "$base" "$here"; do run "$t" "$PY" benchmarks/probes/first_call_windmill.py elastic; done; done
for i in 1 2; do for t in "$base" "$here"; do run "$t" env JFVBEAM_NO_CACHE=1 "$PY" benchmarks/probes/windmill_runs.py; done; done
for t in "$base" "$here"; do run "$t" "$PY" benchmarks/probes/loop_kernels.py rigid; run "$t" "$PY" benchmarks/probes/loop_kernels.py elastic; done
