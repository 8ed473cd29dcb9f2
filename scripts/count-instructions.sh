#!/usr/bin/env bash
# Instructions per closed-loop tick, by part, counted by valgrind's
# callgrind on the runs of `cargo bench --bench tick`: a figure that does
# not move with the load of a shared machine, where wall-clock medians of
# one binary can differ by half between runs. Use it to compare two builds
# (same program, other code); the time a tick takes is still what
# `cargo bench` reports. callgrind counts a `rep` fill or copy (glibc's
# memset and memcpy of large blocks) once per byte, so zeroing weighs more
# in these counts than in time. Each run takes about 40 times its native
# time (the cp-step reach about two minutes).
#
#   bash scripts/count-instructions.sh [standing] [reaching] [cp-step]
#
# Counts of two builds compare only when both have one codegen unit: the
# default build's counts move by about 1 % with codegen alone (a part
# whose code did not change can move). For a comparison, run it in each
# tree as
#
#   CARGO_PROFILE_BENCH_CODEGEN_UNITS=1 CARGO_TARGET_DIR=target/one-unit \
#       bash scripts/count-instructions.sh cp-step
#
# The call graphs stay in target/callgrind/ for callgrind_annotate.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v valgrind >/dev/null || { echo "error: valgrind is missing; run scripts/setup-debian.sh" >&2; exit 1; }
runs=("$@")
[ ${#runs[@]} -gt 0 ] || runs=(standing reaching cp-step)
for run in "${runs[@]}"; do
    case "$run" in standing|reaching|cp-step) ;; *) echo "error: unknown run '$run' (standing, reaching, cp-step)" >&2; exit 1;; esac
done
bench=$(bash scripts/tick-executable.sh)
[ -n "$bench" ] || { echo "error: the tick benchmark did not build; see cargo bench --bench tick --no-run" >&2; exit 1; }
out=target/callgrind
mkdir -p "$out"
for run in "${runs[@]}"; do
    valgrind --tool=callgrind --callgrind-out-file="$out/$run.out" "$bench" "$run" > "$out/$run.log" 2> "$out/$run.valgrind"
    ticks=$(grep -o '([0-9]* ticks)' "$out/$run.log" | grep -o '[0-9]*' | head -1)
    callgrind_annotate --inclusive=yes --threshold=100 "$out/$run.out" > "$out/$run.annotated" 2>/dev/null
    python3 - "$out/$run.annotated" "$run" "$ticks" <<'EOF'
import re, sys
path, run, ticks = sys.argv[1], sys.argv[2], int(sys.argv[3])
parts = [
    ("controller tick", "stepstack::controller::Controller::tick"),
    ("  model update", "stepstack::robot::data::RobotData::update"),
    ("  hard level's rows", "stepstack::constraints::hard::HardConstraints::fill"),
    ("  τ recovery", "stepstack::constraints::hard::HardConstraints::torques"),
    ("  HQP solve", "stepstack::hqp::HierarchicalQp::solve"),
    ("    input checks", "stepstack::hqp::validate::first_issue"),
    ("    held-row checks", "stepstack::hqp::cascade::held::<impl stepstack::hqp::cascade::Problem>::flag_violations"),
    ("    basis updates", "stepstack::hqp::cascade::pivoted_qr::PivotedQr::shrink_basis"),
    ("    dual QPs (feasibility)", "stepstack::hqp::cascade::Cascade::proximal_stage"),
    ("    primal QPs (least squares)", "stepstack::hqp::cascade::active_set_qps::ActiveSetQps::run_primal"),
    ("physics step, part 1", "mj_step1"),
    ("physics step, part 2", "mj_step2"),
]
counts = {}
for line in open(path):
    # "count (share)  file:function [object]": callgrind_annotate lists a
    # function once per source file its instructions come from (inlined
    # code); the entry of its own file is the largest and holds the rest.
    m = re.match(r"\s*([\d,]+) \([ \d.]+%\)  (?!=>)(\S+?):(.+?)(?: \[[^\]]+\])?\s*$", line)
    if not m:
        continue
    value, function = int(m.group(1).replace(",", "")), m.group(3)
    counts[function] = max(counts.get(function, 0), value)
print(f"\n{run}: instructions per tick ({ticks} ticks)")
for label, function in parts:
    value = counts.get(function)
    shown = f"{value / ticks / 1e3:10.1f} k" if value is not None else "   (not called, or inlined)"
    print(f"  {label:<32}{shown}")
EOF
done
