#!/bin/sh
# The speed benchmark in one command: the scaled silo in Granary and in
# LIGGGHTS on 1 and 2 cores, the single-contact equivalence cases, cost
# against size and the time-step / stiffness study; writes tests/bench/RESULTS.md.
#
#   tests/bench/run.sh [PART...] [--out DIR] [--redo STEP...] [--max-size N]
#
# PART: liggghts granary contacts sizes work resultsize dtstudy savings profile
# memory interleave report, or all (the default).
# Finished parts are kept in DIR/results/*.json (default build-bench/bench)
# and not run again; `report` alone rebuilds RESULTS.md from them.
# Needs: liggghts and openmpi-bin (Debian liggghts), python3-numpy,
# python3-h5py, python3-matplotlib, time, linux-perf (the profile part; skipped
# without it), valgrind (the work part; skipped without it); the granary CLI
# from a build tree (build-bench/ or build/) or $GRANARY.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
# Debian's python3 has the numpy/h5py/matplotlib packages; a python3 earlier on
# PATH (a virtualenv, pyenv) may not.
py=/usr/bin/python3
[ -x "$py" ] || py=python3
exec "$py" "$here/py/bench.py" "$@"
