#!/usr/bin/env bash
# The paper's study through the service, the way a user runs it: granaryd is
# started on a free loopback port with a data folder of its own, the sweep
# W/W_D in {0, 4, 20, 35, 114} of tests/repro/scene.json is submitted to
# /processes/silo-sweep/execution, and once every child has finished its views
# (summary, flow, series, blocks, fields, profiles) are fetched over HTTP into
# tests/repro/out/; analyse.py then writes REPRO.md, its CSV tables and PNG
# figures. About an hour on two cores (README.md).
#
#   tests/repro/run.sh            run the sweep, fetch, analyse
#   tests/repro/run.sh analyse    analyse what out/ holds again
# REPRO_SCENE, REPRO_OUT and REPRO_REPORT choose another scene, data folder
# and report folder (a quick trial of the pipeline on a small silo).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
top=$(cd "$here/../.." && pwd)
build=${GRANARY_BUILD:-$top/build}
out=${REPRO_OUT:-$here/out}
scene=${REPRO_SCENE:-$here/scene.json}
report=${REPRO_REPORT:-$here}
py=/usr/bin/python3

if [ "${1:-}" != analyse ]; then
    [ -x "$build/server/granaryd" ] || { echo "build first: ./deploy/test or cmake --build build"; exit 2; }
    rm -rf "$out"
    mkdir -p "$out/var"
    "$build/server/granaryd" --listen 127.0.0.1:0 --port-file "$out/port" --data-dir "$out/var" \
        --jobs "${REPRO_JOBS:-2}" --threads "${REPRO_THREADS:-1}" --max-steps 1e9 \
        >"$out/granaryd.log" 2>&1 &
    pid=$!
    trap 'kill $pid 2>/dev/null; wait $pid 2>/dev/null || true' EXIT
    for _ in $(seq 100); do [ -s "$out/port" ] && break; sleep 0.1; done
    url=http://127.0.0.1:$(cat "$out/port")
    "$py" "$here/fetch.py" "$url" "$scene" "$out"
    kill $pid
    wait $pid 2>/dev/null || true
    trap - EXIT
fi
"$py" "$here/analyse.py" "$out" "$report"
