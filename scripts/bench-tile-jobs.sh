#!/bin/bash
# Tile jobs against the one-machine run: plan time and memory, the jobs in a
# shell loop, on a local Dask cluster with 1 and 2 workers (one thread each,
# RAYON_NUM_THREADS=1), and `skylit tiles` itself, on one generated city.
#
#   scripts/bench-tile-jobs.sh SKYLIT CITY.gml WORK [PYTHON]
#
# CITY from scripts/make_big_city.py; PYTHON defaults to target/pyenv's.
# Prints one line per step: wall seconds, CPU seconds, peak RSS.
set -euo pipefail
skylit=$(realpath "$1"); city=$(realpath "$2"); work=$3
python=${4:-$PWD/target/pyenv/bin/python3}
flags=(--texel-size 2 --rays 16)
export RAYON_NUM_THREADS=1
rm -rf "$work"; mkdir -p "$work"
measure() { # name, command...
    local name=$1; shift
    /usr/bin/time -f "$name: %e s wall, %U+%S s CPU, %M KB peak" "$@" >"$work/$name.out" 2>"$work/$name.err" || { tail "$work/$name.err"; exit 1; }
    tail -1 "$work/$name.err"
}
measure plan "$skylit" tiles plan "$city" -o "$work/loop" "${flags[@]}" -q
jobs=$(head -1 "$work/plan.out" | cut -d' ' -f1)
echo "jobs: $jobs"
measure shell-loop bash -c "for k in \$(seq 0 $((jobs - 1))); do '$skylit' tiles run '$work/loop' --job \$k -q || exit 1; done && '$skylit' tiles finish '$work/loop'"
for n in 1 2; do
    "$skylit" tiles plan "$city" -o "$work/dask$n" "${flags[@]}" -q >/dev/null
    dask=$(dirname "$python")/dask
    "$dask" scheduler --host 127.0.0.1 --port 0 --no-dashboard --scheduler-file "$work/s$n.json" >/dev/null 2>&1 &
    pids=($!)
    while [ ! -f "$work/s$n.json" ]; do sleep 0.1; done
    for _ in $(seq "$n"); do
        "$dask" worker --nthreads 1 --no-nanny --host 127.0.0.1 --no-dashboard --scheduler-file "$work/s$n.json" >/dev/null 2>&1 &
        pids+=($!)
    done
    address=$("$python" -c "import json,sys; print(json.load(open(sys.argv[1]))['address'])" "$work/s$n.json")
    measure "dask-$n-workers" "$python" python/skylit_dask/skylit_dask.py "$work/dask$n" --scheduler "$address" --skylit "$skylit"
    kill "${pids[@]}"; wait "${pids[@]}" 2>/dev/null || true
done
measure one-machine "$skylit" tiles "$city" -o "$work/one" "${flags[@]}" -q
for d in loop dask1 dask2; do
    diff -r "$work/one" "$work/$d" >/dev/null && echo "$d: same bytes as one-machine" || echo "$d: DIFFERS"
done
du -sb "$work/one/content" "$work/one/.skylit" "$work/one/plan.json"
