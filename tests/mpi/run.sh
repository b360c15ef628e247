#!/usr/bin/env bash
# The decomposed run under mpirun (issue 19): builds `grist` with the `mpi` feature and checks
#  - the settle bed (tests/mpi/settle.ron) on 1, 2, 3 and 4 processes, on chosen and given
#    brick grids (periodic x and y split too), gives the one-process state hash and thermo.csv;
#  - so do the periodic chute (tests/mpi/chute.ron), its flow crossing the periodic boundary,
#    and a pour into a packed bed with an outlet and an inventory (tests/mpi/pour.ron);
#  - so does a turning mesh silo with its per-triangle loads (tests/mpi/silo.ron);
#  - so do the shortened drum pipeline (tests/mpi/drum_sample.ron, drum_extrapolate.ron) and
#    the settle bed without contacts, and the extrapolation's correlated walk next to
#    contacts, with the same state file, bed CSV, Euler dumps and residence CSV;
#  - restart files written on 2 processes (settle, drum, pour, silo, extrapolation, the walk
#    next to contacts) resume on 1 and 3
#    to the uninterrupted run;
#  - a failed write on rank 0 stops every process with exit code 1 and one message;
#  - a non-finite value on one process stops every process and leaves last_good.restart;
#  - a process that dies makes mpirun end the others non-zero within 10 s.
# Needs an MPI library and libclang (Debian: libopenmpi-dev openmpi-bin libclang-dev); CI
# installs them (.ci/run). Run from the repository root: bash tests/mpi/run.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --profile test --features mpi --bin grist
grist="$PWD/target/debug/grist"
scenario="$PWD/tests/mpi/settle.ron"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mpi() { timeout 600 mpirun --allow-run-as-root --oversubscribe -np "$@"; }
hash_of() { grep -o '"state_hash": "[0-9a-f]*"' "$1/summary.json"; }
# The first four columns (step, time, particles, kinetic energy), and every column but the
# wall time.
thermo_of() { cut -d, -f1-4 "$1/thermo.csv"; }
nowall() { sed 's/,[^,]*$//' "$1/thermo.csv"; }

"$grist" run "$scenario" --out "$work/one" --quiet --threads 1 2>/dev/null
want=$(hash_of "$work/one")
echo "one process: $want"
for case in "1 -" "2 -" "3 -" "4 -" "2 2x1x1" "4 2x2x1" "3 1x1x3" "4 1x2x2"; do
    read -r n grid <<<"$case"
    procs=()
    [ "$grid" != "-" ] && procs=(--procs "$grid")
    out="$work/np$n-$grid"
    mpi "$n" "$grist" run "$scenario" --out "$out" --quiet --threads 1 "${procs[@]}" 2>/dev/null
    got=$(hash_of "$out")
    if [ "$got" != "$want" ] || ! diff -q <(thermo_of "$work/one") <(thermo_of "$out") >/dev/null; then
        echo "FAIL: $n processes ($grid): $got, thermo:" >&2
        diff <(thermo_of "$work/one") <(thermo_of "$out") >&2 || true
        exit 1
    fi
    echo "$n processes ($grid): the same state hash and thermo.csv"
done

# The periodic chute (tests/mpi/chute.ron): the flowing bed crosses the periodic boundary in
# x from the last brick into the first, on bricks along x and on a 2x2 grid. The pour
# (tests/mpi/pour.ron): each pour's overlap test sees the beads of every process near its
# region, the poured beads take the one-process ids and places, and the outlet and the
# inventory give the one-process scalars (thermo.csv's every column but the wall time).
grids() { [ "$1" = chute ] && echo "2:2x1x1 3:3x1x1 4:2x2x1 4:-" || echo "2:- 3:1x1x3 4:2x2x1 4:1x2x2"; }
for fixture in chute pour; do
    ron="$PWD/tests/mpi/$fixture.ron"
    "$grist" run "$ron" --out "$work/$fixture-one" --quiet --threads 1 2>/dev/null
    for case in $(grids $fixture); do
        n=${case%%:*} grid=${case#*:}
        procs=()
        [ "$grid" != "-" ] && procs=(--procs "$grid")
        out="$work/$fixture-np$n-$grid"
        mpi "$n" "$grist" run "$ron" --out "$out" --quiet --threads 1 "${procs[@]}" 2>/dev/null
        if [ "$(hash_of "$out")" != "$(hash_of "$work/$fixture-one")" ] || ! diff -q <(nowall "$work/$fixture-one") <(nowall "$out") >/dev/null; then
            echo "FAIL: $fixture on $n processes ($grid): $(hash_of "$out")" >&2
            exit 1
        fi
    done
    echo "$fixture on 2 to 4 processes ($(grids $fixture)): the same state hash and thermo.csv"
done

# Everything above the DEM core: the rotating drum sampled until its steady state converges
# (Euler averaging, steady-state detection, RunUntil, SaveState, WriteParticles, both dumps),
# and the extrapolation through a stored steady state (no contacts: the correlated walk, the
# boundary force, the density correction, the own averaging, Mixing, Residence), and the settle bed
# without contacts. Each on 1 to 4 processes gives the one-process state hash, thermo.csv
# (every column but the wall time) and, where written, the same state file, bed, Euler
# dumps and residence CSV to the byte. Without contacts, a pour's beads go to the owners of
# their ids.
same_run() {
    local name=$1 want=$2 got=$3
    shift 3
    if [ "$(hash_of "$want")" != "$(hash_of "$got")" ] || ! diff -q <(nowall "$want") <(nowall "$got") >/dev/null; then
        echo "FAIL: $name: $(hash_of "$got") against $(hash_of "$want"), thermo:" >&2
        diff <(nowall "$want") <(nowall "$got") >&2 || true
        exit 1
    fi
    for file in "$@"; do
        if ! diff -rq "$want/$file" "$got/$file" >&2; then
            echo "FAIL: $name: $file differs" >&2
            exit 1
        fi
    done
}
contact_free="$work/contact_free.ron"
grep -v "Contacts(" "$scenario" >"$contact_free"
pour_free="$work/pour_free.ron"
grep -v "Contacts(" tests/mpi/pour.ron >"$pour_free"
# The extrapolation's correlated walk next to contacts, at a DEM time step for 1,000 steps:
# a bead that moves to another process takes its fluctuation along.
sed -e 's/dt: 7e-3,/dt: 1e-5,/' \
    -e 's|        AddForceSteadyState(|        Contacts(model: HertzMindlin, skin: 4e-4),\n&|' \
    -e 's|Run(time: 1.4), // 200 steps|Run(steps: 1000),|' \
    -e "s|\"\.\./\.\./assets|\"$PWD/assets|g" tests/mpi/drum_extrapolate.ron >"$work/walk_contacts.ron"
grep -q "Contacts(" "$work/walk_contacts.ron"
for fixture in drum_sample drum_extrapolate contact_free pour_free walk_contacts; do
    ron="$PWD/tests/mpi/$fixture.ron"
    [ "$fixture" = contact_free ] && ron="$contact_free"
    [ "$fixture" = pour_free ] && ron="$pour_free"
    [ "$fixture" = walk_contacts ] && ron="$work/walk_contacts.ron"
    files=()
    [ "$fixture" = drum_sample ] && files=(drum_steady.state drum_bed.csv euler)
    [ "$fixture" = drum_extrapolate ] && files=(residence.csv)
    [ "$fixture" = walk_contacts ] && files=(residence.csv)
    "$grist" run "$ron" --out "$work/$fixture-one" --quiet --threads 1 2>/dev/null
    for n in 1 2 3 4; do
        mpi "$n" "$grist" run "$ron" --out "$work/$fixture-np$n" --quiet --threads 1 2>/dev/null
        same_run "$fixture on $n processes" "$work/$fixture-one" "$work/$fixture-np$n" "${files[@]}"
    done
    echo "$fixture on 1 to 4 processes: the same state hash, thermo.csv ${files[*]}"
done
# Mesh walls (tests/mpi/silo.ron: a turning STL silo, its bed cut by the brick boundaries):
# the one-process state hash, thermo.csv with the load on the mesh, and the same per-triangle
# loads in every DumpMesh file, to the byte.
"$grist" run tests/mpi/silo.ron --out "$work/silo-one" --quiet --threads 1 2>/dev/null
for case in 2:2x1x1 3:1x1x3 4:2x2x1 4:1x2x2; do
    n=${case%%:*} grid=${case#*:}
    mpi "$n" "$grist" run tests/mpi/silo.ron --out "$work/silo-np$n-$grid" --quiet --threads 1 \
        --procs "$grid" 2>/dev/null
    same_run "silo on $n processes ($grid)" "$work/silo-one" "$work/silo-np$n-$grid" mesh
done
echo "silo (mesh walls) on 2 to 4 processes: the same state hash, thermo.csv and mesh dumps"

# The drum's bed falls into the lower half of its domain: the moved brick boundaries keep
# the largest process's share within 1.25 times the mean.
python3 - "$work/drum_sample-np2/summary.json" "$work/drum_sample-np4/summary.json" <<'PY'
import json, sys
for path in sys.argv[1:]:
    counts = [p["particles"] for p in json.load(open(path))["processes"]]
    assert max(counts) * len(counts) <= 1.25 * sum(counts), f"{path}: uneven {counts}"
    print("drum_sample balanced:", counts)
PY

# The drum's particle dump on 3 processes, read by VTK's reader as one data set.
python3 tests/mpi/same_dump.py "$work/drum_sample-one/particles.pvd" "$work/drum_sample-np3/particles.pvd"

# The particle dump in pieces: rank 0's .pvtu over one .vtu per process, which VTK's reader
# opens as one data set with the one-process dump's particles.
dumped="$work/dumped.ron"
sed -e 's/Gravity(g: (0.0, 0.0, -9.81)),/&\n        DumpParticles(every: 300),/' "$scenario" >"$dumped"
"$grist" run "$dumped" --out "$work/dump1" --quiet --threads 1 2>/dev/null
mpi 3 "$grist" run "$dumped" --out "$work/dump3" --quiet --threads 1 --procs 1x1x3 2>/dev/null
python3 tests/mpi/same_dump.py "$work/dump1/particles.pvd" "$work/dump3/particles.pvd"

# Restart files across process counts: written on 2 processes after the bed has reached the
# floor (step 3,600), resumed on 1 and on 3, each equal to the uninterrupted run.
restarting="$work/restarting.ron"
sed -e 's/stages: \[Run(steps: 600)\]/stages: [Run(steps: 3600), WriteRestart(path: "mid.restart"), Run(steps: 400)]/' \
    "$scenario" >"$restarting"
grep -q "WriteRestart" "$restarting"
"$grist" run "$restarting" --out "$work/rs1" --quiet --threads 1 2>/dev/null
want=$(hash_of "$work/rs1")
mpi 2 "$grist" run "$restarting" --out "$work/rs2" --quiet --threads 1 2>/dev/null
"$grist" resume "$work/rs2/mid.restart" --out "$work/rs2to1" --quiet --threads 1 2>/dev/null
mpi 3 "$grist" resume "$work/rs2/mid.restart" --out "$work/rs2to3" --quiet --threads 1 2>/dev/null
for out in rs2 rs2to1 rs2to3; do
    if [ "$(hash_of "$work/$out")" != "$want" ]; then
        echo "FAIL: $out: $(hash_of "$work/$out"), not $want" >&2
        exit 1
    fi
done
echo "a restart file of 2 processes resumed on 1 and on 3: the uninterrupted run's state hash"
# The same with the averages, the steady-state test and the saved state (the drum), and with
# the correlated walk's fluctuations and the density correction (the extrapolation).
restart_case() {
    local name=$1 edit=$2 ron="$work/$1-restarting.ron" src="tests/mpi/$1.ron"
    shift 2
    [ -f "$work/$name.ron" ] && src="$work/$name.ron"
    sed -e "$edit" -e "s|\"\.\./\.\./assets|\"$PWD/assets|g" "$src" >"$ron"
    grep -q "WriteRestart" "$ron"
    "$grist" run "$ron" --out "$work/$name-rs1" --quiet --threads 1 2>/dev/null
    mpi 2 "$grist" run "$ron" --out "$work/$name-rs2" --quiet --threads 1 2>/dev/null
    "$grist" resume "$work/$name-rs2/mid.restart" --out "$work/$name-rs2to1" --quiet --threads 1 2>/dev/null
    mpi 3 "$grist" resume "$work/$name-rs2/mid.restart" --out "$work/$name-rs2to3" --quiet --threads 1 2>/dev/null
    for out in rs2 rs2to1 rs2to3; do
        same_run "$name restarted ($out)" "$work/$name-rs1" "$work/$name-$out" "$@"
    done
    echo "$name: a restart file of 2 processes resumed on 1 and on 3: the uninterrupted run"
}
restart_case drum_sample 's|Run(time: 0.03),|Run(time: 0.03), Run(steps: 2000), WriteRestart(path: "mid.restart"),|'
# The pour resumed at step 304, whose outlet deletes a bead while every process still holds
# the whole restored bed: it is counted once.
restart_case pour 's|Run(steps: 600)|Run(steps: 303), WriteRestart(path: "mid.restart"), Run(steps: 297)|'
restart_case walk_contacts 's|Run(steps: 1000),|Run(steps: 500), WriteRestart(path: "mid.restart"), Run(steps: 500),|' residence.csv
# The silo resumed mid-flow: each bead's mesh contact histories travel in the restart file.
restart_case silo 's|Run(steps: 3000)|Run(steps: 1500), WriteRestart(path: "mid.restart"), Run(steps: 1500)|'
restart_case drum_extrapolate 's|Run(time: 1.4), // 200 steps|Run(steps: 100), WriteRestart(path: "mid.restart"), Run(steps: 100)|' residence.csv

# A non-finite value on the one process that owns particle 5 (examples/nan_on_one_process.rs),
# before any restart file (the replay starts from the scenario) and after a periodic one (the
# replay resumes it): every process stops with exit 1, the message is printed once, and
# last_good.restart, replayed on the same processes, resumes on 1 and on 3 processes to the
# run that never failed.
cargo build --profile test --features mpi --example nan_on_one_process
nan="$PWD/target/debug/examples/nan_on_one_process"
periodic="$work/periodic.ron"
sed -e 's/Gravity(g: (0.0, 0.0, -9.81)),/&\n        Restart(every: 200, path: "periodic.restart"),/' "$scenario" >"$periodic"
grep -q "Restart(every" "$periodic"
for case in "$scenario 150" "$periodic 350"; do
    read -r ron at <<<"$case"
    out="$work/nan$at"
    set +e
    mpi 2 "$nan" "$ron" "$out" "$at" 2>"$work/nan_err"
    code=$?
    set -e
    messages=$(grep -c "non-finite at step $at" "$work/nan_err" || true)
    if [ "$code" -ne 1 ] || [ "$messages" -ne 1 ] || ! [ -f "$out/last_good.restart" ]; then
        echo "FAIL: a non-finite value at step $at gave exit $code and $messages messages:" >&2
        cat "$work/nan_err" >&2
        exit 1
    fi
    "$grist" resume "$out/last_good.restart" --out "$out-to1" --quiet --threads 1 2>/dev/null
    mpi 3 "$grist" resume "$out/last_good.restart" --out "$out-to3" --quiet --threads 1 2>/dev/null
    for got in "$out-to1" "$out-to3"; do
        if [ "$(hash_of "$got")" != "$(hash_of "$work/one")" ]; then
            echo "FAIL: last_good.restart of step $((at - 1)) resumed: $(hash_of "$got")" >&2
            exit 1
        fi
    done
done
echo "a non-finite value on one of 2 processes: exit 1, one message, last_good.restart resumes on 1 and 3"

# A write that fails on rank 0 only (thermo.csv is a folder): every process exits 1, the
# message is printed once.
out="$work/unwritable"
mkdir -p "$out/thermo.csv"
set +e
timeout 60 mpirun --allow-run-as-root --oversubscribe -np 3 "$grist" run "$scenario" --out "$out" --quiet --threads 1 2>"$work/err"
code=$?
set -e
messages=$(grep -c "thermo.csv" "$work/err" || true)
if [ "$code" -ne 1 ] || [ "$messages" -ne 1 ]; then
    echo "FAIL: a failed write gave exit $code and $messages messages:" >&2
    cat "$work/err" >&2
    exit 1
fi
echo "a write failing on rank 0: exit 1 on every process, one message"

# A process that dies: the others end within 10 s, non-zero.
long="$work/long.ron"
sed -e 's/Run(steps: 600)/Run(steps: 1000000)/' "$scenario" >"$long"
set +e
mpirun --allow-run-as-root --oversubscribe -np 2 "$grist" run "$long" --out "$work/killed" \
    --quiet --threads 1 2>/dev/null &
launcher=$!
sleep 4
pkill -KILL -f "grist run $long" -n
started=$SECONDS
timeout 10 tail --pid=$launcher -f /dev/null
waited=$?
wait $launcher
code=$?
set -e
if [ "$waited" -ne 0 ] || [ "$code" -eq 0 ]; then
    echo "FAIL: after a process died mpirun ran on (waited $waited, exit $code)" >&2
    kill -- -$launcher 2>/dev/null || true
    exit 1
fi
echo "a process killed: mpirun ended in $((SECONDS - started)) s with exit $code"
echo "mpi: all passed"
