#!/usr/bin/env bash
# The same scene (a fill batch, piston, settle, discharge) on 1, 2 and 3
# ranks (twice on 2, and 2 x 2 threads) gives the same bits:
# series, fields, particle snapshots and the state saved after the settle
# (h5diff of those groups), and the whole result files, every dataset and
# attribute (compare_results.py: /derived, /stages, /packing, the root's);
# a state saved on 2 ranks resumed on 1 and on 3 gives the bits of the serial
# resume. The lattice silo (lattice_silo.py) has 4352 grains in about 14
# slabs, so every rank owns several and the contacts across their faces are
# computed on both sides (a force pass of pairs straddling a face on each).
# usage: test_mpi_determinism.sh GRANARY MPIEXEC
set -euo pipefail
granary=$1
mpiexec=$2
here=$(cd "$(dirname "$0")" && pwd)
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cd "$dir"
python3 "$here/lattice_silo.py" scene.json

# oversubscribed on a small machine; one thread per rank
mpi() {
    local np=$1
    shift
    "$mpiexec" --allow-run-as-root --oversubscribe --bind-to none -np "$np" "$granary" "$@"
}

fail=0
same() { # what, file a, file b, groups...
    local what=$1 a=$2 b=$3
    shift 3
    for g in "$@"; do
        if ! h5diff -q "$a" "$b" "$g" >/dev/null 2>&1; then
            echo "FAIL: $what: $g differs between $a and $b"
            h5diff -r "$a" "$b" "$g" 2>&1 | grep -v '^attribute' | head -8
            fail=1
        fi
    done
    [ $fail -ne 0 ] || echo "ok: $what"
}
groups=(/observables /fields /particles)

"$granary" run scene.json -o p1.h5 --threads 1 --save-packing p1.state -q
mpi 2 run scene.json -o p2.h5 --threads 1 --save-packing p2.state -q
mpi 2 run scene.json -o p2b.h5 --threads 1 --save-packing p2b.state -q
mpi 3 run scene.json -o p3.h5 --threads 1 --save-packing p3.state -q
rep4=$(mpi 4 run scene.json -o p4.h5 --threads 1 -q)
mpi 2 run scene.json -o p2t2.h5 --threads 2 --no-pin -q
# the saves really happened, and the runs ran their discharge
for f in p1.state p2.state p3.state; do [ -s $f ] || { echo "FAIL: no $f"; exit 1; }; done
h5ls p1.h5/particles/grains/position >/dev/null || { echo "FAIL: no particles"; exit 1; }
same "P=2 as P=1" p1.h5 p2.h5 "${groups[@]}"
same "P=2 twice" p2.h5 p2b.h5 "${groups[@]}"
same "P=3 as P=1" p1.h5 p3.h5 "${groups[@]}"
same "P=4 as P=1" p1.h5 p4.h5 "${groups[@]}"
# the grains are owned by the ranks: rank 0 holds a part of them (its slabs
# and one ghost slab on either side), and its rebuilds received grains from
# the others with their histories (migrate.c)
held=$(printf '%s\n' "$rep4" | sed -n 's/^rank 0 rebuilds *holds \([0-9]*\) of \([0-9]*\) grains, received \([0-9]*\) .*/\1 \2 \3/p')
read -r h_own h_all h_recv <<<"${held:-0 0 0}"
if [ "$h_all" -gt 0 ] && [ "$h_own" -lt "$h_all" ] && [ "$h_own" -gt 0 ] && [ "$h_recv" -gt 0 ]; then
    echo "ok: on 4 ranks rank 0 holds $h_own of $h_all grains and received $h_recv at its rebuilds"
else
    echo "FAIL: on 4 ranks rank 0 should hold a part of the grains and receive some: '$held'"
    fail=1
fi
same "P=2 x 2 threads as P=1" p1.h5 p2t2.h5 "${groups[@]}"
same "state P=2 as P=1" p1.state p2.state /
same "state P=3 as P=1" p1.state p3.state /

# checkpoints restart on any rank count
"$granary" run scene.json -o r1.h5 --threads 1 --packing p1.state -q
"$granary" run scene.json -o r21.h5 --threads 1 --packing p2.state -q
mpi 3 run scene.json -o r23.h5 --threads 1 --packing p2.state -q
same "P=2 state resumed on 1" r1.h5 r21.h5 "${groups[@]}"
same "P=2 state resumed on 3" r1.h5 r23.h5 "${groups[@]}"
# one oblique contact across the face between the 2 ranks (face_pair.py: the
# pair beside grains at rest that only give the slabs their count; the face
# the ranks' first cut puts at 12 mm, which granary run reports: in 120 steps
# no rebuild comes to measure the ranks' speeds and move it)
python3 "$here/face_pair.py" pair.json 0.012 120
"$granary" run pair.json -o q1.h5 --threads 1 -q >/dev/null
faces=$(mpi 2 run pair.json -o q2.h5 --threads 1 -q | grep '^ranks' || true)
case "$faces" in
*"faces at z = 0.012 m"*) echo "ok: the pair straddles the face ($faces)" ;;
*)
    echo "FAIL: the face is not at the pair's contact (z = 0.012 m): '$faces'"
    fail=1
    ;;
esac
if h5dump -d /observables/contacts/value q2.h5 | grep -q '(0): 1'; then
    same "a contact across a face" q1.h5 q2.h5 /observables /particles
else
    echo "FAIL: the pair is not in contact at the start"
    fail=1
fi

# whole files: every dataset and attribute, /derived, /stages, /packing and the
# root's included (h5diff above compares the groups' values); the entries that
# describe the run itself (timings, threads, ranks) are listed, not compared
py=/usr/bin/python3
[ -x "$py" ] || py=python3
whole() { # what, file a, file b
    local out
    if out=$("$py" "$here/compare_results.py" "$2" "$3" 2>&1); then
        echo "ok: $1, whole file: $out"
    else
        echo "FAIL: $1, whole file: $out"
        fail=1
    fi
}
whole "P=2 as P=1" p1.h5 p2.h5
whole "P=2 twice" p2.h5 p2b.h5
whole "P=3 as P=1" p1.h5 p3.h5
whole "P=2 x 2 threads as P=1" p1.h5 p2t2.h5
whole "P=2 state resumed on 3" r1.h5 r23.h5
# a blow-up stops every rank with the serial error (no rank left waiting)
python3 - scene.json <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
s["numerics"]["dt"] = 1e-4
s["numerics"]["check_dt"] = False
json.dump(s, open("bad.json", "w"))
PY
e1=$("$granary" run bad.json -o b1.h5 --threads 1 -q 2>&1 | grep '^error:' || true)
e3=$(timeout 300 "$mpiexec" --allow-run-as-root --oversubscribe --bind-to none -np 3 "$granary" \
    run bad.json -o b3.h5 --threads 1 -q 2>&1 | grep '^error:' || true)
if [ -z "$e1" ] || [ "$e1" != "$e3" ]; then
    echo "FAIL: blow-up on 3 ranks: '$e3', serial: '$e1'"
    fail=1
else
    echo "ok: the same error on 3 ranks: $e3"
fi
# a test that can fail: another seed of the velocities differs
python3 - scene.json <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
s["grains"]["list"]["velocities"][0][0] += 1e-3
json.dump(s, open("other.json", "w"))
PY
"$granary" run other.json -o o1.h5 --threads 1 -q
if h5diff -q p1.h5 o1.h5 /particles >/dev/null 2>&1; then
    echo "FAIL: a changed velocity gives the same particles: the comparison sees nothing"
    fail=1
fi
if "$py" "$here/compare_results.py" p1.h5 o1.h5 >/dev/null 2>&1; then
    echo "FAIL: a changed velocity gives the same whole file: compare_results.py sees nothing"
    fail=1
fi
exit $fail
