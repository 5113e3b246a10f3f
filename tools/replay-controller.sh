#!/usr/bin/env bash
# Open-loop regression of the controller on a recorded lockstep run
# (docs/OPERATIONS.md, "Replay"): this build's hil-controller, started with
# the run's own command line (RUN_DIR/manifest.ini) on an LCM URL of its
# own, is fed the run's CLOCK, JOINT_STATE, GYRO and CAMERA_POSE by
# hil-replay, and its JOINT_CMD, CONTROLLER_STATUS and MASS_ESTIMATE are
# compared with the recorded ones, byte for byte.
#
# Usage: tools/replay-controller.sh [--bin DIR] [--lcm-url URL] RUN_DIR [-- CONTROLLER_ARGS...]
#   CONTROLLER_ARGS are appended to the run's (a later option wins), e.g.
#   -- --config=my_controller.ini to see what a config change does.
# Run from the repository root (the run's config paths are relative to it).
# Exit: hil-replay's: 0 identical, 1 different (or a participant failed),
# 2 bad log; 2 also for a bad command line or a run without a controller.
set -u
usage() { sed -n '2,14s/^# \{0,1\}//p' "$0"; }
bin=build/bin
url="udpm://239.255.76.67:$((7900 + RANDOM % 100))?ttl=0"
run=""
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) bin=${2:?--bin needs DIR}; shift 2 ;;
    --bin=*) bin=${1#--bin=}; shift ;;
    --lcm-url) url=${2:?--lcm-url needs URL}; shift 2 ;;
    --lcm-url=*) url=${1#--lcm-url=}; shift ;;
    -h|--help) usage; exit 0 ;;
    --) shift; break ;;
    -*) echo "replay-controller: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) [ -z "$run" ] || { echo "replay-controller: one RUN_DIR only" >&2; exit 2; }; run=$1; shift ;;
  esac
done
[ -n "$run" ] || { echo "replay-controller: need RUN_DIR (see --help)" >&2; exit 2; }
manifest=$run/manifest.ini
log=$run/run.lcmlog
[ -r "$manifest" ] && [ -r "$log" ] || { echo "replay-controller: $run has no manifest.ini or run.lcmlog" >&2; exit 2; }
line=$(awk '/^\[process hil-controller\]/{p=1; next} /^\[/{p=0} p && /^argv=/{sub(/^argv=/, ""); print; exit}' "$manifest")
[ -n "$line" ] || { echo "replay-controller: $manifest: no hil-controller in the run" >&2; exit 2; }
read -r -a words <<<"$line"
args=() name=hil-controller
for w in "${words[@]:1}"; do
  case "$w" in
    --lcm-url=*) ;;
    --name=*) name=${w#--name=}; args+=("$w") ;;
    --clock=realtime) echo "replay-controller: $run is a real-time run: no clock to replay (lcm-logplayer it)" >&2; exit 2 ;;
    *) args+=("$w") ;;
  esac
done
# the recorded run's identity (docs/ARCHITECTURE.md, "Identity"): the
# controller and hil-replay are in that run (a log of before run ids: none)
run_id=$(awk '/^\[run\]/{p=1; next} /^\[/{p=0} p && /^run_id=/{sub(/^run_id=/, ""); print; exit}' "$manifest")
if [ -n "$run_id" ]; then export HIL_RUN_ID=$run_id; else unset HIL_RUN_ID; fi
out=$(mktemp "${TMPDIR:-/tmp}/replay-controller-XXXXXX")
"$bin/hil-controller" "${args[@]}" "--lcm-url=$url" "$@" >"$out" 2>&1 &
ctl=$!
trap 'kill "$ctl" 2>/dev/null; wait "$ctl" 2>/dev/null; rm -f "$out"; exit 130' INT TERM
"$bin/hil-replay" "$log" "--participants=$name" --compare='JOINT_CMD|CONTROLLER_STATUS|MASS_ESTIMATE' "--lcm-url=$url"
rc=$?
# the controller ends at the replay's STOP (or ABORT)
for _ in $(seq 100); do kill -0 "$ctl" 2>/dev/null || break; sleep 0.1; done
kill "$ctl" 2>/dev/null
wait "$ctl"; crc=$?
if [ "$crc" -ne 0 ] || [ "$rc" -ne 0 ]; then
  echo "replay-controller: hil-controller exited $crc; its output:" >&2
  cat "$out" >&2
fi
rm -f "$out"
exit "$rc"
