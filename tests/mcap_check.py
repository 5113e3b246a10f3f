#!/usr/bin/env python3
"""tests/test_mcap.c's independent reader: an MCAP file of hil-mcap read back
with the MCAP project's Python reader (build/venv, deps/python.txt), which
shares no code with the file's writer (the Foxglove SDK's, in Rust), checked
against what the test wrote into the log (REF, JSON) and against the run's
config files, read here with configparser. Nothing of hil-mcap's code is used:
the expected transforms are recomputed from PLANT_TRUTH's and RIG_STATE's
fields as docs/NOTATION.md defines them.

Usage: mcap_check.py FILE.mcap REF.json      the full check, exit 0 or 1
       mcap_check.py --counts FILE.mcap      prints {"topic": count} as JSON
       mcap_check.py --layout FILE.mcap LAYOUT.json
                                             every topic and field a Foxglove layout
                                             plots or shows is in the file
"""
import base64
import configparser
import json
import math
import os
import sys

from mcap.reader import make_reader

TOL = 1e-12


def fail(msg):
    sys.stderr.write("mcap_check: %s\n" % msg)
    sys.exit(1)


def read_all(path):
    out = []
    with open(path, "rb") as f:
        r = make_reader(f)
        for schema, channel, message in r.iter_messages():
            out.append((schema, channel, message))
        summary = r.get_summary()
    if summary is None or summary.statistics is None:
        fail("%s: no summary statistics" % path)
    if summary.statistics.message_count != len(out):
        fail("statistics say %d messages, %d read" % (summary.statistics.message_count, len(out)))
    return out


def ini(path):
    c = configparser.ConfigParser()
    c.read(path)
    return c


def nums(c, group, key):
    return [float(x) for x in c[group][key].split(";")]


def find_ini(root, *groups):
    for d, _, files in sorted(os.walk(root)):
        for f in sorted(files):
            if f.endswith(".ini"):
                c = configparser.ConfigParser(strict=False)
                try:
                    c.read(os.path.join(d, f))
                except configparser.Error:
                    continue
                if all(c.has_section(g) for g in groups):
                    return c
    fail("no .ini with %s under %s" % (groups, root))


# ---- quaternions (w, x, y, z) as docs/NOTATION.md ----
def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def qrot(q, v):
    w, x, y, z = qmul(qmul(q, (0.0, v[0], v[1], v[2])), (q[0], -q[1], -q[2], -q[3]))
    return (x, y, z)


def qnorm(q):
    n = math.sqrt(sum(c * c for c in q))
    return tuple(c / n for c in q)


def fox_q(r):  # Foxglove's {x, y, z, w}
    return (r["w"], r["x"], r["y"], r["z"])


def fox_v(v):
    return (v["x"], v["y"], v["z"])


def same_rot(a, b, tol, what):
    d = abs(sum(x * y for x, y in zip(qnorm(a), qnorm(b))))
    if 1 - d > tol:
        fail("%s: rotation %s, expected %s" % (what, a, b))


def same_vec(a, b, tol, what):
    if len(a) != len(b) or max(abs(x - y) for x, y in zip(a, b)) > tol:
        fail("%s: %s, expected %s" % (what, a, b))


# ---- the scene's JSON against the Foxglove SDK's own message types ----
# Each key of a Foxglove message, the SDK class of its value (a list: of its
# elements); the rest are scalars, strings or lists of numbers.
FOX_FIELDS = {
    "timestamp": "Timestamp", "lifetime": "Duration", "pose": "Pose", "position": "Vector3",
    "orientation": "Quaternion", "rotation": "Quaternion", "translation": "Vector3", "size": "Vector3",
    "color": "Color", "colors": "Color", "points": "Point3", "entities": "SceneEntity",
    "deletions": "SceneEntityDeletion", "transforms": "FrameTransform", "metadata": "KeyValuePair",
    "cubes": "CubePrimitive", "lines": "LinePrimitive", "cylinders": "CylinderPrimitive",
    "spheres": "SpherePrimitive", "arrows": "ArrowPrimitive", "texts": "TextPrimitive",
}
FOX_ENUMS = {
    ("LinePrimitive", "type"): "LinePrimitiveLineType",
    ("SceneEntityDeletion", "type"): "SceneEntityDeletionType",
}


def fox_build(cls_name, obj, where):
    """The SDK's message cls_name (foxglove.messages) made from a JSON object
    of the file: fails on a key the SDK's type lacks or a value of the wrong
    type, so the scene's hand-written JSON Schemas (mcap/mcap_foxglove.c)
    are checked against the SDK's definitions (the protobuf schemas Foxglove
    publishes). Returns the message, encoded by the SDK as a last check."""
    import foxglove.messages as fm

    kw = {}
    for k, v in obj.items():
        enum = FOX_ENUMS.get((cls_name, k))
        if enum:
            members = [getattr(getattr(fm, enum), a) for a in dir(getattr(fm, enum)) if a[:1].isupper()]
            hit = [e for e in members if int(e) == v]
            if len(hit) != 1:
                fail("%s: %s.%s = %r is no %s" % (where, cls_name, k, v, enum))
            v = hit[0]
        elif k == "data" and cls_name == "RawImage":
            v = base64.b64decode(v)
        elif k in FOX_FIELDS:
            sub = FOX_FIELDS[k]
            v = [fox_build(sub, x, where) for x in v] if isinstance(v, list) else fox_build(sub, v, where)
        kw[k] = v
    try:
        cls = getattr(fm, cls_name)
        msg = cls(kw["sec"], kw.get("nsec")) if cls_name in ("Timestamp", "Duration") else cls(**kw)
        if hasattr(msg, "encode"):
            msg.encode()
    except (TypeError, ValueError, OverflowError, AttributeError) as e:
        fail("%s: %s %s: not the Foxglove SDK's type: %s" % (where, cls_name, sorted(obj), e))
    return msg


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--counts":
        counts = {}
        for _, ch, _ in read_all(sys.argv[2]):
            counts[ch.topic] = counts.get(ch.topic, 0) + 1
        print(json.dumps(counts, sort_keys=True))
        return 0
    if len(sys.argv) == 4 and sys.argv[1] == "--layout":
        return check_layout(sys.argv[2], sys.argv[3])
    msgs = read_all(sys.argv[1])
    ref = json.load(open(sys.argv[2]))
    by_topic = {}
    for s, ch, m in msgs:
        by_topic.setdefault(ch.topic, []).append((s, ch, m))

    # every LCM channel, each message once, in the log's order
    for topic, n in ref["counts"].items():
        got = len(by_topic.get(topic, []))
        if got != n:
            fail("%s: %d messages, the log has %d" % (topic, got, n))
    # JSON messages: exactly the schema's properties, every one
    for s, ch, m in msgs:
        if ch.message_encoding == "json":
            props = json.loads(s.data)["properties"]
            obj = json.loads(m.data)
            if set(obj) - set(props) or (s.name.startswith("hil.") and set(obj) != set(props)):
                fail("%s: fields %s, schema %s" % (ch.topic, sorted(obj), sorted(props)))
    # the scene's messages: each one the Foxglove SDK's own type
    n_fox = 0
    for s, ch, m in msgs:
        if s is not None and s.name.startswith("foxglove."):
            fox_build(s.name[len("foxglove."):], json.loads(m.data), ch.topic)
            n_fox += 1
    if n_fox == 0:
        fail("no Foxglove scene messages")
    # raw events: their bytes
    raw = [m.data.hex() for _, ch, m in by_topic.get("FOREIGN", [])]
    if raw != [r["hex"] for r in ref["raw"]]:
        fail("FOREIGN: raw bytes differ")

    # PLANT_TRUTH: every field back exactly, log time, publish time, sequence
    truths = by_topic["PLANT_TRUTH"]
    for (_, _, m), t in zip(truths, ref["truth"]):
        j = json.loads(m.data)
        for k in ("r0_I", "q_IB", "pe_I", "q_IE", "rt_I", "q_IT", "theta"):
            if j[k] != t[k]:
                fail("PLANT_TRUTH %s: %s, wrote %s" % (k, j[k], t[k]))
        # the Foxglove SDK writes the log time as the publish time; the
        # message's own time and seq are in its JSON
        if m.log_time != t["log_us"] * 1000 or m.publish_time != m.log_time:
            fail("PLANT_TRUTH times: %d %d" % (m.log_time, m.publish_time))
        if j["utime"] != t["utime"] or j["seq"] != t["seq"]:
            fail("PLANT_TRUTH utime, seq: %d %d, wrote %d %d" % (j["utime"], j["seq"], t["utime"], t["seq"]))

    cfg = ref["config"]
    scn = find_ini(cfg, "truth", "target")
    p_TG, q_TG = nums(scn, "target", "p_TG"), qnorm(nums(scn, "target", "q_TG"))
    rig = find_ini(cfg, "robot_a", "robot_b")
    robot = find_ini(cfg, "robot", "link1")
    cam = find_ini(cfg, "camera", "output")

    # /tf: the transforms at each truth's time, recomputed from its fields
    tf = {}
    for _, _, m in by_topic["/tf"]:
        for x in json.loads(m.data)["transforms"]:
            ts = x["timestamp"]
            tf[(x["parent_frame_id"], x["child_frame_id"], ts["sec"] * 10**9 + ts["nsec"])] = x
    n_checked = 0
    for t in ref["truth"]:
        pt = max(t["utime"], 0) * 1000
        for parent, child, p, q in (("I", "B", t["r0_I"], t["q_IB"]), ("I", "E", t["pe_I"], t["q_IE"]),
                                    ("I", "T", t["rt_I"], t["q_IT"]), ("T", "G", p_TG, q_TG)):
            x = tf.get((parent, child, pt))
            if x is None:
                fail("/tf: no %s->%s at %d" % (parent, child, pt))
            same_vec(fox_v(x["translation"]), p, TOL, "%s->%s" % (parent, child))
            same_rot(fox_q(x["rotation"]), q, TOL, "%s->%s" % (parent, child))
            n_checked += 1
        # G in I through the file's chain I->T->G, against the truth's target pose
        tt, tg = tf[("I", "T", pt)], tf[("T", "G", pt)]
        tg_I = qrot(fox_q(tt["rotation"]), fox_v(tg["translation"]))
        g_file = [a + b for a, b in zip(fox_v(tt["translation"]), tg_I)]
        g_truth = [a + b for a, b in zip(t["rt_I"], qrot(qnorm(t["q_IT"]), p_TG))]
        same_vec(g_file, g_truth, 1e-9, "G in I")
    for r in ref["rig"]:
        pt = max(r["utime"], 0) * 1000
        for parent, child, p, q in (("L", "C", r["p_LC"], r["q_LC"]), ("L", "M", r["p_LM"], r["q_LM"]),
                                    ("L", "robot_A", nums(rig, "robot_a", "p_Lb"), nums(rig, "robot_a", "q_Lb")),
                                    ("L", "robot_B", nums(rig, "robot_b", "p_Lb"), nums(rig, "robot_b", "q_Lb"))):
            x = tf.get((parent, child, pt))
            if x is None:
                fail("/tf: no %s->%s at %d" % (parent, child, pt))
            same_vec(fox_v(x["translation"]), p, TOL, "%s->%s" % (parent, child))
            same_rot(fox_q(x["rotation"]), q, TOL, "%s->%s" % (parent, child))
            n_checked += 1

    # /fig7: Figure 7's errors, G relative to E in I (Eq. 28, 29), from the truth's fields
    fig7 = by_topic["/fig7"]
    if len(fig7) != len(ref["truth"]):
        fail("/fig7: %d for %d truths" % (len(fig7), len(ref["truth"])))
    for (_, _, m), t in zip(fig7, ref["truth"]):
        j = json.loads(m.data)
        q_IT, q_IE = qnorm(t["q_IT"]), qnorm(t["q_IE"])
        p_G = [a + b for a, b in zip(t["rt_I"], qrot(q_IT, p_TG))]
        dP = math.dist(p_G, t["pe_I"]) * 1e3
        q = qmul(qmul(q_IT, q_TG), (q_IE[0], -q_IE[1], -q_IE[2], -q_IE[3]))  # R_IG R_IE^T
        chi = math.degrees(2 * math.acos(min(1.0, abs(qnorm(q)[0]))))
        same_vec([j["dP_norm_mm"], j["dPhi_norm_deg"]], [dP, chi], 1e-6, "/fig7")

    # /scene/space: the arm's line starts at the carrier centroid r0 and its
    # segments are the rigid links: |b0| then |a_i + b_i| of the robot file
    lengths = [math.sqrt(sum(c * c for c in nums(robot, "base", "b")))]
    for i in range(1, int(robot["robot"]["joints"]) + 1):
        a, b = nums(robot, "link%d" % i, "a"), nums(robot, "link%d" % i, "b")
        lengths.append(math.sqrt(sum((x + y) ** 2 for x, y in zip(a, b))))
    space = by_topic["/scene/space"]
    if len(space) != len(ref["truth"]):
        fail("/scene/space: %d updates for %d truths" % (len(space), len(ref["truth"])))
    for (_, _, m), t in zip(space, ref["truth"]):
        ents = {e["id"]: e for e in json.loads(m.data)["entities"]}
        for eid, frame in (("carrier", "B"), ("target", "T"), ("tag", "G"), ("end_effector", "E"), ("arm", "I")):
            if ents.get(eid, {}).get("frame_id") != frame:
                fail("/scene/space: entity %s not in frame %s" % (eid, frame))
        pts = [fox_v(p) for p in ents["arm"]["lines"][0]["points"]]
        same_vec(pts[0], t["r0_I"], TOL, "arm start")
        seg = [math.dist(a, b) for a, b in zip(pts, pts[1:])]
        same_vec(seg, lengths, 1e-9, "arm link lengths")
        n_checked += 1

    # /camera/image and /camera/calibration
    s = int(cam["output"]["image_scale"])
    fx, fy, cx, cy = (float(cam["camera"][k]) for k in ("fx", "fy", "cx", "cy"))
    imgs, cals = by_topic.get("/camera/image", []), by_topic.get("/camera/calibration", [])
    if len(imgs) != len(ref["images"]) or len(cals) != len(ref["images"]):
        fail("camera: %d images, %d calibrations for %d" % (len(imgs), len(cals), len(ref["images"])))
    for (_, _, m), (_, _, mc), im in zip(imgs, cals, ref["images"]):
        j, c = json.loads(m.data), json.loads(mc.data)
        w, h, st = im["width"], im["height"], im["stride"]
        if (j["width"], j["height"], j["step"], j["encoding"], j["frame_id"]) != (w, h, st, "mono8", "C"):
            fail("/camera/image header %s" % {k: j[k] for k in ("width", "height", "step", "encoding")})
        want = bytes((x * 7 + y * 13 + im["seed"]) & 0xFF for y in range(h) for x in range(st))
        if base64.b64decode(j["data"]) != want:
            fail("/camera/image pixels")
        # block means of s x s pixels: small pixel x is centred on full pixel s x + (s - 1) / 2
        K = [fx / s, 0, (cx - (s - 1) / 2) / s, 0, fy / s, (cy - (s - 1) / 2) / s, 0, 0, 1]
        same_vec(c["K"], K, 1e-12, "calibration K")
        if (c["width"], c["height"]) != (w, h):
            fail("calibration size")
    print("mcap_check: %d messages read back; %d transforms and arm lines checked against PLANT_TRUTH and RIG_STATE"
          % (len(msgs), n_checked))
    return 0


def check_layout(mcap_path, layout_path):
    """Each panel's topic is in the file; each plotted path names a field
    of a message on it (filters {k==v} applied, [i] indexing an array)."""
    import re

    first = {}
    for _, ch, m in read_all(mcap_path):
        first.setdefault(ch.topic, []).append(m)
    layout = json.load(open(layout_path))
    n = 0
    for pid, cfg in layout["configById"].items():
        if pid not in json.dumps(layout["layout"]):
            fail("%s: panel %s is not in the layout tree" % (layout_path, pid))
        for t in list(cfg.get("topics", {})) + [v for k, v in cfg.get("imageMode", {}).items() if k.endswith("Topic")]:
            if t not in first:
                fail("%s: %s shows %s, not in the file" % (layout_path, pid, t))
            n += 1
        for p in cfg.get("paths", []):
            mt = re.fullmatch(r"(/?[^.{]+)((?:\{[a-z_]+==-?\d+\})*)\.([A-Za-z_0-9]+)(?:\[(\d+)\])?", p["value"])
            if not mt or mt.group(1) not in first:
                fail("%s: %s plots %s: no such topic" % (layout_path, pid, p["value"]))
            filters = re.findall(r"\{([a-z_]+)==(-?\d+)\}", mt.group(2))
            hits = [json.loads(m.data) for m in first[mt.group(1)]]
            hits = [j for j in hits if all(j.get(k) == int(v) for k, v in filters)]
            if not hits:
                fail("%s: %s plots %s: no message passes the filter" % (layout_path, pid, p["value"]))
            v = hits[-1].get(mt.group(3))
            if mt.group(4) is not None:
                v = v[int(mt.group(4))] if isinstance(v, list) and len(v) > int(mt.group(4)) else None
            if not isinstance(v, (int, float)):
                fail("%s: %s plots %s: not a number in the file" % (layout_path, pid, p["value"]))
            n += 1
    print("mcap_check: layout %s: %d topics and paths found in %s" % (layout_path, n, mcap_path))
    return 0


if __name__ == "__main__":
    sys.exit(main())
