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
#   SOAK_LCM_URL (default auto: a quiet port of its own)  HIL_CPUS (as make run: unpinned)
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
cpus=${HIL_CPUS-}
pin=()
[ -n "$cpus" ] && command -v taskset >/dev/null && pin=(taskset -c "$cpus")

mkdir -p runs
run=$(mktemp -d "runs/soak-$(date -u +%Y%m%d-%H%M%S)-XXXX")
console="$run/soak-console.log"
echo "soak: $set_file, $soak_s simulated s in lockstep, warm-up $warmup wall s, run directory $run"
echo "soak: the capture set's log grows by about 0.27 MB per simulated s ($((soak_s * 27 / 100)) MB for this run)"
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

python3 - "$run" "$warmup" "$rc" "$build/gen/python" <<'PY' | tee "$run/soak.txt"
import csv, os, re, struct, sys

run, warmup, launch_rc = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
sys.path.insert(0, sys.argv[4])
from hil.heartbeat_t import heartbeat_t
from hil.controller_status_t import controller_status_t as cs

LIMIT_KIB = 1024
REASONS = ["decode", "fingerprint", "nonfinite", "range", "size", "duplicate", "reorder", "stale", "future",
           "seq_jump", "overflow", "foreign_run", "second_publisher",
           "tag_id", "jump", "rate", "queue", "bad_mac", "cov_floor"]
STATES = ["starting", "running", "safe", "stopping", "error"]
MODES = ["wait", "approach", "captured", "safe", "abort"]
bad = []

# RSS series per process: (wall s, sim s, pid, KiB).
series = {}
with open(os.path.join(run, "rss.csv")) as f:
    for r in csv.DictReader(f):
        sim = float(r["sim_s"]) if r["sim_s"] else None  # before the launcher's first status line
        series.setdefault(r["process"], []).append((float(r["wall_s"]), sim, int(r["pid"]), int(r["rss_kib"])))
# The simulated time at the end of the warm-up: the last one the launcher's
# status lines (every 5 wall s) gave before it, so that "after" errs long.
known = [x[1] for x in series.get("hil-launch", []) if x[0] <= warmup and x[1] is not None]
warm_sim = known[-1] if known else None

# From the log: each process's last HEARTBEAT, its reject counts at the end
# of the warm-up and when its first reject was seen; the controller's modes.
hb, at_warm, first_rej = {}, {}, {}
ctl = {"n": 0, "captured_at": None, "after": 0, "last": None, "modes": set(), "ended_at": None}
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
        if ch == b"HEARTBEAT":
            m = heartbeat_t.decode(f.read(dlen))
            hb[m.name] = m
            if warm_sim is not None and ts * 1e-6 <= warm_sim:
                at_warm[m.name] = sum(m.rejects)
            if any(m.rejects) and m.name not in first_rej:
                first_rej[m.name] = ts * 1e-6
        elif ch == b"CONTROLLER_STATUS":
            m = cs.decode(f.read(dlen))
            ctl["n"] += 1
            ctl["modes"].add(MODES[m.mode] if 0 <= m.mode < len(MODES) else str(m.mode))
            if m.mode == cs.MODE_CAPTURED and ctl["captured_at"] is None:
                ctl["captured_at"] = m.utime * 1e-6
            if ctl["captured_at"] is not None:
                ctl["after"] += 1
            if m.mode in (cs.MODE_SAFE, cs.MODE_ABORT) and ctl["ended_at"] is None:
                ctl["ended_at"] = (m.utime * 1e-6, MODES[m.mode], m.reason)
            ctl["last"] = m
        else:
            f.seek(dlen, 1)

# The clock's summary line and any ABORT of its own.
clock = {"summary": None, "abort": []}
path = os.path.join(run, "logs/hil-clock.log")
if os.path.exists(path):
    for line in open(path, errors="replace"):
        m = re.search(r"hil-clock: (\d+) steps, sim ([0-9.]+) s, wall ([0-9.]+) s, real-time factor ([0-9.]+)"
                      r".*?(\d+) resends", line)
        if m:
            clock["summary"] = m.groups()
        if "ABORT" in line:
            clock["abort"].append(line.strip())

# How each process ended, from the manifest.
ended, cur, detail = {}, None, ""
for line in open(os.path.join(run, "manifest.ini"), errors="replace"):
    m = re.match(r"\[process (.*)\]", line)
    if m:
        cur = m.group(1)
    elif cur and line.startswith("status="):
        ended[cur] = line.strip()[7:]
    elif not cur and line.startswith("exit_detail="):
        detail = line.strip()[12:]

print("soak: per process: RSS in KiB at the first sample %g wall s after its start (warm), at the last (end);"
      " rejects in all, and after the warm-up (t > %s s)" % (warmup, "%.0f" % warm_sim if warm_sim is not None else "?"))
print("%-15s %9s %9s %9s %8s %7s  %-8s %7s %6s  %s" % ("process", "warm", "end", "max", "growth", "samples", "state",
                                                    "rejects", "after", "reasons"))
for name in list(ended) + ["hil-launch"]:
    s = series.get(name, [])
    t0 = s[0][0] if s else 0.0
    warm = [x for x in s if x[0] - t0 >= warmup]
    if len(warm) >= 2:
        w, e, mx = warm[0][3], warm[-1][3], max(x[3] for x in warm)
        cols = (w, e, mx, e - w)
        if e - w >= LIMIT_KIB:
            bad.append("%s: RSS grew %d KiB after the warm-up (limit %d)" % (name, e - w, LIMIT_KIB))
    else:
        cols = ("-", "-", "-", "-")
        bad.append("%s: fewer than 2 RSS samples after the warm-up (run shorter than SOAK_WARMUP?)" % name)
    if name in hb:
        m = hb[name]
        st = STATES[m.state] if 0 <= m.state < len(STATES) else str(m.state)
        nrej = sum(m.rejects)
        after = nrej - at_warm.get(name, 0) if warm_sim is not None else "-"
        why = ", ".join("%s %d" % (REASONS[i] if i < len(REASONS) else str(i), n) for i, n in enumerate(m.rejects) if n)
        if nrej:
            why += "; first by t=%.2f s" % first_rej[name]
            bad.append("%s: %d rejected messages" % (name, nrej))
    else:
        st, nrej, after, why = "-", "-", "-", "no HEARTBEAT in the log"
        bad.append("%s: no HEARTBEAT in the log" % name)
    print("%-15s %9s %9s %9s %8s %7d  %-8s %7s %6s  %s" % ((name,) + cols + (len(s), st, nrej, after, why)))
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
last = ctl["last"]
if last is not None:
    tracking = last.mode in (cs.MODE_APPROACH, cs.MODE_CAPTURED)
    print("soak: hil-controller: %d cycles, modes %s; %s; at the end t=%.1f s %s%s"
          % (ctl["n"], ", ".join(sorted(ctl["modes"])),
             "CAPTURED at t=%.2f s, %d cycles after it" % (ctl["captured_at"], ctl["after"])
             if ctl["captured_at"] is not None else "not CAPTURED",
             last.utime * 1e-6, MODES[last.mode] if 0 <= last.mode < len(MODES) else last.mode,
             ", |dP| %.4f m" % sum(x * x for x in last.dP_I) ** 0.5 if tracking else ""))
    if ctl["ended_at"] is not None:
        print("soak: hil-controller: first SAFE or ABORT at t=%.2f s (%s, reason %d: controller_status_t.REASON_*);"
              " the set ran on with the joints held" % ctl["ended_at"])
if launch_rc != 0:
    bad.append("hil-launch exit status %d (0: the duration ran out): %s" % (launch_rc, detail))
for b in bad:
    print("soak: " + b)
print("soak: FAILED" if bad else "soak: ok: RSS flat after the warm-up, no rejects, no lockstep timeouts")
sys.exit(1 if bad else 0)
PY
