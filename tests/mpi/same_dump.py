"""Whether two particle collections (.pvd) hold the same dumps: the same times and, particle by
particle (matched by id, since a decomposed run's pieces follow the processes), the same
positions and arrays to the bit. Both are read with VTK's own readers (tests/vtk_read.py).

Usage: python3 tests/mpi/same_dump.py ONE.pvd OTHER.pvd; exit code 1 on a difference.
"""
import json
import os
import subprocess
import sys

reader = os.path.join(os.path.dirname(__file__), "..", "vtk_read.py")


def read(pvd):
    out = subprocess.run([sys.executable, reader, pvd], check=True, capture_output=True)
    return json.loads(out.stdout)


def by_id(ds):
    """Each particle's values, keyed by id."""
    n = ds["points"]
    width = {k: len(v) // n for k, v in ds["arrays"].items()} if n else {}
    rows = {}
    for p in range(n):
        row = [ds["xyz"][3 * p:3 * p + 3]]
        for k in sorted(ds["arrays"]):
            w = width[k]
            row.append(ds["arrays"][k][w * p:w * p + w])
        rows[ds["arrays"]["id"][p]] = row
    return rows


one, other = read(sys.argv[1]), read(sys.argv[2])
if [d["time"] for d in one] != [d["time"] for d in other]:
    sys.exit(f"different dump times: {[d['time'] for d in one]} and {[d['time'] for d in other]}")
for a, b in zip(one, other):
    if a["points"] == 0 or by_id(a) != by_id(b):
        sys.exit(f"{a['file']} and {b['file']} differ ({a['points']} and {b['points']} particles)")
print(f"{len(one)} dumps, the same particles to the bit ({one[-1]['points']} in the last)")
