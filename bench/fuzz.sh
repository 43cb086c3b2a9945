#!/usr/bin/env bash
# Fuzzes templar's loaders: each cargo-fuzz target under fuzz/ for SECONDS (wall clock), one
# after the other, seeded with fuzz/corpus/<target>/seed-* (new inputs the fuzzer finds are
# added next to them and ignored by git). Crashes land in fuzz/artifacts/<target>/ and make
# the script exit 1. Prints the CPU seconds each target got, the figure BENCHMARKS.md records.
#
#   bench/fuzz.sh SECONDS [TARGET...]      e.g. nice -n 19 bench/fuzz.sh 900
#
# Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`). The targets are
# built once, then the binaries run directly, so editing the sources meanwhile is safe.
set -euo pipefail

seconds=${1:?usage: bench/fuzz.sh SECONDS [TARGET...]}
shift
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(library contexts world_geojson spec_toml)
fi
cd "$(dirname "$0")/../fuzz"
# -s none: the code under test forbids `unsafe`, so AddressSanitizer buys nothing but slowness.
cargo +nightly fuzz build -s none
bin=target/x86_64-unknown-linux-gnu/release
status=0
for t in "${targets[@]}"; do
    mkdir -p "corpus/$t" "artifacts/$t"
    log="artifacts/$t/fuzz.log"
    # -timeout: an input taking over 10 s is a hang and counts as a crash.
    if ! /usr/bin/time -f "$t: %U s user + %S s system CPU, %e s wall" -o "artifacts/$t/time.txt" \
        "$bin/$t" "corpus/$t" -artifact_prefix="artifacts/$t/" -max_total_time="$seconds" \
        -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 >"$log" 2>&1; then
        echo "$t: CRASH, see fuzz/$log and fuzz/artifacts/$t/"
        status=1
    fi
    cat "artifacts/$t/time.txt"
    grep -E "^stat::number_of_executed_units|^#[0-9]+.*DONE" "$log" | tail -2 || true
done
exit $status
