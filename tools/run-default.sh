#!/usr/bin/env bash
# make run: the main job.
#
# The capture run of the default scenario needs hil-rig, hil-camera and
# hil-controller, which are not built yet. Until they are, this runs the
# plant-side checkout of the rig instead, as one checks out a rig before a
# test: hil-clock + hil-plant + hil-joints + hil-gyro + hil-jog in lockstep,
# recorded by hil-record (a participant: nothing lost), then summarised with
# figures by hil-report.
#
#   tools/run-default.sh BUILD_DIR [PROFILE]      (PROFILE: config/jog/*.ini)
#
# Output: runs/<UTC time>/run.lcmlog, summary.txt, *.png, logs/<process>.log
set -euo pipefail
build=${1:-build}
profile=${2:-config/jog/sine.ini}
bin="$build/bin"
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"

echo "run: the capture run (controller, camera, rig) is not built yet; running the plant-side checkout instead."

duration=$(sed -n 's/^[[:space:]]*duration[[:space:]]*=[[:space:]]*\([0-9.]*\).*/\1/p' "$profile" | head -n 1)
[ -n "$duration" ] || { echo "run: no [profile] duration in $profile" >&2; exit 2; }
duration=$(awk -v d="$duration" 'BEGIN { print d + 2 }') # 2 s at rest after the profile

run="runs/$(date -u +%Y%m%d-%H%M%S)"
mkdir -p "$run/logs"
# A port of its own, so that other rigs on this host do not hear this one.
url="udpm://239.255.76.67:$((7700 + RANDOM % 200))?ttl=0"

pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap cleanup EXIT
trap 'echo "run: interrupted" >&2; exit 130' INT TERM

# A lockstep step is a hand-over from process to process: on one CPU it
# needs no cross-CPU wake-up and the set runs 2-3x faster (make bench:
# plant_lockstep_rtf vs plant_lockstep_rtf_one_cpu). HIL_CPUS="" turns it off.
cpus=${HIL_CPUS-0}
pin=()
[ -n "$cpus" ] && pin=(taskset -c "$cpus")

start() { # name, then the command
  local name=$1; shift
  "${pin[@]}" "$@" --lcm-url="$url" >"$run/logs/$name.log" 2>&1 &
  pids+=($!)
}
# The recorder is a lockstep participant: the run waits for it, so the log
# is complete (lcm-logger, not being one, drops messages of a fast run).
start hil-record "$bin/hil-record" --clock=lockstep --out="$run/run.lcmlog"
start hil-plant "$bin/hil-plant" --clock=lockstep
start hil-joints "$bin/hil-joints" --clock=lockstep --seed=1
start hil-gyro "$bin/hil-gyro" --clock=lockstep --seed=2
start hil-jog "$bin/hil-jog" --clock=lockstep --config="$profile"

echo "run: lockstep, ${duration} s simulated, profile $profile, LCM $url"
rc=0
"${pin[@]}" "$bin/hil-clock" --lcm-url="$url" --participants=hil-record,hil-plant,hil-joints,hil-gyro,hil-jog \
  --duration="$duration" 2>&1 | tee "$run/logs/hil-clock.log" || rc=$?

# Participants, the recorder among them, exit on the master's STOP.
for p in "${pids[@]}"; do wait "$p" || rc=$((rc ? rc : $?)); done
pids=()

if [ "$rc" -ne 0 ]; then
  echo "run: a process failed (exit $rc); see $run/logs/" >&2
  exit "$rc"
fi
"$bin/hil-report" "$run/run.lcmlog" --out "$run" --scenario config/scenario/paper.ini
echo "run: done: $run"
