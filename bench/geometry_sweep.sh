#!/usr/bin/env bash
# The geometry property sweep (issue 9): WORLDS seeded random worlds across wide spec ranges
# (agent radius 0.05-0.4, 0-40 obstacles of radius 0.05-1.0, scale 1-50 m, 3-30 sides), each
# generated (bounded draws), planned (L*, guidance) and, as a raw world with overlapping
# obstacles, planned again; L* against grid A* on every GRID_EVERY-th world whose grid is at
# most 400,000 cells. Zero failures required; any world over BOUND seconds (wall) is listed,
# any over HANG seconds of its worker's CPU time (or WALL_HANG seconds of wall time, a far
# backstop) stops the sweep with exit 2. CPU time, so that a chunk niced behind builds is not
# taken for a hang: a world that really hangs spins, and its CPU time passes any budget.
#
# Runs in chunks of CHUNK worlds, one JSON file each under OUT_DIR (written atomically); a
# rerun skips the chunks already done, so an interrupted sweep resumes. The totals of all
# chunks are printed at the end (and written to OUT_DIR/total.json).
#
#   bench/geometry_sweep.sh [WORLDS] [THREADS] [OUT_DIR]
#   bench/geometry_sweep.sh 100000 2 /tmp/geometry_sweep      # the BENCHMARKS.md row
set -euo pipefail
cd "$(dirname "$0")/.."
WORLDS=${1:-100000}
THREADS=${2:-1}
OUT_DIR=${3:-/tmp/geometry_sweep}
CHUNK=${CHUNK:-5000}
GRID_EVERY=${GRID_EVERY:-20}
BOUND=${BOUND:-1}
HANG=${HANG:-60}
WALL_HANG=${WALL_HANG:-3600}
cargo build --release -p templar-nav --example geometry_sweep
mkdir -p "$OUT_DIR"
for ((first = 0; first < WORLDS; first += CHUNK)); do
    count=$((WORLDS - first < CHUNK ? WORLDS - first : CHUNK))
    out="$OUT_DIR/chunk-$first-$count.json"
    [[ -e $out ]] && continue
    # Exit 1 (failures, listed in the chunk) does not stop the sweep; 2 (a hang) does.
    status=0
    nice -n 19 target/release/examples/geometry_sweep --first "$first" --worlds "$count" \
        --threads "$THREADS" --grid-every "$GRID_EVERY" --bound-seconds "$BOUND" \
        --hang-seconds "$HANG" --wall-hang-seconds "$WALL_HANG" >"$out.tmp" || status=$?
    [[ $status -le 1 ]] || { echo "chunk $first: exit $status" >&2; exit "$status"; }
    mv "$out.tmp" "$out"
done
python3 - "$OUT_DIR" <<'PY'
import glob, json, os, sys
chunks = [json.load(open(p)) for p in sorted(glob.glob(os.path.join(sys.argv[1], "chunk-*.json")))]
total = {k: sum(c[k] for c in chunks) for k in ["worlds", "generated", "refused_by_draw_budget",
         "raw_planned", "raw_connected", "grid_checked", "grid_within_bound", "grid_disconnected",
         "seconds"]}
total["chunks"] = len(chunks)
total["max_world_seconds"] = max(c["max_world_seconds"] for c in chunks)
total["slow_worlds"] = [w for c in chunks for w in c["slow_worlds"]]
total["failures"] = [f for c in chunks for f in c["failures"]]
text = json.dumps(total, indent=2)
open(os.path.join(sys.argv[1], "total.json.tmp"), "w").write(text)
os.replace(os.path.join(sys.argv[1], "total.json.tmp"), os.path.join(sys.argv[1], "total.json"))
print(text)
sys.exit(1 if total["failures"] else 0)
PY
