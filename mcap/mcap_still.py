#!/usr/bin/env python3
"""A still of hil-mcap's space scene, drawn from the file's own messages
(/tf and /scene/space, read with the MCAP project's reader) by gnuplot, for
where Foxglove cannot run: the carrier's box in B, the arm's links, the
target's box in T and its tag in G, in frame I, at a few times.

Usage: build/venv/bin/python3 mcap/mcap_still.py FILE.mcap OUT.png [T_S ...]
       (default times: the start, the middle and the end of the file)
"""
import json
import subprocess
import sys

from mcap.reader import make_reader


def qrot(q, v):  # q = (w, x, y, z)
    w, x, y, z = q
    tx, ty, tz = 2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])
    return (v[0] + w * tx + y * tz - z * ty, v[1] + w * ty + z * tx - x * tz, v[2] + w * tz + x * ty - y * tx)


def compose(a, b):  # (p, q) of A in I, (p, q) of B in A -> B in I
    pa, qa = a
    pb, qb = b
    p = tuple(x + y for x, y in zip(pa, qrot(qa, pb)))
    w1, x1, y1, z1 = qa
    w2, x2, y2, z2 = qb
    q = (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
         w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)
    return p, q


def box_edges(pose, centre, size):
    """The 12 edges of a box of size centred at centre in the frame pose."""
    h = [s / 2 for s in size]
    corners = [(sx * h[0], sy * h[1], sz * h[2]) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    pts = [compose(pose, (tuple(c + o for c, o in zip(k, centre)), (1, 0, 0, 0)))[0] for k in corners]
    edges = []
    for i in range(8):
        for j in range(i + 1, 8):
            if bin(i ^ j).count("1") == 1:
                edges.append((pts[i], pts[j]))
    return edges


def main():
    if len(sys.argv) < 3:
        sys.stderr.write(__doc__)
        return 2
    tf, scene = {}, []
    with open(sys.argv[1], "rb") as f:
        for _, ch, m in make_reader(f).iter_messages(topics=["/tf", "/scene/space"]):
            j = json.loads(m.data)
            if ch.topic == "/tf":
                for x in j["transforms"]:
                    r, t = x["rotation"], x["translation"]
                    pose = ((t["x"], t["y"], t["z"]), (r["w"], r["x"], r["y"], r["z"]))
                    tf[(x["child_frame_id"], m.publish_time)] = pose
            else:
                scene.append((m.publish_time, j))
    if not scene:
        sys.stderr.write("mcap_still.py: no /scene/space in %s\n" % sys.argv[1])
        return 1
    times = [float(t) * 1e9 for t in sys.argv[3:]] or [scene[0][0], scene[len(scene) // 2][0], scene[-1][0]]
    blocks, titles = [], []
    for want in times:
        t, j = min(scene, key=lambda s: abs(s[0] - want))
        pose = {"I": ((0, 0, 0), (1, 0, 0, 0))}
        for fr in ("B", "E", "T"):
            pose[fr] = tf[(fr, t)]
        if ("G", t) in tf:
            pose["G"] = compose(pose["T"], tf[("G", t)])
        entities = []
        for e in j["entities"]:
            if e["frame_id"] not in pose:
                continue
            lines = []
            for c in e.get("cubes", []):
                p = c["pose"]["position"]
                s = c["size"]
                for a, b in box_edges(pose[e["frame_id"]], (p["x"], p["y"], p["z"]), (s["x"], s["y"], s["z"])):
                    lines.append("%g %g %g\n%g %g %g\n\n\n" % (a + b))
            for ln in e.get("lines", []):
                pts = [compose(pose[e["frame_id"]], ((q["x"], q["y"], q["z"]), (1, 0, 0, 0)))[0] for q in ln["points"]]
                lines.append("".join("%g %g %g\n" % p for p in pts) + "\n")
            prim = (e.get("cubes") or e.get("lines"))[0]
            c = prim["color"]
            rgb = "#%02x%02x%02x" % tuple(int(255 * min(1.0, c[k])) for k in "rgb")
            width = 3 if e.get("lines") else 1.5
            entities.append(("".join(lines), rgb, width))
        blocks.append(entities)
        titles.append("t = %.1f s" % (t * 1e-9))
    n = len(blocks)
    gp = ["set terminal pngcairo size %d,520 font ',10'" % (460 * n), "set output '%s'" % sys.argv[2],
          "set multiplot layout 1,%d title 'hil-mcap: the space scene from /tf and /scene/space (frame I, m)'" % n,
          "set view equal xyz", "set view 65,35", "set xlabel 'x_I'", "set ylabel 'y_I'", "set zlabel 'z_I'",
          "unset key", "set ticslevel 0"]
    for k, (ents, title) in enumerate(zip(blocks, titles)):
        gp.append("set title '%s'" % title)
        terms = []
        for i, (data, rgb, width) in enumerate(ents):
            gp.append("$d%d_%d << EOD\n%sEOD" % (k, i, data))
            terms.append("$d%d_%d with lines lw %g lc rgb '%s'" % (k, i, width, rgb))
        gp.append("splot " + ", ".join(terms))
    gp.append("unset multiplot")
    subprocess.run(["gnuplot"], input="\n".join(gp) + "\n", text=True, check=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
