"""The lcm-logger format, read strictly, for the Python log readers of the
tools (tools/channel-hashes.sh, tools/check-distributed.sh).

Per event: sync word 0xEDA1DA01, int64 event number, int64 timestamp (us),
int32 channel length, int32 data length (all big endian), the channel, the
data. A damaged log (a wrong sync word, a channel or data length that runs
past the end, a cut header, a channel that is not text) is never read
silently short: events() raises Damaged naming the byte offset of the
event where the damage is, as the C readers (common/hil_log.h) name it, and
exit_damaged() ends the tool with that message and exit status 3 (the
status of hil-report and hil-truthdiff on a damaged log).
"""
import struct
import sys

SYNC = 0xEDA1DA01
HEADER = 28
CHANNEL_MAX = 255  # common/hil_log.h HIL_LOG_CHANNEL_MAX
DAMAGED_EXIT = 3


class Damaged(Exception):
    """The log is damaged at byte offset (the event header's)."""

    def __init__(self, path, offset, reason):
        super().__init__("%s: damaged at byte %d (%s)" % (path, offset, reason))
        self.offset = offset


def events(path):
    """Yield (timestamp_us, channel, data, offset) for each event of path, in
    order; raise Damaged at the first damage."""
    with open(path, "rb") as f:
        data = f.read()
    off, n = 0, len(data)
    while off < n:
        if off + HEADER > n:
            raise Damaged(path, off, "truncated header")
        sync, _num, ts, clen, dlen = struct.unpack_from(">IqqII", data, off)
        if sync != SYNC:
            raise Damaged(path, off, "bad magic")
        if clen > CHANNEL_MAX:
            raise Damaged(path, off, "channel length")
        end = off + HEADER + clen + dlen
        if end > n:
            raise Damaged(path, off, "data beyond end of file")
        try:
            ch = data[off + HEADER:off + HEADER + clen].decode("ascii")
        except UnicodeDecodeError:
            raise Damaged(path, off, "channel not text") from None
        yield ts, ch, data[off + HEADER + clen:end], off
        off = end


def exit_damaged(err, prog):
    """End the tool on a Damaged error: one line on stderr, exit 3."""
    sys.stderr.write("%s: %s; no result from a damaged log\n" % (prog, err))
    sys.exit(DAMAGED_EXIT)
