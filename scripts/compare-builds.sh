#!/usr/bin/env bash
# The tick benchmark of two builds in one run: a base commit and the
# working tree, each built on its own, their runs alternated (base first
# in odd rounds, second in even ones) so that a change in the machine's
# load falls on both. Prints, per stack, the range of the medians over
# the rounds for each build, and for the cp-step reach its p90 and p99.
# On a shared machine whose medians move between runs, compare the
# instruction counts too (scripts/count-instructions.sh).
#
#   bash scripts/compare-builds.sh BASE [ROUNDS]
#
# BASE is any commit git knows (a hash, a branch, HEAD~1); ROUNDS
# defaults to 4. The builds stay in target/compare/ (the first one builds
# the dependencies there too, a few minutes).
set -euo pipefail
cd "$(dirname "$0")/.."
base=${1:-}
rounds=${2:-4}
[ -n "$base" ] || { echo "usage: bash scripts/compare-builds.sh BASE [ROUNDS]" >&2; exit 2; }
commit=$(git rev-parse --verify --quiet "$base^{commit}") ||
    { echo "error: '$base' is not a commit of this repository" >&2; exit 2; }
[[ "$rounds" =~ ^[1-9][0-9]*$ ]] || { echo "error: ROUNDS must be a positive whole number, not '$rounds'" >&2; exit 2; }

out=target/compare
mkdir -p "$out"
source_dir="$out/base-source"
# The base binary reads its stacks and model from the tree it was built
# in, so that tree stays until the runs are done.
git worktree remove --force "$source_dir" 2>/dev/null || rm -rf "$source_dir"
# A worktree whose directory went away without git (a cleaned target/)
# stays registered and would refuse the new one.
git worktree prune
git worktree add --quiet --detach "$source_dir" "$commit"
trap 'git worktree remove --force "$source_dir" 2>/dev/null || true' EXIT

# The base has a target directory of its own: cargo tells a stale build
# by the sources' times, and the two trees' times say nothing about each
# other. The working tree's script builds both (the base may predate it).
build_tick="$PWD/scripts/tick-executable.sh"
echo "building ${commit:0:12}, then the working tree" >&2
base_target="$PWD/$out/base-target"
base_bench=$(cd "$source_dir" && CARGO_TARGET_DIR="$base_target" bash "$build_tick")
[ -n "$base_bench" ] || { echo "error: the base's tick benchmark did not build; run cargo bench --bench tick --no-run in a checkout of $commit" >&2; exit 1; }
cp "$base_bench" "$out/base-tick"
new_bench=$(bash "$build_tick")
[ -n "$new_bench" ] || { echo "error: the tick benchmark did not build; see cargo bench --bench tick --no-run" >&2; exit 1; }
cp "$new_bench" "$out/new-tick"

for round in $(seq 1 "$rounds"); do
    order="base new"
    [ $((round % 2)) -eq 0 ] && order="new base"
    for build in $order; do
        echo "round $round: $build" >&2
        "$out/$build-tick" standing reaching cp-step > "$out/$build-round-$round.txt"
    done
done

python3 - "$out" "$rounds" "${commit:0:12}" <<'EOF'
import re, sys
out, rounds, commit = sys.argv[1], int(sys.argv[2]), sys.argv[3]
def figures(path):
    """Stack name -> (median, p90, p99) in µs, from one benchmark run."""
    result, stack = {}, None
    for line in open(path):
        if line.startswith("controller tick, "):
            name = line[len("controller tick, "):].split()[0]
            stack = "cp-step" if "cp-step" in line else name.removesuffix(".toml")
        m = re.match(r"\s*whole tick\s+([\d.]+) µs", line)
        if m and stack:
            result[stack] = [float(m.group(1))]
        m = re.match(r"\s*tick p90 / p99 / max\s+([\d.]+) µs /\s+([\d.]+) µs", line)
        if m and stack:
            result[stack] += [float(m.group(1)), float(m.group(2))]
    return result
runs = {b: [figures(f"{out}/{b}-round-{r}.txt") for r in range(1, rounds + 1)] for b in ("base", "new")}
def span(build, stack, k):
    values = [run[stack][k] for run in runs[build] if stack in run]
    return f"{min(values):.1f}–{max(values):.1f}" if values else "—"
print(f"\nmedians over {rounds} alternated rounds, µs (base {commit} → working tree)")
print(f"{'':24}{'base':>16}{'working tree':>16}")
for stack in ("standing", "reaching", "cp-step"):
    print(f"{stack + ' tick':24}{span('base', stack, 0):>16}{span('new', stack, 0):>16}")
for k, name in ((1, "cp-step p90"), (2, "cp-step p99")):
    print(f"{name:24}{span('base', 'cp-step', k):>16}{span('new', 'cp-step', k):>16}")
EOF
