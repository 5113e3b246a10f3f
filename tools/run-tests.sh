#!/usr/bin/env bash
# Run the Check test binaries, JOBS at a time (default 1; `make check -j2`
# gives 2); print each one's summary with its wall and CPU time (user+sys of
# the test and the processes it waited for) as it ends, then the failed
# ones' output and a closing total. The CPU time is what a test costs CI
# whatever the machine's load; the wall time is what its slot waited.
#   run-tests.sh [-j JOBS] BUILD_DIR TEST...
# Each of the JOBS slots has an LCM URL of its own (LCM_DEFAULT_URL, and
# HIL_TEST_SLOT for tests/testproc.h's per-test URLs), so that two tests
# running at once never hear each other.
set -u
jobs=1
if [ "${1:-}" = -j ]; then jobs=$2; shift 2; fi
case $jobs in '' | *[!0-9]* | 0) jobs=1 ;; esac
build=$1; shift
export HIL_BIN="$build/bin"
export HIL_ROOT="$(cd "$(dirname "$0")/.." && pwd)"
# Under ASan, a huge malloc (LCM's decoder given a negative array count by a
# hostile message) returns NULL, as release malloc does, instead of aborting:
# the decode then fails and is counted (tests/test_node.c).
export ASAN_OPTIONS="allocator_may_return_null=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
tmp=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null; rm -rf "$tmp"' EXIT
trap 'exit 130' INT TERM

# One test in slot $1: its output, exit status and wall time into $tmp.
run_one() {
  local slot=$1 t=$2 name
  name=$(basename "$t")
  # Tests use an LCM URL of their own (ttl=0: never leaves this host), so a
  # rig running on the default URL does not hear them; one per slot, 2
  # ports apart (a set's lanes are 3216 ports apart: docs/LOCKSTEP.md).
  local port=$(( ${HIL_TEST_LCM_PORT:-7668} + 2 * slot ))
  local t0=$(date +%s%N)
  HIL_TEST_SLOT=$slot LCM_DEFAULT_URL="${HIL_TEST_LCM_URL:-udpm://239.255.76.68:$port?ttl=0}" \
    "$t" >"$tmp/$name.out" 2>&1
  echo $? >"$tmp/$name.rc"
  echo $(( ($(date +%s%N) - t0) / 1000000 )) >"$tmp/$name.ms"
  # this subshell's children (the test and what it reaped): user and sys
  # (`times` itself, not in a pipeline: a forked shell has no children yet)
  times >"$tmp/$name.times"
  tail -n 1 "$tmp/$name.times" | cpu_ms >"$tmp/$name.cpu"
}

# "0m1.250s 0m0.040s" (bash's `times`) -> 1290 (ms, user+sys)
cpu_ms() {
  local u s
  read -r u s
  awk -v u="$u" -v s="$s" 'function ms(t, m) { m = t; sub(/m.*/, "", m); sub(/^[0-9]*m/, "", t); sub(/s$/, "", t)
    return (m * 60 + t) * 1000 } BEGIN { printf "%d\n", ms(u) + ms(s) }'
}

# Print one finished test's line (and its output if it failed).
pass=0; fail=0; failed=(); cpu_total=0
report() {
  local name=$1 rc ms cpu out summary n f nf
  rc=$(cat "$tmp/$name.rc"); ms=$(cat "$tmp/$name.ms"); cpu=$(cat "$tmp/$name.cpu")
  cpu_total=$((cpu_total + cpu))
  out=$(cat "$tmp/$name.out")
  summary=$(printf '%s\n' "$out" | grep -E '^[0-9]+%: Checks:' | tail -n 1)
  n=$(printf '%s' "$summary" | sed -n 's/.*Checks: \([0-9]*\).*/\1/p')
  f=$(printf '%s' "$summary" | sed -n 's/.*Failures: \([0-9]*\), Errors: \([0-9]*\).*/\1 \2/p')
  nf=0; [ -n "$f" ] && nf=$(( ${f% *} + ${f#* } ))
  local secs; secs=$(printf '%d.%d s, %d.%d s CPU' $((ms / 1000)) $((ms % 1000 / 100)) \
    $((cpu / 1000)) $((cpu % 1000 / 100)))
  if [ "$rc" -ne 0 ] || [ -z "$summary" ]; then
    printf '%s\n' "$out"
    echo "FAIL $name (exit $rc, $secs)"
    failed+=("$name"); fail=$((fail + ${nf:-0})); [ "${nf:-0}" -eq 0 ] && fail=$((fail+1))
    pass=$((pass + ${n:-0} - ${nf:-0}))
  else
    echo "ok   $name: $summary ($secs)"
    pass=$((pass + n))
  fi
}

# A pool of $jobs slots: start a test in each free slot, report each as it ends.
declare -A slot_pid=() slot_name=()
start=$(date +%s)
# the longest tests first (tests/slow.txt), then the rest in the order given
next=()
if [ -f "$HIL_ROOT/tests/slow.txt" ]; then
  while read -r slow; do
    for t in "$@"; do [ "$(basename "$t")" = "$slow" ] && next+=("$t"); done
  done < <(grep -v '^#' "$HIL_ROOT/tests/slow.txt")
fi
for t in "$@"; do
  case " ${next[*]} " in *" $t "*) ;; *) next+=("$t") ;; esac
done
while [ ${#next[@]} -gt 0 ] || [ ${#slot_pid[@]} -gt 0 ]; do
  for ((s = 0; s < jobs; s++)); do
    if [ -z "${slot_pid[$s]:-}" ] && [ ${#next[@]} -gt 0 ]; then
      run_one "$s" "${next[0]}" &
      slot_pid[$s]=$!; slot_name[$s]=$(basename "${next[0]}")
      next=("${next[@]:1}")
    fi
  done
  wait -n 2>/dev/null
  for s in "${!slot_pid[@]}"; do
    if ! kill -0 "${slot_pid[$s]}" 2>/dev/null; then
      wait "${slot_pid[$s]}" 2>/dev/null
      report "${slot_name[$s]}"
      unset "slot_pid[$s]" "slot_name[$s]"
    fi
  done
done
echo "tests: $(( $(date +%s) - start )) s wall, $((cpu_total / 1000)) s CPU, $jobs at a time"
echo "$pass passed, $fail failed"
[ ${#failed[@]} -eq 0 ] || { echo "failed: ${failed[*]}"; exit 1; }
