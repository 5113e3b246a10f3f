#!/usr/bin/env bash
# make check-distributed: one set across several "hosts" on one machine.
# Each host is a network namespace with a veth pair on one bridge and a
# multicast route, so LCM's UDP multicast (ttl=1) crosses between them as
# it would across a lab network; one `hil-launch SET --host TAG` runs per
# namespace, the host tags taken from the set file. Two sets:
#
#   plant side (config/sets/plant-side.ini; main: recorder; plant: plant,
#     joints, gyro, clock; control: jog), DIST_S simulated s (default 4);
#   capture (config/sets/capture.ini; plant: recorder, plant, joints, gyro,
#     rig, clock; camera: camera; controller: controller), DIST_CAPTURE_S
#     simulated s (default 8): the loop closes across all three hosts.
#
# For each set:
#   1. lockstep on one host (all of the set in the first namespace, ttl=0),
#      seed 1;
#   2. lockstep across the namespaces, seed 1: the recorder's log must carry
#      the same payloads (count and SHA-256 per channel, every channel but
#      HEARTBEAT, CLOCK, CLOCK_ACK and LCM_SELF_TEST, which carry pids, wall
#      times and resends; the header's run_id, sender and mac, bytes 24..72,
#      masked: they name the run and the process start) as the one-host log;
#   3. real time across the namespaces (DIST_RT_S wall s, default 4; capture
#      DIST_CAPTURE_RT_S, default 10): every hil-launch ends with status 0
#      (none of its processes died or fell silent), every channel of the
#      lockstep log reaches the recorder's host, and every process's
#      HEARTBEAT does, none in state ERROR; for capture also the
#      controller's CONTROLLER_STATUS: in APPROACH or CAPTURED, never SAFE or
#      ABORT, |dP| smaller at the end than at the start. A real-time capture
#      itself (CAPTURED) takes about 24 s and is not required here.
#      A run on a loaded machine may exceed the rig's real-time margin (its
#      supervisor stops on late PLANT_TRUTH: input_stale, accel, jump): then
#      the set must fail safe, the controller holding no earlier than the
#      rig's stop (docs/OPERATIONS.md, "Across hosts").
#
# The bus across the namespaces (ttl=1) is authenticated ([set] auth =
# auto: on when ttl > 0) with a key made here (hil-keygen; --key-file), the
# one-host run (ttl=0) is not: every message of every run across hosts must
# carry a valid MAC, checked with Python's own HMAC-SHA512-256 (the first 32
# bytes of HMAC-SHA512), not libsodium.
#
# Every run is inside the namespaces, so nothing here hears or disturbs an
# LCM set on this machine's own network (or another check-distributed).
# Namespaces, bridge, veths and processes are removed whatever happens.
#
#   tools/check-distributed.sh BUILD_DIR [SET...]   (default: both sets; needs root, says so otherwise)
#   DIST_PORT: the LCM port (default 7900 + pid % 100); DIST_NS_PREFIX: namespace name prefix (default hil)
#   Wall time measured here (2 cores shared with other runs, load about 20): 45 s, 11 s of it the plant side.
set -uo pipefail
build=${1:-build}
shift $(($# > 0 ? 1 : 0))
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
bin="$(cd "$build/bin" && pwd)"
gen_py="$(cd "$build/gen/python" && pwd)"
# the strict log reader of the Python readers below (a damaged log: exit 3)
export PYTHONPATH="$here/tools${PYTHONPATH:+:$PYTHONPATH}"
sets=("$@")
[ ${#sets[@]} -gt 0 ] || sets=(config/sets/plant-side.ini config/sets/capture.ini)

if [ "$(id -u)" -ne 0 ]; then
  echo "check-distributed: NOT RUN: network namespaces need root (run as root, as CI does)"
  exit 0
fi
if ! command -v ip >/dev/null || ! ip netns list >/dev/null 2>&1; then
  echo "check-distributed: NOT RUN: no 'ip netns' (iproute2) here"
  exit 0
fi

id=$$
prefix=${DIST_NS_PREFIX:-hil}
br="hilbr$id"
nhosts=3
tmp=$(mktemp -d /tmp/hil-dist-XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; done
  sleep 0.5
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null; done
  wait 2>/dev/null
  for ((i = 0; i < nhosts; i++)); do ip netns del "$prefix$id-$i" 2>/dev/null; done
  ip link del "$br" 2>/dev/null
  [ -n "${DIST_KEEP:-}" ] || rm -rf "$tmp"
}
trap cleanup EXIT
trap 'echo "check-distributed: interrupted"; exit 130' INT TERM

fail() { echo "check-distributed: FAILED: $*"; exit 1; }

ip link add "$br" type bridge || fail "cannot create a bridge"
ip link set "$br" type bridge mcast_snooping 0
ip link set "$br" up
for ((i = 0; i < nhosts; i++)); do
  ns="$prefix$id-$i"
  ip netns add "$ns" || fail "cannot create namespace $ns"
  ip link add "hv$id-$i" type veth peer name "hp$id-$i" || fail "cannot create veth"
  ip link set "hp$id-$i" netns "$ns"
  ip link set "hv$id-$i" master "$br" up
  ip -n "$ns" link set lo up
  ip -n "$ns" link set "hp$id-$i" name eth0
  ip -n "$ns" addr add "10.77.0.$((i + 1))/24" dev eth0
  ip -n "$ns" link set eth0 up multicast on
  ip -n "$ns" route add 224.0.0.0/4 dev eth0
done

port=${DIST_PORT:-$((7900 + id % 100))}
one="udpm://239.255.76.71:$port?ttl=0"
dist="udpm://239.255.76.71:$port?ttl=1"
key="$tmp/set.key"
"$bin/hil-keygen" "$key" >/dev/null || fail "cannot make the set's key"

# Host tags of a set in order of first use ("main" when a process has none),
# and the tag of its recorder.
set_hosts() {
  awk '/^\[process /{ if (p) print h; p = 1; h = "main"; next }
       /^\[/{ if (p) print h; p = 0; next }
       p && /^host[ \t]*=/{ sub(/^host[ \t]*=[ \t]*/, ""); sub(/[ \t]+$/, ""); h = $0 }
       END { if (p) print h }' "$1" | awk '!seen[$0]++'
}
recorder_host() {
  awk '/^\[/{ if (r) exit; p = /^\[process /; h = "main"; next }
       p && /^host[ \t]*=/{ sub(/^host[ \t]*=[ \t]*/, ""); sub(/[ \t]+$/, ""); h = $0 }
       p && /^role[ \t]*=[ \t]*recorder/{ r = 1 }
       END { if (r) print h }' "$1"
}

# Per channel (all but the non-deterministic ones): count and SHA-256, the
# identity bytes masked (run_id, sender, mac: bytes 24..72 of a project
# type, common/hil_msg.h), as tools/channel-hashes.sh does.
digest() {
  python3 - "$1" "$gen_py" <<'PY'
import hashlib, struct, sys
sys.path.insert(0, sys.argv[2])
import hil
fps = {getattr(hil, t)._get_packed_fingerprint() for t in dir(hil) if t.endswith("_t")}
skip = {"HEARTBEAT", "CLOCK", "CLOCK_ACK", "LCM_SELF_TEST"}
import hil_lcmlog
h, n = {}, {}
try:
    for _, ch, payload, _ in hil_lcmlog.events(sys.argv[1]):
        if ch in skip: continue
        if len(payload) >= 72 and payload[:8] in fps: payload = payload[:24] + payload[72:]
        h.setdefault(ch, hashlib.sha256()).update(payload); n[ch] = n.get(ch, 0) + 1
except hil_lcmlog.Damaged as e:
    hil_lcmlog.exit_damaged(e, "check-distributed")
for c in sorted(h): print(c, n[c], h[c].hexdigest())
PY
}

# Every message of LOG (but LCM_SELF_TEST) carries the MAC of the key file
# KEY: crypto_auth = HMAC-SHA512-256 over channel, NUL and the message with
# its mac (bytes 40..72) zero (common/hil_auth.h).
check_macs() {
  python3 - "$1" "$2" <<'PY'
import hashlib, hmac, struct, sys
key = bytes.fromhex(open(sys.argv[2]).read().strip())
import hil_lcmlog
ok, bad = 0, {}
try:
    for _, ch, p, _ in hil_lcmlog.events(sys.argv[1]):
        if ch == "LCM_SELF_TEST": continue
        mac = hmac.new(key, ch.encode() + b"\0" + p[:40] + bytes(32) + p[72:], hashlib.sha512).digest()[:32]
        if len(p) >= 72 and hmac.compare_digest(mac, p[40:72]): ok += 1
        else: bad[ch] = bad.get(ch, 0) + 1
except hil_lcmlog.Damaged as e:
    hil_lcmlog.exit_damaged(e, "check-distributed")
print("  authenticated: %d messages, every MAC valid" % ok if not bad and ok else
      "check-distributed: messages without a valid MAC: %s (%d valid)" % (bad, ok))
sys.exit(1 if bad or not ok else 0)
PY
}

# Launch SET on every host (namespace) at once: run_hosts LABEL SET TAGS... -- hil-launch options
run_hosts() {
  local label=$1 set_file=$2; shift 2
  local tags=()
  while [ "$1" != "--" ]; do tags+=("$1"); shift; done
  shift
  pids=()
  # one run across the hosts: every host's hil-launch is given the same run id
  local run_id
  run_id=$(od -An -N8 -tx8 /dev/urandom | tr -d ' \n')
  for i in "${!tags[@]}"; do
    ip netns exec "$prefix$id-$i" "$bin/hil-launch" "$set_file" --host="${tags[$i]}" --lcm-url="$dist" \
      --run-id="$run_id" --run-dir="$tmp/$label-${tags[$i]}" --probe=1 --key-file="$key" "$@" >"$tmp/$label-${tags[$i]}.out" 2>&1 &
    pids+=($!)
  done
  local rc=0 r
  for i in "${!tags[@]}"; do
    wait "${pids[$i]}"
    r=$?
    if [ "$r" -ne 0 ]; then
      rc=$r
      echo "check-distributed: host ${tags[$i]}: hil-launch exit $r"
      grep -v '| rig_' "$tmp/$label-${tags[$i]}.out" | tail -n 15
    fi
  done
  pids=()
  return "$rc"
}

check_set() {
  local set_file=$1 dur=$2 rt=$3 name t0
  name=$(basename "$set_file" .ini)
  local tags=()
  mapfile -t tags < <(set_hosts "$set_file")
  local rec
  rec=$(recorder_host "$set_file")
  [ ${#tags[@]} -ge 2 ] || fail "$set_file: fewer than two host tags (${tags[*]}): nothing to distribute"
  [ ${#tags[@]} -le $nhosts ] || fail "$set_file: ${#tags[@]} host tags, more than the $nhosts namespaces"
  [ -n "$rec" ] || fail "$set_file: no process with role = recorder"

  t0=$(date +%s)
  echo "check-distributed: $name: one host, $dur s lockstep"
  ip netns exec "${prefix}$id-0" "$bin/hil-launch" "$set_file" --lockstep --duration="$dur" --lcm-url="$one" \
    --run-dir="$tmp/$name-one" --probe=0 >"$tmp/$name-one.out" 2>&1 || { grep -v '| rig_' "$tmp/$name-one.out" | tail -n 20; fail "$name: the one-host run failed"; }

  echo "check-distributed: $name: ${#tags[@]} hosts (namespaces: ${tags[*]}), $dur s lockstep, $dist"
  run_hosts "$name-ls" "$set_file" "${tags[@]}" -- --lockstep --duration="$dur" ||
    fail "$name: a host's part of the lockstep set failed"
  digest "$tmp/$name-one/run.lcmlog" >"$tmp/$name-one.sha" || fail "$name: cannot read the one-host log"
  digest "$tmp/$name-ls-$rec/run.lcmlog" >"$tmp/$name-dist.sha" || fail "$name: cannot read the distributed log"
  awk '{ printf "  %-17s %6d messages  %s\n", $1, $2, substr($3, 1, 16) }' "$tmp/$name-dist.sha"
  [ -s "$tmp/$name-dist.sha" ] || fail "$name: no data channel in the distributed log"
  cmp -s "$tmp/$name-one.sha" "$tmp/$name-dist.sha" ||
    { diff "$tmp/$name-one.sha" "$tmp/$name-dist.sha"; fail "$name: payloads differ from the one-host run"; }
  grep -h "steps, sim" "$tmp/$name-ls-"*/logs/hil-clock.log | sed 's/^/  /'
  check_macs "$tmp/$name-ls-$rec/run.lcmlog" "$key" || fail "$name: the lockstep bus across hosts was not authenticated"
  echo "check-distributed: $name: lockstep ok: ${#tags[@]} hosts give the same payloads as one host on all" \
    "$(wc -l <"$tmp/$name-dist.sha") data channels ($(($(date +%s) - t0)) s wall)"

  # Real time, as in the lab: the same split for $rt wall seconds.
  t0=$(date +%s)
  echo "check-distributed: $name: ${#tags[@]} hosts, $rt s real time"
  run_hosts "$name-rt" "$set_file" "${tags[@]}" -- --realtime --duration="$rt" ||
    fail "$name: a host's part of the real-time set failed"
  python3 - "$gen_py" "$tmp/$name-rt-$rec/run.lcmlog" "$tmp/$name-dist.sha" "$set_file" <<'PY' ||
import re, struct, sys
sys.path.insert(0, sys.argv[1])
from hil.heartbeat_t import heartbeat_t
from hil.controller_status_t import controller_status_t as cs
from hil.rig_fault_t import rig_fault_t
from hil.plant_truth_t import plant_truth_t
want = [l.split()[0] for l in open(sys.argv[3])]
procs = [m.group(1) for m in re.finditer(r"^\[process ([^\]]+)\]", open(sys.argv[4]).read(), re.M)]
modes = ["wait", "approach", "captured", "safe", "abort"]
import hil_lcmlog
n, hb, status, faults, truth = {}, {}, [], [], []
try:
    evs = list(hil_lcmlog.events(sys.argv[2]))
except hil_lcmlog.Damaged as e:
    hil_lcmlog.exit_damaged(e, "check-distributed")
for ts, ch, p, _ in evs:
    n[ch] = n.get(ch, 0) + 1
    if ch == "HEARTBEAT":
        m = heartbeat_t.decode(p); hb.setdefault(m.name, []).append(m.state)
    elif ch == "CONTROLLER_STATUS":
        m = cs.decode(p); status.append((m.mode, sum(x * x for x in m.dP_I) ** 0.5, m.reason, m.utime))
    elif ch == "RIG_FAULT":
        m = rig_fault_t.decode(p)
        if m.code != rig_fault_t.CODE_RESET: faults.append((m.utime, m.code, m.text))
    elif ch == "PLANT_TRUTH":  # its stamp and when the recorder (on the rig's host) had it
        truth.append((plant_truth_t.decode(p).utime, ts))
bad = []
for c in want:
    print("  %-17s %6d messages" % (c, n.get(c, 0)))
    if not n.get(c): bad.append("%s did not reach the recorder's host" % c)
for p in procs:
    if p == "hil-clock" and p not in hb: continue  # the lockstep master: not run in real time
    if p not in hb: bad.append("no HEARTBEAT of %s reached the recorder's host" % p)
    elif heartbeat_t.STATE_ERROR in hb[p]: bad.append("%s reported ERROR" % p)
# The rig's supervisor stops the robots (a controlled stop, RIG_FAULT) when
# its input comes too late: PLANT_TRUTH silent past [supervisor]
# truth_timeout, or the reference it extrapolates from late samples beyond a
# limit (accel, jump). On a loaded 2-core machine a real-time run may exceed
# that margin (docs/OPERATIONS.md, "check-distributed"); what the set must
# then do is fail safe: the camera stops measuring a rig that does not track,
# and the controller holds, never before the rig's stop. Any other rig fault,
# or a hold of the controller before one, is a failure.
margin = {rig_fault_t.CODE_INPUT_STALE, rig_fault_t.CODE_ACCEL_LIMIT, rig_fault_t.CODE_JUMP}
t_stop = None
if faults:
    late = max((r - u) * 1e-3 for u, r in truth) if truth else float("nan")
    gap = max(((b[0] - a[0]) * 1e-3 for a, b in zip(truth, truth[1:])), default=float("nan"))
    load = open("/proc/loadavg").read().split()[0]
    t_rt0 = status[0][3] if status else faults[0][0]
    print("  rig: stopped at %.2f s: %s (PLANT_TRUTH at the rig's host: at most %.1f ms late, %.1f ms between "
          "stamps; load average %s)" % ((faults[0][0] - t_rt0) * 1e-6, faults[0][2], late, gap, load))
    if faults[0][1] in margin:
        t_stop = faults[0][0]
        print("check-distributed: real-time margin exceeded on this machine: the rig stopped on late input; "
              "asserting that the set failed safe")
    else:
        bad.append("the rig faulted: %s" % faults[0][2])
if "CONTROLLER_STATUS" in want:
    seen = sorted({modes[m] if 0 <= m < len(modes) else str(m) for m, _, _, _ in status})
    dP = [d for m, d, _, _ in status if m in (cs.MODE_APPROACH, cs.MODE_CAPTURED)]  # WAIT has no pose yet
    print("  controller: modes %s; |dP| %s" % (", ".join(seen), "%.4f m -> %.4f m over %d cycles" % (dP[0], dP[-1], len(dP))
                                               if dP else "never computed"))
    held = [(m, r, t) for m, _, r, t in status if m in (cs.MODE_SAFE, cs.MODE_ABORT)]
    if t_stop is None or (held and held[0][2] < t_stop):
        if not dP: bad.append("the controller never approached")
        elif not dP[-1] < dP[0]: bad.append("|dP| did not shrink")
    if held:  # name when and why (controller_status_t REASON_*), for the one who reads the failure
        t0 = status[0][3]
        what = "first %s (reason %d) at %.2f s, %d cycles held" % (modes[held[0][0]], held[0][1],
                                                                   (held[0][2] - t0) * 1e-6, len(held))
        if t_stop is not None and held[0][2] >= t_stop:
            print("  controller: held after the rig's stop: %s" % what)
        else:
            bad.append("the controller went SAFE or ABORT: " + what)
for b in bad: print("check-distributed: " + b)
sys.exit(1 if bad else 0)
PY
    fail "$name: the real-time run across hosts"
  check_macs "$tmp/$name-rt-$rec/run.lcmlog" "$key" || fail "$name: the real-time bus across hosts was not authenticated"
  echo "check-distributed: $name: real time ok: every channel and heartbeat crossed the ${#tags[@]} hosts" \
    "($(($(date +%s) - t0)) s wall)"
}

for s in "${sets[@]}"; do
  case "$(basename "$s")" in
  capture*) check_set "$s" "${DIST_CAPTURE_S:-8}" "${DIST_CAPTURE_RT_S:-10}" ;;
  *) check_set "$s" "${DIST_S:-4}" "${DIST_RT_S:-4}" ;;
  esac
done
echo "check-distributed: ok: ${#sets[@]} sets; lockstep identical to one host, real time crosses every host," \
  "every message across hosts authenticated"
