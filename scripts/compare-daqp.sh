#!/usr/bin/env bash
# stepstack's HQP against DAQP (dual active set, native hierarchies) on the
# very same levels: the standing and cp-step runs are recorded once
# (`cargo bench --bench hqp_replay -- record`), DAQP 0.11.0 is fetched from
# PyPI as its source distribution and built with the small C driver
# benches/daqp/driver.c, and the two programs are alternated ROUNDS times
# (default 10) before the report: medians and p90 of the per-tick solve
# times, whole runs and around the step, and the agreement of the
# solutions. Everything goes to target/; DAQP's code is never committed.
#
#   bash scripts/compare-daqp.sh [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
rounds="${1:-10}"
out=target/hqp-replay
daqp=target/daqp
mkdir -p "$out" "$daqp"
if [ ! -d "$daqp/daqp-0.11.0/csrc" ]; then
    python3 -m pip download daqp==0.11.0 --no-deps --no-binary :all: -d "$daqp" >/dev/null
    tar xzf "$daqp/daqp-0.11.0.tar.gz" -C "$daqp"
fi
src="$daqp/daqp-0.11.0/csrc"
# DAQP's own flags from its setup.py (without its timing code).
cc -O3 -fassociative-math -fno-signed-zeros -fno-trapping-math -I"$src/include" \
    "$src"/src/*.c benches/daqp/driver.c -lm -o "$daqp/driver"
cargo bench --bench hqp_replay --no-run >/dev/null 2>&1
if [ ! -f "$out/cp-step.levels" ]; then
    cargo bench --bench hqp_replay -- record
fi
rm -f "$out"/*.times "$out"/*.x
for round in $(seq "$rounds"); do
    echo "round $round of $rounds"
    cargo bench --bench hqp_replay -- round >/dev/null 2>&1
    for name in standing cp-step; do
        "$daqp/driver" "$out/$name.levels" "$out/$name.daqp"
    done
done
cargo bench --bench hqp_replay -- report 2>/dev/null
