#!/usr/bin/env bash
# Runs a push map as N independent slices and merges them: what a batch
# engine (a Slurm job array, a Kubernetes indexed Job) does across machines,
# here one slice after another on this machine. Each slice is the command a
# batch engine runs with its own index I in 0..N-1; the merge runs once all
# are done. Usage: scripts/push-map-slices.sh [N] [OUT] [push-map flags...]
#   scripts/push-map-slices.sh 4 out/sliced --directions 8 --resolution 1
set -euo pipefail
slices=${1:-4}
out=${2:-out/push_map_sliced}
shift $(( $# > 2 ? 2 : $# ))
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin=target/release/stepstack
mkdir -p "$out"
folders=()
for ((i = 0; i < slices; i++)); do
    "$bin" push-map "$@" --shard "$i/$slices" --jobs 1 --out "$out/slice_$i" > "$out/slice_$i.log"
    folders+=("$out/slice_$i")
done
"$bin" push-map --merge "${folders[@]}" --out "$out/merged"
