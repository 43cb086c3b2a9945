#!/usr/bin/env bash
# The geometry property sweep (issue 9): WORLDS seeded random worlds across wide spec ranges
# (agent radius 0.05-0.4, 0-40 obstacles of radius 0.05-1.0, scale 1-50 m, 3-30 sides), each
# generated (bounded draws), planned (L*, guidance) and, as a raw world with overlapping
# obstacles, planned again; L* against grid A* on every GRID_EVERY-th world whose grid is at
# most 400,000 cells. Zero failures required; any world over BOUND seconds is listed, any
# over HANG seconds stops the sweep with exit 2.
#
#   bench/geometry_sweep.sh [WORLDS] [THREADS] [OUT]
#   bench/geometry_sweep.sh 100000 2 /tmp/geometry_sweep.json     # the BENCHMARKS.md row
set -euo pipefail
cd "$(dirname "$0")/.."
WORLDS=${1:-100000}
THREADS=${2:-1}
OUT=${3:-/tmp/geometry_sweep.json}
GRID_EVERY=${GRID_EVERY:-20}
BOUND=${BOUND:-1}
HANG=${HANG:-60}
cargo build --release -p templar-nav --example geometry_sweep
tmp="$OUT.tmp.$$"
nice -n 19 target/release/examples/geometry_sweep --worlds "$WORLDS" --threads "$THREADS" \
    --grid-every "$GRID_EVERY" --bound-seconds "$BOUND" --hang-seconds "$HANG" >"$tmp"
mv "$tmp" "$OUT"
cat "$OUT"
