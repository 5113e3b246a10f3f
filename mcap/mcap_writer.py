#!/usr/bin/env python3
"""hil-mcap's file writer and hil-foxglove's server: the Foxglove SDK (the
`foxglove-sdk` package of PyPI, pinned in deps/python.txt) fed through a pipe.

Usage: mcap_writer.py OUT.mcap COMPRESSION   (zstd, lz4 or none): an MCAP file
       mcap_writer.py --live HOST PORT        the SDK's WebSocket server, read-only
                                              (no client publishing, services or
                                              parameters), until the end record

Reads records from standard input, little-endian (mcap/mcap_app.c writes them):
  b'S' u16 id, u16 n, name, u16 n, encoding, u32 n, data     a schema
  b'C' u16 id, u16 schema_id, u16 n, topic, u16 n, encoding  a channel
  b'M' u16 channel, u32 seq, i64 log_ns, i64 publish_ns, u32 n, data
  b'E'                                                        the end
Exit 0 when the end record came and the file is finished; 1 otherwise.

The SDK takes a message's log time only: it writes the publish time equal
to the log time and numbers each channel's messages itself (its sequence),
so seq and publish_ns of the records are not in the file (each message's
JSON keeps its utime and seq).
"""
import os
import struct
import sys

import foxglove
from foxglove import Schema
from foxglove._foxglove_py import BaseChannel
from foxglove.mcap import MCAPCompression, MCAPWriteOptions


def main():
    live = len(sys.argv) == 4 and sys.argv[1] == "--live" and sys.argv[3].isdigit()
    if not live and (len(sys.argv) != 3 or sys.argv[2] not in ("zstd", "lz4", "none")):
        sys.stderr.write("usage: mcap_writer.py OUT.mcap zstd|lz4|none | --live HOST PORT\n")
        return 2
    inp = sys.stdin.buffer

    def take(n):
        b = inp.read(n)
        if len(b) != n:
            raise EOFError("input ends inside a record")
        return b

    def text(width):
        (n,) = struct.unpack("<H" if width == 2 else "<I", take(width))
        return take(n)

    foxglove.set_log_level("ERROR")
    schemas, channels = {0: None}, {}
    msg_head = struct.Struct("<HIqqI")
    if live:
        w = foxglove.start_server(name="hil-foxglove", host=sys.argv[2], port=int(sys.argv[3]))
        sys.stderr.write("hil-foxglove: serving ws://%s:%d (Foxglove: Open connection, Foxglove WebSocket)\n"
                         % (sys.argv[2], w.port))
        sys.stderr.flush()
        close = w.stop
    else:
        # 1 MiB chunks, with the summary, statistics and message indexes that
        # Foxglove seeks with (the SDK's defaults); one compression thread:
        # the machine's cores belong to the runs.
        comp = {"zstd": MCAPCompression.Zstd, "lz4": MCAPCompression.Lz4, "none": None}[sys.argv[2]]
        opts = MCAPWriteOptions(compression=comp, profile="", chunk_size=1 << 20, compression_threads=0)
        if os.path.lexists(sys.argv[1]):
            os.unlink(sys.argv[1])
        w = foxglove.open_mcap(sys.argv[1], writer_options=opts)
        close = w.close
    try:
        while True:
            kind = take(1)
            if kind == b"M":
                cid, _seq, log_ns, _pub_ns, n = msg_head.unpack(take(msg_head.size))
                channels[cid].log(take(n), log_ns)
            elif kind == b"S":
                (sid,) = struct.unpack("<H", take(2))
                name, enc, data = text(2).decode(), text(2).decode(), text(4)
                schemas[sid] = Schema(name=name, encoding=enc, data=data)
            elif kind == b"C":
                cid, sid = struct.unpack("<HH", take(4))
                topic, enc = text(2).decode(), text(2).decode()
                # the SDK's own channel (foxglove.Channel without its JSON-dict
                # conveniences): any encoding, with or without a schema
                channels[cid] = BaseChannel(topic, enc, schemas[sid], None)
            elif kind == b"E":
                break
            else:
                raise ValueError("unknown record %r" % kind)
    except (EOFError, KeyError, ValueError) as e:
        sys.stderr.write("mcap_writer.py: %s\n" % e)
        close()
        return 1
    close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
