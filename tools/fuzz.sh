#!/usr/bin/env bash
# Run each libFuzzer target for SECONDS from its committed seeds
# (fuzz/corpus/<name>/), new inputs into <build>/fuzz/corpus/<name>/, and
# print one line per target: executions, coverage (edges), features,
# corpus size. A crash stops with the target's status (reproducer saved as
# <build>/fuzz/crash-*). Targets run FUZZ_JOBS at a time (default: the
# machine's cores), each a single process for its SECONDS of wall time.
# Usage: tools/fuzz.sh SECONDS FUZZER...
set -eu
secs=$1; shift
jobs=${FUZZ_JOBS:-$(nproc 2>/dev/null || echo 1)}
case $jobs in '' | *[!0-9]* | 0) jobs=1 ;; esac

# one target: its log, and its exit status in <log>.rc
run_one() {
    local f=$1 name dir work seeds log
    name=$(basename "$f"); name=${name#fuzz_}
    dir=$(dirname "$f")
    work="$dir/corpus/$name"
    mkdir -p "$work"
    seeds="fuzz/corpus/$name"
    log="$dir/$name.log"
    # leaks are checked (LeakSanitizer); 2 GB memory, 10 s per input at most
    local rc=0
    "$f" -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
        -artifact_prefix="$dir/crash-$name-" "$work" "$seeds" >"$log" 2>&1 || rc=$?
    echo "$rc" >"$log.rc"
}

running=0
for f in "$@"; do
    if [ "$running" -ge "$jobs" ]; then
        wait -n || true
        running=$((running - 1))
    fi
    run_one "$f" &
    running=$((running + 1))
done
wait

status=0
for f in "$@"; do
    name=$(basename "$f"); name=${name#fuzz_}
    log="$(dirname "$f")/$name.log"
    if [ "$(cat "$log.rc" 2>/dev/null || echo 1)" -ne 0 ]; then
        echo "fuzz $name: FAILED (see $log)"
        tail -n 30 "$log"
        status=1
        continue
    fi
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
    line=$(grep -E '^#[0-9]+.*cov: ' "$log" | tail -n 1 || true)
    cov=$(echo "$line" | sed -n 's/.*cov: \([0-9]*\).*/\1/p')
    ft=$(echo "$line" | sed -n 's/.*ft: \([0-9]*\).*/\1/p')
    corp=$(echo "$line" | sed -n 's/.*corp: \([0-9]*\).*/\1/p')
    echo "fuzz $name: ${secs} s, ${execs:-?} executions, coverage ${cov:-?} edges, ${ft:-?} features, corpus ${corp:-?}"
done
exit $status
