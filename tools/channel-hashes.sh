#!/usr/bin/env bash
# SHA-256 of each data channel's payloads in a plant-side lockstep run:
# hil-clock + hil-plant + hil-joints + hil-gyro + hil-jog, recorded by
# hil-record (a participant, so the log is complete). Two builds that print
# the same lines publish byte-identical payloads (e.g. before and after a
# refactoring). HEARTBEAT (pid) and CLOCK (join resends) are not
# deterministic and are left out.
#
#   tools/channel-hashes.sh BIN_DIR [DURATION_S] [LCM_URL]
#   tools/channel-hashes.sh --log RUN.lcmlog
#   tools/channel-hashes.sh --compare A.lcmlog B.lcmlog
#
# Output: one line per channel, "CHANNEL COUNT SHA256". Exit 0, or the
# first non-zero exit status of a process of the run. With --log, the same
# for every channel of an existing log (e.g. a hil-launch run directory's
# run.lcmlog), HEARTBEAT, CLOCK, CLOCK_ACK and LCM_SELF_TEST left out.
# With --compare, two logs of the same set and seed (e.g. before and after
# a refactoring) message for message per channel: "CHANNEL N_A N_B common N
# identical" or "DIFFER at K" (the first differing message); the counts may
# differ after a run's wall-clock stop (after CAPTURED). Exit 1 on a
# difference.
# A damaged log (tools/hil_lcmlog.py) is never read short: one line naming
# the byte offset of the damage on stderr, exit 3.
#
# Identity (docs/ARCHITECTURE.md, "Identity"): every mode compares payloads
# with the bytes that name the run and the sender masked, as they differ
# between any two runs: of a project type's message (its fingerprint one of
# this build's, build/gen/python) the fingerprint and bytes 24..72 (run_id,
# sender, mac) are left out; of any other message the fingerprint (8
# bytes). So a log recorded before the header existed compares with one
# recorded after it, member for member.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
export HIL_HASHES_PY="${HIL_HASHES_PY:-$here/build/gen/python}" # the build's generated types
export HIL_TOOLS_PY="$here/tools"
# shellcheck disable=SC2016
norm='
import os, sys
sys.path.insert(0, os.environ["HIL_HASHES_PY"])
sys.path.insert(0, os.environ["HIL_TOOLS_PY"])
import hil_lcmlog
try:
    import hil
    FPS = {getattr(hil, n)._get_packed_fingerprint() for n in dir(hil) if n.endswith("_t")}
except ImportError:
    sys.exit("channel-hashes.sh: no generated Python types in %s (make all first)" % os.environ["HIL_HASHES_PY"])
def norm(p):
    return p[8:24] + p[72:] if len(p) >= 72 and p[:8] in FPS else p[8:]
'
if [ "${1:-}" = --compare ]; then
  exec python3 -c "$norm
$(cat <<'EOF'
import struct, sys
skip = {"HEARTBEAT", "CLOCK", "CLOCK_ACK", "LCM_SELF_TEST"}
def read(path):
    ch = {}
    for _ts, c, payload, _off in hil_lcmlog.events(path):
        if c not in skip:
            ch.setdefault(c, []).append(norm(payload))
    return ch
try:
    a, b = read(sys.argv[1]), read(sys.argv[2])
except hil_lcmlog.Damaged as e:
    hil_lcmlog.exit_damaged(e, "channel-hashes.sh")
bad = 0
for c in sorted(set(a) | set(b)):
    x, y = a.get(c, []), b.get(c, [])
    n = min(len(x), len(y))
    first = next((i for i in range(n) if x[i] != y[i]), None)
    bad += first is not None or n == 0
    what = "identical" if first is None and n else ("DIFFER at %d" % first if first is not None else "MISSING")
    print("%-20s %6d %6d common %6d %s" % (c, len(x), len(y), n, what))
sys.exit(1 if bad else 0)
EOF
)" "${2:?usage: channel-hashes.sh --compare A.lcmlog B.lcmlog}" "${3:?B.lcmlog}"
fi
if [ "${1:-}" = --log ]; then
  exec python3 -c "$norm
$(cat <<'EOF'
import hashlib, struct, sys
skip = {"HEARTBEAT", "CLOCK", "CLOCK_ACK", "LCM_SELF_TEST"}
sums, count = {}, {}
try:
    for _ts, ch, payload, _off in hil_lcmlog.events(sys.argv[1]):
        if ch not in skip:
            sums.setdefault(ch, hashlib.sha256()).update(norm(payload))
            count[ch] = count.get(ch, 0) + 1
except hil_lcmlog.Damaged as e:
    hil_lcmlog.exit_damaged(e, "channel-hashes.sh")
for c in sorted(sums):
    print(c, count[c], sums[c].hexdigest())
EOF
)" "${2:?usage: channel-hashes.sh --log RUN.lcmlog}"
fi
bin=${1:?usage: channel-hashes.sh BIN_DIR [DURATION_S] [LCM_URL]}
duration=${2:-6}
url=${3:-"udpm://239.255.76.67:$((7700 + RANDOM % 200))?ttl=0"}
cd "$here"
dir=$(mktemp -d /tmp/hil-hashes.XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  rm -rf "$dir"
}
trap cleanup EXIT

start() {
  local name=$1; shift
  "$@" --lcm-url="$url" >"$dir/$name.log" 2>&1 &
  pids+=($!)
}
start record "$bin/hil-record" --clock=lockstep --out="$dir/run.lcmlog"
start plant "$bin/hil-plant" --clock=lockstep
start joints "$bin/hil-joints" --clock=lockstep --seed=11
start gyro "$bin/hil-gyro" --clock=lockstep --seed=7
start jog "$bin/hil-jog" --clock=lockstep --config=config/jog/step.ini
rc=0
"$bin/hil-clock" --lcm-url="$url" --quiet --timeout=20 \
  --participants=hil-record,hil-plant,hil-joints,hil-gyro,hil-jog --duration="$duration" || rc=$?
for p in "${pids[@]}"; do wait "$p" || rc=$((rc ? rc : $?)); done
pids=()
if [ "$rc" -ne 0 ]; then
  cat "$dir"/*.log >&2
  exit "$rc"
fi

# The lcm-logger format: per event sync word 0xEDA1DA01, int64 event
# number, int64 timestamp, int32 channel length, int32 data length (all big
# endian), channel, data.
python3 -c "$norm
$(cat <<'EOF'
import hashlib, struct, sys
keep = ["PLANT_TRUTH", "JOINT_TORQUE", "JOINT_STATE", "GYRO", "JOINT_CMD"]
sums = {c: hashlib.sha256() for c in keep}
count = dict.fromkeys(keep, 0)
try:
    for _ts, ch, payload, _off in hil_lcmlog.events(sys.argv[1]):
        if ch in sums:
            sums[ch].update(norm(payload))
            count[ch] += 1
except hil_lcmlog.Damaged as e:
    hil_lcmlog.exit_damaged(e, "channel-hashes.sh")
for c in keep:
    print(c, count[c], sums[c].hexdigest())
EOF
)" "$dir/run.lcmlog"
