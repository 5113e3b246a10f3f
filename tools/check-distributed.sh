#!/usr/bin/env bash
# make check-distributed: one set across several "hosts" on one machine.
# Each host is a network namespace with a veth pair on one bridge and a
# multicast route, so LCM's UDP multicast (ttl=1) crosses between them as
# it would across a lab network. The plant-side set runs split by its host
# tags (main: recorder; plant: plant, joints, gyro, clock; control: jog),
# one `hil-launch SET --host TAG` per namespace, in lockstep; its log must
# carry the same payloads on every data channel as the same run on one host.
# Then the same split in real time: every data channel must reach the
# recorder's host.
# Namespaces, bridge and processes are removed whatever happens.
#
#   tools/check-distributed.sh BUILD_DIR      (needs root; says so otherwise)
set -uo pipefail
build=${1:-build}
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
bin="$(cd "$build/bin" && pwd)"
set_file=config/sets/plant-side.ini
dur=${DIST_S:-4}

if [ "$(id -u)" -ne 0 ]; then
  echo "check-distributed: NOT RUN: network namespaces need root (run as root, as CI does)"
  exit 0
fi
if ! command -v ip >/dev/null || ! ip netns list >/dev/null 2>&1; then
  echo "check-distributed: NOT RUN: no 'ip netns' (iproute2) here"
  exit 0
fi

id=$$
br="hilbr$id"
hosts=(main plant control)
tmp=$(mktemp -d /tmp/hil-dist-XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; done
  sleep 0.5
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null; done
  wait 2>/dev/null
  for i in "${!hosts[@]}"; do ip netns del "hil$id-$i" 2>/dev/null; done
  ip link del "$br" 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT
trap 'echo "check-distributed: interrupted"; exit 130' INT TERM

fail() { echo "check-distributed: FAILED: $*"; exit 1; }

ip link add "$br" type bridge || fail "cannot create a bridge"
ip link set "$br" type bridge mcast_snooping 0
ip link set "$br" up
for i in "${!hosts[@]}"; do
  ns="hil$id-$i"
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

port1=$((7900 + id % 50))
port2=$((7950 + id % 50))
one="udpm://239.255.76.71:$port1?ttl=0"
dist="udpm://239.255.76.71:$port2?ttl=1"

echo "check-distributed: one host, $dur s lockstep"
"$bin/hil-launch" "$set_file" --duration="$dur" --lcm-url="$one" --run-dir="$tmp/one" --probe=0 \
  >"$tmp/one.out" 2>&1 || { tail -n 20 "$tmp/one.out"; fail "the one-host run failed"; }

echo "check-distributed: ${#hosts[@]} hosts (namespaces), $dur s lockstep, $dist"
for i in "${!hosts[@]}"; do
  ip netns exec "hil$id-$i" "$bin/hil-launch" "$set_file" --host="${hosts[$i]}" --duration="$dur" \
    --lcm-url="$dist" --run-dir="$tmp/${hosts[$i]}" --probe=1 >"$tmp/${hosts[$i]}.out" 2>&1 &
  pids+=($!)
done
rc=0
for i in "${!hosts[@]}"; do
  wait "${pids[$i]}" || { rc=$?; echo "check-distributed: host ${hosts[$i]}: hil-launch exit $rc"; tail -n 15 "$tmp/${hosts[$i]}.out"; }
done
pids=()
[ "$rc" -eq 0 ] || fail "a host's part of the set failed"

# Per data channel: message count and SHA-256 of the payloads, from each log.
digest() {
  python3 - "$1" <<'PY'
import hashlib, struct, sys
chans = ["PLANT_TRUTH", "JOINT_TORQUE", "JOINT_STATE", "GYRO", "JOINT_CMD"]
h = {c: hashlib.sha256() for c in chans}; n = {c: 0 for c in chans}
data = open(sys.argv[1], "rb").read(); off = 0
while off + 28 <= len(data):
    sync, _, _, cl, dl = struct.unpack_from(">IqqII", data, off)
    if sync != 0xEDA1DA01: sys.exit("bad sync word at %d" % off)
    off += 28; ch = data[off:off + cl].decode(); off += cl; payload = data[off:off + dl]; off += dl
    if ch in h: h[ch].update(payload); n[ch] += 1
for c in chans: print(c, n[c], h[c].hexdigest())
PY
}
digest "$tmp/one/run.lcmlog" >"$tmp/one.sha" || fail "cannot read the one-host log"
digest "$tmp/main/run.lcmlog" >"$tmp/dist.sha" || fail "cannot read the distributed log"
cat "$tmp/dist.sha" | awk '{ printf "  %-13s %6d messages  %s\n", $1, $2, substr($3, 1, 16) }'
grep -q " 0 " "$tmp/dist.sha" && fail "a channel is empty in the distributed log"
cmp -s "$tmp/one.sha" "$tmp/dist.sha" || { diff "$tmp/one.sha" "$tmp/dist.sha"; fail "payloads differ from the one-host run"; }
for h in "${hosts[@]}"; do grep -h "hil-launch: done" "$tmp/$h.out" | sed "s/^/  $h: /"; done
echo "check-distributed: lockstep ok: ${#hosts[@]} hosts give the same payloads as one host on every data channel"

# Real time, as in the lab: the same split, $dur wall seconds; every data
# channel crosses from its host to the recorder's.
echo "check-distributed: ${#hosts[@]} hosts, $dur s real time"
for i in "${!hosts[@]}"; do
  ip netns exec "hil$id-$i" "$bin/hil-launch" "$set_file" --realtime --host="${hosts[$i]}" --duration="$dur" \
    --lcm-url="$dist" --run-dir="$tmp/rt-${hosts[$i]}" --probe=1 >"$tmp/rt-${hosts[$i]}.out" 2>&1 &
  pids+=($!)
done
rc=0
for i in "${!hosts[@]}"; do
  wait "${pids[$i]}" || { rc=$?; echo "check-distributed: host ${hosts[$i]}: hil-launch exit $rc"; tail -n 15 "$tmp/rt-${hosts[$i]}.out"; }
done
pids=()
[ "$rc" -eq 0 ] || fail "a host's part of the real-time set failed"
digest "$tmp/rt-main/run.lcmlog" >"$tmp/rt.sha" || fail "cannot read the real-time log"
awk '{ printf "  %-13s %6d messages\n", $1, $2 }' "$tmp/rt.sha"
grep -q " 0 " "$tmp/rt.sha" && fail "a channel did not reach the recorder's host in real time"
echo "check-distributed: ok: lockstep identical to one host; real time crosses all ${#hosts[@]} hosts"
