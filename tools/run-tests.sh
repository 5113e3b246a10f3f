#!/usr/bin/env bash
# Run the Check test binaries one after another; print each one's summary
# and a closing total. Usage: run-tests.sh BUILD_DIR TEST...
set -u
build=$1; shift
export HIL_BIN="$build/bin"
export HIL_ROOT="$(cd "$(dirname "$0")/.." && pwd)"
# Tests use an LCM URL of their own (ttl=0: never leaves this host), so a rig
# running on the default URL does not hear them.
export LCM_DEFAULT_URL="${HIL_TEST_LCM_URL:-udpm://239.255.76.68:7668?ttl=0}"
# Under ASan, a huge malloc (LCM's decoder given a negative array count by a
# hostile message) returns NULL, as release malloc does, instead of aborting:
# the decode then fails and is counted (tests/test_node.c).
export ASAN_OPTIONS="allocator_may_return_null=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
pass=0; fail=0; failed=()
for t in "$@"; do
  name=$(basename "$t")
  out=$("$t" 2>&1); rc=$?
  summary=$(printf '%s\n' "$out" | grep -E '^[0-9]+%: Checks:' | tail -n 1)
  n=$(printf '%s' "$summary" | sed -n 's/.*Checks: \([0-9]*\).*/\1/p')
  f=$(printf '%s' "$summary" | sed -n 's/.*Failures: \([0-9]*\), Errors: \([0-9]*\).*/\1 \2/p')
  nf=0; [ -n "$f" ] && nf=$(( ${f% *} + ${f#* } ))
  if [ $rc -ne 0 ] || [ -z "$summary" ]; then
    printf '%s\n' "$out"
    echo "FAIL $name (exit $rc)"
    failed+=("$name"); fail=$((fail + ${nf:-0})); [ "${nf:-0}" -eq 0 ] && fail=$((fail+1))
    pass=$((pass + ${n:-0} - ${nf:-0}))
  else
    echo "ok   $name: $summary"
    pass=$((pass + n))
  fi
done
echo "$pass passed, $fail failed"
[ ${#failed[@]} -eq 0 ] || { echo "failed: ${failed[*]}"; exit 1; }
