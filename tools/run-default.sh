#!/usr/bin/env bash
# make run: the main job, the paper's capture experiment on the emulated rig.
#
# Launches a process set with hil-launch (default: the full capture rig,
# config/sets/capture.ini: plant, joints, gyro, rig, camera, controller,
# recorder, in lockstep until the controller's CAPTURED or ABORT), then
# prints the run's headline table and writes the figures with hil-report.
#
#   tools/run-default.sh BUILD_DIR [SET] [hil-launch options...]
#   make run [SCENARIO=FILE] [REALTIME=1]      make checkout (plant side)
#
# Output: runs/<UTC time>-XXXX/ with run.lcmlog, manifest.ini, launch.log,
# logs/<process>.log, config/ (the files used) and report/ (summary.txt,
# summary.json, Figures 7 and 8 and the others as PNG + PDF + CSV + .gp).
# Exit status: hil-launch's (docs/OPERATIONS.md: 0 captured or done, 3 abort,
# 4 timeout, ...); Ctrl-C gives 130, and a truncated run is never reported
# as done. The report is made whenever there is a log.
set -euo pipefail
build=${1:-build}
set_file=${2:-config/sets/capture.ini}
shift $(($# > 2 ? 2 : $#))
bin="$build/bin"
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"

# A directory of its own even for two runs started in the same second.
mkdir -p runs
run=$(mktemp -d "runs/$(date -u +%Y%m%d-%H%M%S)-XXXX")

# Unpinned by default: the camera's worker then overlaps the rest of the
# set on the other core (capture set: RTF 5.3-5.9 unpinned, 4.2-4.7 on one
# CPU, docs/LOCKSTEP.md "Cost"). HIL_CPUS=0 pins the set to CPU 0 (the
# plant side alone gains from that: no cross-CPU wake-ups).
cpus=${HIL_CPUS-}
pin=()
[ -n "$cpus" ] && command -v taskset >/dev/null && pin=(taskset -c "$cpus")

# --lcm-url auto: a port of its own, checked to be quiet before the start.
rc=0
trap 'echo "run: interrupted; the run in $run is truncated" >&2' INT TERM
"${pin[@]}" "$bin/hil-launch" "$set_file" --run-dir="$run" --lcm-url=auto "$@" || rc=$?
trap - INT TERM
if [ ! -s "$run/run.lcmlog" ]; then
  echo "run: hil-launch ended with status $rc and left no log; see $run/launch.log and $run/logs/" >&2
  exit "$rc"
fi
echo
echo "== run summary ($(basename "$set_file" .ini), hil-launch exit $rc)"
rrc=0
"$bin/hil-report" "$run" --brief || rrc=$?
[ "$rrc" -eq 0 ] || echo "run: hil-report ended with status $rrc" >&2
echo "run directory: $run (full summary: $run/report/summary.txt)"
[ "$rc" -eq 0 ] || echo "run: hil-launch ended with status $rc (docs/OPERATIONS.md, 'Exit status')" >&2
exit "$rc"
