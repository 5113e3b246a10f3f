#!/usr/bin/env bash
# make soak: a long lockstep run of a set under hil-launch, then a check of
# what its manifest says about every process: resident memory flat after
# the warm-up (growth < 1 MiB from the sample --warmup s after its start to
# the last one), no rejected message, a clean end (no lockstep timeout).
# The full capture set is the target; until its processes exist this soaks
# the plant side (config/sets/plant-side.ini) and says so.
#
#   tools/soak.sh BUILD_DIR [SET]     SOAK_S (simulated s, default 7200), SOAK_WARMUP (wall s, default 20)
set -euo pipefail
build=${1:-build}
set_file=${2:-config/sets/plant-side.ini}
bin="$build/bin"
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
soak_s=${SOAK_S:-7200}
warmup=${SOAK_WARMUP:-20}
case "$set_file" in
*plant-side*) echo "soak: the capture set's processes are not built yet; soaking the plant side instead." ;;
esac
mkdir -p runs
run=$(mktemp -d "runs/soak-$(date -u +%Y%m%d-%H%M%S)-XXXX")
echo "soak: $set_file, $soak_s simulated s in lockstep, run directory $run"
start=$(date +%s)
rc=0
"$bin/hil-launch" "$set_file" --lockstep --duration="$soak_s" --run-dir="$run" --lcm-url=auto \
  --warmup="$warmup" >"$run/soak-console.log" 2>&1 || rc=$?
wall=$(( $(date +%s) - start ))
tail -n 3 "$run/soak-console.log"
echo "soak: hil-launch exit $rc after $wall s wall"
# Per process: RSS at warm-up and at the end, rejects; one line each, then the verdict.
awk -v limit=1024 -v rc="$rc" '
  /^\[process / { name = substr($0, 10, length($0) - 10); names[++n] = name; next }
  /^rss_warm_kib=/ { warm[name] = substr($0, 14) }
  /^rss_last_kib=/ { last[name] = substr($0, 14) }
  /^rss_max_kib=/  { max[name] = substr($0, 13) }
  /^rejects=/      { rej[name] = substr($0, 9) }
  END {
    bad = rc != 0
    printf "%-12s %10s %10s %10s %8s %8s\n", "process", "warm KiB", "last KiB", "max KiB", "growth", "rejects"
    for (i = 1; i <= n; i++) {
      p = names[i]
      g = (p in warm && warm[p] > 0) ? last[p] - warm[p] : "-"
      r = (p in rej) ? rej[p] : "-"
      printf "%-12s %10s %10s %10s %8s %8s\n", p, warm[p], last[p], max[p], g, r
      if (g != "-" && g + 0 >= limit) { bad = 1; print "soak: " p ": RSS grew " g " KiB after the warm-up" }
      if (r != "-" && r + 0 > 0) { bad = 1; print "soak: " p ": " r " rejected messages" }
      if (!(p in warm) || warm[p] == 0) print "soak: " p ": no RSS sample after the warm-up (run shorter than --warmup?)"
    }
    if (bad) { print "soak: FAILED"; exit 1 }
    print "soak: ok"
  }' "$run/manifest.ini"
