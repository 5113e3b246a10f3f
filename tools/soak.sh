#!/usr/bin/env bash
# make soak: the full capture set (config/sets/capture.ini) in lockstep for
# SOAK_S simulated seconds (default 7200, two hours), then a verdict per
# process against the soak's criteria:
#   - resident memory flat after the warm-up: VmRSS at the end minus VmRSS
#     at the first sample SOAK_WARMUP wall s after the start < 1 MiB
#     (sampled every SOAK_PERIOD s by tools/soak-rss.sh from the pids the
#     launcher writes to launch.log; the series is left in rss.csv);
#   - no rejected message: every reason of every process's last HEARTBEAT
#     in the run's log (all 11 REJECT_* reasons);
#   - no lockstep timeout: hil-clock ends with its summary line and no
#     ABORT, every process ends with status 0 and hil-launch with 0 (the
#     duration ran out). Tick resends are counted and printed, not judged.
# The run goes on past the controller's CAPTURED: hil-launch is given
# --duration without --until done, and the controller keeps tracking the
# target (mode CAPTURED) and publishing for the rest of the run.
#
#   tools/soak.sh BUILD_DIR [SET]
#   SOAK_S (simulated s, 7200)  SOAK_WARMUP (wall s, 60)  SOAK_PERIOD (wall s, 5)
#   SOAK_LCM_URL (default auto: a quiet port of its own)  HIL_CPUS (as make run: 0)
#
# Leaves runs/soak-<UTC time>-XXXX/ (hil-launch's run directory, plus
# soak-console.log, rss.csv and soak.txt, the table below). Exit 0 pass,
# 1 fail.
set -uo pipefail
build=${1:-build}
set_file=${2:-config/sets/capture.ini}
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
bin="$build/bin"
soak_s=${SOAK_S:-7200}
warmup=${SOAK_WARMUP:-60}
period=${SOAK_PERIOD:-5}
url=${SOAK_LCM_URL:-auto}
cpus=${HIL_CPUS-0}
pin=()
[ -n "$cpus" ] && command -v taskset >/dev/null && pin=(taskset -c "$cpus")

mkdir -p runs
run=$(mktemp -d "runs/soak-$(date -u +%Y%m%d-%H%M%S)-XXXX")
console="$run/soak-console.log"
echo "soak: $set_file, $soak_s simulated s in lockstep, warm-up $warmup wall s, run directory $run"
echo "soak: the capture set's log grows by about 0.7 MB per simulated s ($((soak_s * 7 / 10)) MB for this run)"
start=$(date +%s)
"${pin[@]}" "$bin/hil-launch" "$set_file" --lockstep --duration="$soak_s" --run-dir="$run" --lcm-url="$url" \
  --warmup="$warmup" >"$console" 2>&1 &
lpid=$!
tools/soak-rss.sh "$lpid" "$run" "$run/rss.csv" "$period" "$console" &
spid=$!
stop() {
  kill -INT "$lpid" 2>/dev/null
  wait "$lpid" 2>/dev/null
  wait "$spid" 2>/dev/null
  echo "soak: interrupted; the run in $run is truncated"
  exit 130
}
trap stop INT TERM
rc=0
wait "$lpid" || rc=$?
wait "$spid"
trap - INT TERM
wall=$(($(date +%s) - start))
grep -v '^hil-rig | rig_' "$console" | tail -n 3
echo "soak: hil-launch exit $rc after $wall s wall"

python3 - "$run" "$warmup" "$rc" <<'PY' | tee "$run/soak.txt"
import csv, os, re, struct, sys

run, warmup, launch_rc = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
LIMIT_KIB = 1024
REASONS = ["decode", "fingerprint", "nonfinite", "range", "size", "duplicate", "reorder", "stale", "future",
           "seq_jump", "overflow"]
bad = []

# RSS series per process.
series = {}
with open(os.path.join(run, "rss.csv")) as f:
    for r in csv.DictReader(f):
        series.setdefault(r["process"], []).append((float(r["wall_s"]), r["sim_s"], int(r["pid"]), int(r["rss_kib"])))

# Last HEARTBEAT of each process in the log (heartbeat_t on the wire after
# the 8-byte fingerprint: utime, seq, name, pid, state, msgs_in, msgs_out,
# rejects[11], detail), and when its first reject was seen.
hb, first_rej = {}, {}
STATES = ["starting", "running", "safe", "stopping", "error"]

def string_at(p, o):
    n, = struct.unpack_from(">i", p, o)
    return p[o + 4:o + 4 + n - 1].decode(errors="replace"), o + 4 + n

log = os.path.join(run, "run.lcmlog")
with open(log, "rb") as f:
    while True:
        head = f.read(28)
        if len(head) < 28:
            break
        sync, _num, ts, clen, dlen = struct.unpack(">IqqII", head)
        if sync != 0xEDA1DA01:
            bad.append("run.lcmlog: bad sync word at offset %d" % (f.tell() - 28))
            break
        ch = f.read(clen)
        if ch != b"HEARTBEAT":
            f.seek(dlen, 1)
            continue
        p = f.read(dlen)
        utime, _seq = struct.unpack_from(">qq", p, 8)
        name, o = string_at(p, 24)
        _pid, state = struct.unpack_from(">ib", p, o)
        o += 5 + 16
        rej = struct.unpack_from(">11q", p, o)
        hb[name] = (state, rej, ts)
        if any(rej) and name not in first_rej:
            first_rej[name] = ts * 1e-6

# The clock's summary line and any ABORT.
clock = {"summary": None, "abort": []}
for fn in ("logs/hil-clock.log",):
    path = os.path.join(run, fn)
    if not os.path.exists(path):
        continue
    for line in open(path, errors="replace"):
        m = re.search(r"hil-clock: (\d+) steps, sim ([0-9.]+) s, wall ([0-9.]+) s, real-time factor ([0-9.]+)"
                      r".*?(\d+) resends", line)
        if m:
            clock["summary"] = m.groups()
        if "ABORT" in line and "hil-clock" in line:
            clock["abort"].append(line.strip())

# How each process ended, from the manifest.
ended = {}
cur = None
for line in open(os.path.join(run, "manifest.ini"), errors="replace"):
    m = re.match(r"\[process (.*)\]", line)
    if m:
        cur = m.group(1)
    elif cur and line.startswith("status="):
        ended[cur] = line.strip()[7:]

print("soak: per process (RSS in KiB; warm: first sample %g wall s after the start)" % warmup)
print("%-15s %9s %9s %9s %8s %8s  %-9s %s" % ("process", "warm", "end", "max", "growth", "samples", "state",
                                            "rejects"))
names = [n for n in ended] + ["hil-launch"]
for name in names:
    s = series.get(name, [])
    t0 = s[0][0] if s else 0.0
    warm = [x for x in s if x[0] - t0 >= warmup]
    if len(warm) >= 2:
        w, e, mx = warm[0][3], warm[-1][3], max(x[3] for x in warm)
        g = e - w
        cols = (w, e, mx, g)
        if g >= LIMIT_KIB:
            bad.append("%s: RSS grew %d KiB after the warm-up (limit %d)" % (name, g, LIMIT_KIB))
    else:
        cols = ("-", "-", "-", "-")
        bad.append("%s: fewer than 2 RSS samples after the warm-up (run shorter than SOAK_WARMUP?)" % name)
    if name in hb:
        state, rej, _ = hb[name]
        st = STATES[state] if 0 <= state < len(STATES) else str(state)
        nrej = sum(rej)
        rtxt = str(nrej)
        if nrej:
            rtxt += " (" + ", ".join("%s %d" % (REASONS[i], n) for i, n in enumerate(rej) if n) + \
                    "; first by t=%.2f s)" % first_rej[name]
            bad.append("%s: %d rejected messages" % (name, nrej))
    else:
        st, rtxt = "-", "no heartbeat in the log"
        if name != "hil-launch":
            bad.append("%s: no HEARTBEAT in the log" % name)
    print("%-15s %9s %9s %9s %8s %8d  %-9s %s" % ((name,) + cols + (len(s), st, rtxt)))
    if name in ended and ended[name] != "exit status 0":
        bad.append("%s: ended with %s" % (name, ended[name]))

if clock["summary"]:
    steps, sim, wall, rtf, resends = clock["summary"]
    print("soak: hil-clock: %s steps, %s simulated s in %s wall s (RTF %s), %s tick resends, %d timeouts"
          % (steps, sim, wall, rtf, resends, len(clock["abort"])))
else:
    bad.append("hil-clock: no summary line (it did not end its run)")
for line in clock["abort"]:
    bad.append("lockstep timeout: " + line)
if launch_rc != 0:
    bad.append("hil-launch exit status %d (0: the duration ran out)" % launch_rc)
for b in bad:
    print("soak: " + b)
print("soak: FAILED" if bad else "soak: ok: RSS flat after the warm-up, no rejects, no lockstep timeouts")
sys.exit(1 if bad else 0)
PY
