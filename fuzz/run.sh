#!/usr/bin/env bash
# Fuzzes every target (or the ones named) for SECONDS each, one after another, keeping what it finds in
# fuzz/corpus/<target>/, then minimizes each corpus (`cargo fuzz cmin`) and prints the executions per target.
#
#   fuzz/run.sh [SECONDS] [TARGET...]        # default 180 seconds, all targets; 0 only minimizes
#
# Inputs are at most 4 KB while fuzzing (the readers are linear, so size finds little more; the large inputs
# are `tests/support/big_inputs.rs`). The kept corpus is the smallest set of inputs cut to 1 KB that covers
# every edge they cover (`-set_cover_merge=1 -use_counters=0 -max_len=1024`): about 500 KB for all targets,
# small enough to keep in git, with 2-16% fewer edges than the 4 KB inputs (the seeds have the rest).
#
# Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`). Seeds come from fuzz/seeds/ when
# `python3 fuzz/seed.py` has made it (the shipped scenes, robot, prompts and test inputs), and from the kept
# corpus. Crashes land in fuzz/artifacts/<target>/; once fixed, copy the input to fuzz/regressions/<target>/
# so that `cargo test --test integration fuzz_corpus::` replays it. CI replays; it does not fuzz.
#
# The targets are built without a sanitizer: the code is safe Rust, and libFuzzer itself catches what
# matters here (panics, stack overflows, timeouts, running out of memory).
set -euo pipefail
cd "$(dirname "$0")/.."

secs=${1:-180}
shift || true
all=(mdsl json_tree btcpp environment actions skills urdf reply trace model experiment perception btlog db3 groot2)
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=("${all[@]}")
fi
flags=(--sanitizer none --codegen-units 16)
logs=fuzz/logs
mkdir -p "$logs"

nice cargo +nightly fuzz build "${flags[@]}"

declare -A execs crashed
for t in "${targets[@]}"; do
    mkdir -p "fuzz/corpus/$t"
    seeds=()
    if [ -d "fuzz/seeds/$t" ]; then
        seeds=("fuzz/seeds/$t")
    fi
    : >"$logs/$t.log"
    execs[$t]=0
    if [ "$secs" -gt 0 ]; then
        echo "== $t: fuzzing for $secs s"
        status=0
        nice cargo +nightly fuzz run "${flags[@]}" "$t" "fuzz/corpus/$t" "${seeds[@]}" -- \
            -max_total_time="$secs" -max_len=4096 -timeout=5 -rss_limit_mb=2048 -print_final_stats=1 \
            >"$logs/$t.log" 2>&1 || status=$?
        execs[$t]=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$logs/$t.log" | grep -o '[0-9]*$' || echo "?")
        if [ "$status" -ne 0 ]; then
            crashed[$t]=$(grep -o 'Test unit written to .*' "$logs/$t.log" | sed 's/Test unit written to //' | tr '\n' ' ')
            echo "   stopped with status $status: ${crashed[$t]} (see $logs/$t.log)"
        fi
    fi
    nice cargo +nightly fuzz cmin "${flags[@]}" "$t" "fuzz/corpus/$t" -- \
        -set_cover_merge=1 -use_counters=0 -max_len=1024 >>"$logs/$t.log" 2>&1
done

printf '\n%-12s %12s %8s %10s  %s\n' target executions files bytes crash
for t in "${targets[@]}"; do
    files=$(find "fuzz/corpus/$t" -type f | wc -l)
    bytes=$(find "fuzz/corpus/$t" -type f -printf '%s\n' | awk '{s += $1} END {print s + 0}')
    printf '%-12s %12s %8s %10s  %s\n' "$t" "${execs[$t]}" "$files" "$bytes" "${crashed[$t]:-}"
done
