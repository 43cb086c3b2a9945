#!/usr/bin/env bash
# Sets up a private virtualenv with MDP (Modular toolkit for Data Processing) and runs the
# GNG comparison against templar's `gng` crate. Not part of CI.
#
# Usage: bench/peers/mdp_gng.sh [DATA.npy]
#   Without an argument, generates bench/peers/synthetic_30000x32.npy (fixed seed).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="$here/.venv"
python="${PYTHON:-python3.11}"
command -v "$python" >/dev/null || python=python3

if [ ! -x "$venv/bin/python" ]; then
    "$python" -m venv "$venv"
    "$venv/bin/pip" install --quiet --upgrade pip
    # MDP 3.6 uses numpy aliases removed in numpy 1.24.
    "$venv/bin/pip" install --quiet 'mdp==3.6' 'numpy<1.24'
fi

data="${1:-$here/synthetic_30000x32.npy}"
if [ ! -f "$data" ]; then
    "$venv/bin/python" "$here/mdp_vs_templar.py" --generate "$data"
fi

echo "== MDP GrowingNeuralGasNode =="
"$venv/bin/python" "$here/mdp_vs_templar.py" "$data"
echo "== templar gng (crates/gng/examples/fit_npy.rs) =="
(cd "$root" && cargo run --quiet --release -p gng --example fit_npy -- "$data")
