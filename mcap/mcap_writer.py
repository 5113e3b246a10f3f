#!/usr/bin/env python3
"""hil-mcap's file writer: the MCAP project's own writer (the `mcap` package
of PyPI, pinned in deps/python.txt) fed by hil-mcap through a pipe.

Usage: mcap_writer.py OUT.mcap COMPRESSION   (zstd, lz4 or none)

Reads records from standard input, little-endian (mcap/mcap_app.c writes them):
  b'S' u16 id, u16 n, name, u16 n, encoding, u32 n, data     a schema
  b'C' u16 id, u16 schema_id, u16 n, topic, u16 n, encoding  a channel
  b'M' u16 channel, u32 seq, i64 log_ns, i64 publish_ns, u32 n, data
  b'E'                                                        the end
Exit 0 when the end record came and the file is finished; 1 otherwise.
"""
import struct
import sys

from mcap.writer import CompressionType, Writer


def main():
    if len(sys.argv) != 3 or sys.argv[2] not in ("zstd", "lz4", "none"):
        sys.stderr.write("usage: mcap_writer.py OUT.mcap zstd|lz4|none\n")
        return 2
    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[sys.argv[2]]
    inp = sys.stdin.buffer

    def take(n):
        b = inp.read(n)
        if len(b) != n:
            raise EOFError("input ends inside a record")
        return b

    def text(width):
        (n,) = struct.unpack("<H" if width == 2 else "<I", take(width))
        return take(n)

    schemas, channels = {0: 0}, {}
    msg_head = struct.Struct("<HIqqI")
    with open(sys.argv[1], "wb") as f:
        w = Writer(f, compression=comp)
        w.start(profile="", library="hil-mcap (mcap %s)" % _version())
        try:
            while True:
                kind = take(1)
                if kind == b"M":
                    cid, seq, log_ns, pub_ns, n = msg_head.unpack(take(msg_head.size))
                    w.add_message(channels[cid], log_ns, take(n), pub_ns, seq)
                elif kind == b"S":
                    (sid,) = struct.unpack("<H", take(2))
                    name, enc, data = text(2).decode(), text(2).decode(), text(4)
                    schemas[sid] = w.register_schema(name, enc, data)
                elif kind == b"C":
                    cid, sid = struct.unpack("<HH", take(4))
                    topic, enc = text(2).decode(), text(2).decode()
                    channels[cid] = w.register_channel(topic, enc, schemas[sid])
                elif kind == b"E":
                    break
                else:
                    raise ValueError("unknown record %r" % kind)
        except (EOFError, KeyError, ValueError) as e:
            sys.stderr.write("mcap_writer.py: %s\n" % e)
            w.finish()
            return 1
        w.finish()
    return 0


def _version():
    try:
        from importlib.metadata import version

        return version("mcap")
    except Exception:  # noqa: BLE001 - only for the header's library string
        return "?"


if __name__ == "__main__":
    sys.exit(main())
