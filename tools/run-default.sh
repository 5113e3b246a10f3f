#!/usr/bin/env bash
# make run: the main job.
#
# Runs a process set with hil-launch (default: the plant-side checkout,
# config/sets/plant-side.ini, until the capture set's processes exist), then
# summarises the log with figures by hil-report.
#
#   tools/run-default.sh BUILD_DIR [SET] [hil-launch options...]
#
# Output: runs/<UTC time>-XXXX/ with run.lcmlog, manifest.ini, launch.log,
# logs/<process>.log, config/ (the files used), summary.txt, *.png.
# Exit status: hil-launch's (docs/OPERATIONS.md); Ctrl-C gives 130, and a
# truncated run is never reported as done.
set -euo pipefail
build=${1:-build}
set_file=${2:-config/sets/plant-side.ini}
shift $(($# > 2 ? 2 : $#))
bin="$build/bin"
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"

case "$set_file" in
*plant-side*) echo "run: the capture run (controller, camera, rig) is not built yet; running the plant-side checkout instead." ;;
esac

# A directory of its own even for two runs started in the same second.
mkdir -p runs
run=$(mktemp -d "runs/$(date -u +%Y%m%d-%H%M%S)-XXXX")

# A lockstep step is a hand-over from process to process: on one CPU it
# needs no cross-CPU wake-up and the set runs 2-3x faster (make bench:
# plant_lockstep_rtf vs plant_lockstep_rtf_one_cpu). HIL_CPUS="" turns it off.
cpus=${HIL_CPUS-0}
pin=()
[ -n "$cpus" ] && pin=(taskset -c "$cpus")

# --lcm-url auto: a port of its own, checked to be quiet before the start.
rc=0
"${pin[@]}" "$bin/hil-launch" "$set_file" --run-dir="$run" --lcm-url=auto "$@" || rc=$?
if [ "$rc" -ne 0 ]; then
  echo "run: hil-launch ended with status $rc; see $run/launch.log and $run/logs/" >&2
  exit "$rc"
fi
"$bin/hil-report" "$run/run.lcmlog" --out "$run" --scenario config/scenario/paper.ini
echo "run: done: $run"
