#!/usr/bin/env bash
# SHA-256 of each data channel's payloads in a recorded lcm log (e.g. the
# run.lcmlog of `hil-launch config/sets/rig-side.ini --run-dir DIR`), as
# tools/channel-hashes.sh prints them for its own plant-side run: two runs
# that print the same lines published byte-identical payloads. HEARTBEAT
# (pid), CLOCK and CLOCK_ACK (join resends, the wake pattern) and
# LCM_SELF_TEST are left out.
#
#   rig/log-hashes.sh LOG [CHANNEL...]
#
# Output: one line per channel, "CHANNEL COUNT SHA256", in name order
# (default: every channel in the log but those three). Exit 0, 1 on an
# unreadable log.
set -euo pipefail
log=${1:?usage: log-hashes.sh LOG [CHANNEL...]}
shift
python3 - "$log" "$@" <<'PY'
import hashlib, struct, sys
skip = {"HEARTBEAT", "CLOCK", "CLOCK_ACK", "LCM_SELF_TEST"}
want = set(sys.argv[2:])
sums, count = {}, {}
try:
    data = open(sys.argv[1], "rb").read()
except OSError as e:
    sys.exit("log-hashes: %s" % e)
off = 0
# lcm-logger format: sync 0xEDA1DA01, int64 event number, int64 timestamp,
# int32 channel length, int32 data length (big endian), channel, data
while off + 28 <= len(data):
    sync, _num, _ts, clen, dlen = struct.unpack_from(">IqqII", data, off)
    if sync != 0xEDA1DA01:
        sys.exit("log-hashes: bad sync word at offset %d" % off)
    off += 28
    ch = data[off:off + clen].decode()
    off += clen
    if (ch in want) if want else (ch not in skip):
        sums.setdefault(ch, hashlib.sha256()).update(data[off:off + dlen])
        count[ch] = count.get(ch, 0) + 1
    off += dlen
for c in sorted(want | set(sums)):
    print(c, count.get(c, 0), sums[c].hexdigest() if c in sums else "-")
PY
