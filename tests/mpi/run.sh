#!/usr/bin/env bash
# The decomposed run under mpirun (issue 19): builds `grist` with the `mpi` feature and checks
#  - the settle bed (tests/mpi/settle.ron) on 1, 2, 3 and 4 processes, on chosen and given
#    brick grids (periodic x and y split too), gives the one-process state hash and thermo.csv;
#  - a failed write on rank 0 stops every process with exit code 1 and one message;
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
# Every column but the wall time.
thermo_of() { cut -d, -f1-4 "$1/thermo.csv"; }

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
