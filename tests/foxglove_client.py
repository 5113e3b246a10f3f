#!/usr/bin/env python3
"""tests/test_foxglove.c's client of hil-foxglove: Foxglove's WebSocket
protocol (the SDK's documented subprotocol "foxglove.sdk.v1": JSON
text frames serverInfo and advertise, a subscribe request, binary
messageData frames: opcode 1, u32 subscription, u64 log time, payload) over
a minimal RFC 6455 client of the standard library (no WebSocket client is
installed; this one only connects, reads and sends one masked text frame).

Usage: foxglove_client.py PORT TIMEOUT_S
Connects to 127.0.0.1:PORT (retrying until the server is up), subscribes to
/tf and /scene/space, and prints the first message of each as JSON
{"advertised": [topics], "tf": {...}, "space": {...}, "schemas": {topic: name}},
then "IT SEC NSEC X Y Z" for /tf's I->T; exit 0, or 1 at the time-out.
"""
import base64
import json
import os
import socket
import struct
import sys
import time


def connect(port, deadline):
    while True:
        try:
            s = socket.create_connection(("127.0.0.1", port), timeout=1.0)
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall(("GET / HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               "Sec-WebSocket-Key: %s\r\nSec-WebSocket-Version: 13\r\n"
               "Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n" % (port, key)).encode())
    head = b""
    while b"\r\n\r\n" not in head:
        b = s.recv(1)
        if not b:
            raise EOFError("closed in the handshake")
        head += b
    if b" 101 " not in head.split(b"\r\n")[0]:
        raise ValueError("handshake refused: %r" % head)
    return s


def recv_exact(s, n):
    out = b""
    while len(out) < n:
        b = s.recv(n - len(out))
        if not b:
            raise EOFError("closed")
        out += b
    return out


def frames(s):
    """(opcode, payload) of each whole message (fragments joined)."""
    buf, op0 = b"", None
    while True:
        b0, b1 = recv_exact(s, 2)
        n = b1 & 0x7F
        if n == 126:
            (n,) = struct.unpack(">H", recv_exact(s, 2))
        elif n == 127:
            (n,) = struct.unpack(">Q", recv_exact(s, 8))
        mask = recv_exact(s, 4) if b1 & 0x80 else None
        data = recv_exact(s, n)
        if mask:
            data = bytes(c ^ mask[i % 4] for i, c in enumerate(data))
        op = b0 & 0x0F
        if op >= 8:  # close, ping, pong
            if op == 8:
                raise EOFError("server closed")
            continue
        buf, op0 = (buf + data, op0) if op == 0 else (data, op)
        if b0 & 0x80:
            yield op0, buf
            buf = b""


def send_text(s, text):
    data, mask = text.encode(), os.urandom(4)
    n = len(data)
    head = bytes([0x81]) + (bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack(">H", n))
    s.sendall(head + mask + bytes(c ^ mask[i % 4] for i, c in enumerate(data)))


def main():
    port, timeout = int(sys.argv[1]), float(sys.argv[2])
    deadline = time.monotonic() + timeout
    want = ("/tf", "/scene/space")
    try:
        s = connect(port, deadline)
        s.settimeout(max(0.1, deadline - time.monotonic()))
        chans, subs, got = {}, {}, {}
        for op, data in frames(s):
            if time.monotonic() > deadline:
                break
            if op == 1:
                j = json.loads(data)
                if j.get("op") == "advertise":
                    for c in j["channels"]:
                        chans[c["topic"]] = c
                        if c["topic"] in want and c["topic"] not in subs.values():
                            sid = len(subs) + 1
                            subs[sid] = c["topic"]
                            send_text(s, json.dumps({"op": "subscribe",
                                                     "subscriptions": [{"id": sid, "channelId": c["id"]}]}))
            elif op == 2 and data[0] == 1:
                sid, log_ns = struct.unpack("<IQ", data[1:13])
                topic = subs.get(sid)
                if topic and topic not in got:
                    got[topic] = json.loads(data[13:])
                    got[topic]["_log_ns"] = log_ns
                if all(t in got for t in want):
                    print(json.dumps({"advertised": sorted(chans), "tf": got["/tf"], "space": got["/scene/space"],
                                      "schemas": {t: c.get("schemaName") for t, c in chans.items()}}))
                    # I->T of /tf, exactly (repr: the shortest text that reads back the same double)
                    for x in got["/tf"]["transforms"]:
                        if (x["parent_frame_id"], x["child_frame_id"]) == ("I", "T"):
                            v, ts = x["translation"], x["timestamp"]
                            print("IT %d %d %r %r %r" % (ts["sec"], ts["nsec"], v["x"], v["y"], v["z"]))
                    s.sendall(bytes([0x88, 0x80]) + os.urandom(4))  # close, masked, no payload
                    s.close()
                    return 0
    except (OSError, EOFError, ValueError) as e:
        sys.stderr.write("foxglove_client: %s\n" % e)
        return 1
    sys.stderr.write("foxglove_client: time-out\n")
    return 1


if __name__ == "__main__":
    sys.exit(main())
