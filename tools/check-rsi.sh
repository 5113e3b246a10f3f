#!/usr/bin/env bash
# make check-rsi (issue 22 items 1-2): the real-time capture set with both
# robots behind KUKA RSI (config/sets/capture-rsi.ini: two hil-rsi-robot
# emulators, hil-rig --rsi) against the LCM rig in real time
# (config/sets/capture.ini --realtime), each on an LCM URL of its own
# (--lcm-url=auto, loopback, ttl=0), the RSI packets on 127.0.0.1.
# Passes when:
#   - both runs capture;
#   - the capture time, the joint-rate effort and the peak |dP| after 1 s
#     of the RSI run within 10 % of the LCM run's (the final |dP| is where
#     each run crossed the capture threshold: both under it);
#   - the RSI run's equivalence error (RIG_STATE track_err_m = |p_EG
#     actual - p_EG truth|, G's position in E; p99 after the first 1.5 s,
#     when the robots have settled from the operator's jog) is within the
#     LCM run's plus the relative motion of one RSI cycle: the largest rate
#     of that same p_EG in that run's PLANT_TRUTH (E and the target's G =
#     T p_TG of the run's scenario copy) after 1.5 s, times the cycle. The
#     robots' axes reach the rig two cycles after the command the emulated
#     servo shows at once (the answer at the robot's next packet, the axes
#     it moved to with the one after, read at the rig's next cycle); the
#     compensation predicts over those, so what is left is timing jitter:
#     a late answer or a late rig cycle holds the last correction for a
#     cycle (docs/RIG.md, "RSI");
#   - no RSI fault in hil-rig (no robot lost or stopped before the run's
#     end: the stop after hil-rig has ended is the robots' own, and
#     late_before_stop leaves it out), late answers under 1 % of the cycles
#     on both sides (a loaded host makes a few; the robots tolerate a run of
#     late_limit), no packet refused, none malformed.
# Prints the answer latency (p50, p99, max), both sides' late counts and the
# equivalence errors. About 70 s (two real-time captures of about 25 s and
# their start and stop); too slow for make check, like check-flood. A run on
# a heavily loaded machine may fail undisturbed: the pair is tried again up
# to CHECK_RSI_TRIES times (default 2); a try whose run stopped on late
# truth (late_truth_stop below) is inconclusive, and exit 2 when every try
# was. On a host others load, give the sets priority as a lab's RSI host
# does: `chrt --rr 10 make check-rsi` (every process of both sets real-time
# round-robin, the RSI threads FIFO rt_priority above them; docs/RIG.md,
# "RSI timing and equivalence").
#
#   tools/check-rsi.sh BUILD_DIR [OUT_DIR]   (default OUT_DIR: a fresh directory under /tmp, removed on success)
set -uo pipefail
build=${1:-build}
out=${2:-}
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here" || exit 1
keep=1
if [ -z "$out" ]; then
    out=$(mktemp -d /tmp/check-rsi.XXXXXX) || exit 1
    keep=0
fi
mkdir -p "$out" || exit 1
tries=${CHECK_RSI_TRIES:-2}

run() { # NAME SET [ARGS...]
    local name=$1 set=$2
    shift 2
    "$build/bin/hil-launch" "$set" "$@" --until=done --timeout=150 --lcm-url=auto --run-dir="$out/$name" \
        >"$out/$name.out" 2>&1
    local rc=$?
    "$build/bin/hil-report" "$out/$name" >"$out/$name.report" 2>&1 &&
        "$build/bin/hil-report" "$out/$name" --csv=RIG_STATE -o "$out/$name/rig" >/dev/null 2>&1 &&
        "$build/bin/hil-report" "$out/$name" --csv=PLANT_TRUTH -o "$out/$name/truth" >/dev/null 2>&1
    echo "check-rsi: $name: hil-launch exit $rc"
}

compare() { # LCM_DIR RSI_DIR RSI_OUT
    python3 - "$1" "$2" "$3" <<'PY'
import csv, json, math, re, sys
ld, rd, rout = sys.argv[1:4]
l, r = (json.load(open(d + "/report/summary.json")) for d in (ld, rd))
bad = []
for name, s in (("LCM", l), ("RSI", r)):
    if not s["captured"]:
        bad.append(f"{name} run did not capture ({s['run_end']})")
def err_p99(d):
    rows = list(csv.DictReader(open(d + "/rig/RIG_STATE.csv")))
    t0 = float(rows[0]["utime"])
    e = sorted(float(x["track_err_m"]) for x in rows if float(x["track_err_m"]) >= 0 and float(x["utime"]) - t0 > 1.5e6)
    return (e[int(0.99 * (len(e) - 1))], e[-1]) if e else (math.inf, math.inf)
def rot(q):  # (w, x, y, z) -> rows of R
    w, x, y, z = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
def p_TG(d):  # [target] p_TG of the run's copy of its scenario
    scn = re.search(r"^scenario=(.*)$", open(d + "/manifest.ini").read(), re.M).group(1)
    grp = None
    for line in open(d + "/config/scenario/" + scn.split("/")[-1]):
        line = line.split("#")[0].strip()
        if line.startswith("["):
            grp = line
        elif grp == "[target]" and line.split("=")[0].strip() == "p_TG":
            return [float(x) for x in line.split("=", 1)[1].split(";")]
    raise SystemExit(f"check-rsi: no [target] p_TG in {d}'s scenario")
def rsi_cycle(d):  # s, [rsi] cycle of the run's copy of config/rig/rsi.ini
    m = re.search(r"^cycle\s*=\s*([0-9.eE+-]+)", open(d + "/config/rig/rsi.ini").read(), re.M)
    return float(m.group(1))
def one_cycle(d, cyc):  # m: the largest rate of p_EG (in E) after 1.5 s, times the cycle
    t0 = float(next(csv.DictReader(open(d + "/rig/RIG_STATE.csv")))["utime"]) + 1.5e6
    g, prev, vmax = p_TG(d), None, 0.0
    for x in csv.DictReader(open(d + "/truth/PLANT_TRUTH.csv")):
        f = lambda k, n: [float(x[f"{k}_{i}"]) for i in range(n)]
        pe, RE, pt, RT = f("pe_I", 3), rot(f("q_IE", 4)), f("rt_I", 3), rot(f("q_IT", 4))
        d_I = [pt[i] + sum(RT[i][j] * g[j] for j in range(3)) - pe[i] for i in range(3)]
        p = ([sum(RE[j][i] * d_I[j] for j in range(3)) for i in range(3)], float(x["utime"]))
        if prev and p[1] > prev[1] and p[1] > t0:
            vmax = max(vmax, math.dist(p[0], prev[0]) / ((p[1] - prev[1]) * 1e-6))
        prev = p
    return vmax * cyc
if not bad:
    for k, rel, ab in (("capture_time_s", 0.10, 0.0), ("effort_theta_dot_rad", 0.10, 0.0), ("peak_dP_after_1s_m", 0.10, 0.0)):
        if abs(r[k] - l[k]) > max(rel * abs(l[k]), ab):
            bad.append(f"{k}: RSI {r[k]:.4g}, LCM {l[k]:.4g} (more than {rel * 100:.0f} %)")
    (lp, lm), (rp, rm), c1 = err_p99(ld), err_p99(rd), one_cycle(rd, rsi_cycle(rd))
    if rp > lp + c1:
        bad.append(f"equivalence error p99 {rp * 1e3:.3f} mm (RSI) beyond the LCM rig's {lp * 1e3:.3f} mm + one RSI "
                   f"cycle's relative motion {c1 * 1e3:.3f} mm")
    txt = open(rout).read()
    stats = {}
    for rb in ("a", "b"):
        try:
            stats[rb] = dict(x.strip().split("=", 1) for x in open(f"{rd}/rsi-robot-{rb}.stats"))
        except OSError:
            bad.append(f"no {rd}/rsi-robot-{rb}.stats")
    for rb, s in stats.items():
        if int(s["late_before_stop"]) > 0.01 * int(s["cycles"]) or int(s["bad"]):
            bad.append(f"robot {rb.upper()}: {s['late_before_stop']} late answers before the end of "
                       f"{s['cycles']}, {s['bad']} malformed")
    for line in re.findall(r"^hil-rig \| .*fault rsi: .*$", txt, re.M):
        bad.append(line)
    rig = re.findall(r"rig_rsi robot (\w) packets (\d+) answers (\d+) late (\d+) bad (\d+) foreign (\d+)", txt)
    if len(rig) != 2:
        bad.append("no rig_rsi lines in hil-rig's output")
    for rb, pk, an, la, bd, fo in rig:
        if int(la) > 0.01 * int(pk) or int(bd) or int(fo) or int(an) != int(pk):
            bad.append(f"hil-rig robot {rb}: {pk} packets, {an} answers, {la} late, {bd} malformed, {fo} refused")
    print(f"check-rsi: capture {l['capture_time_s']:.2f} s LCM, {r['capture_time_s']:.2f} s RSI; final |dP| "
          f"{l['final_dP_m'] * 1e3:.3f} / {r['final_dP_m'] * 1e3:.3f} mm; equivalence error p99 {lp * 1e3:.3f} / "
          f"{rp * 1e3:.3f} mm (max {lm * 1e3:.3f} / {rm * 1e3:.3f}), one RSI cycle {c1 * 1e3:.3f} mm")
    for rb, s in stats.items():
        print(f"check-rsi: robot {rb.upper()}: {s['cycles']} cycles, late {s['late_before_stop']} (before the end), "
              f"answer latency p50 {s['answer_p50_us']} us, p99 {s['answer_p99_us']} us, max {s['answer_max_us']} us")
for b in bad:
    print("check-rsi: " + b, file=sys.stderr)
sys.exit(1 if bad else 0)
PY
}

# A run that did not capture because the rig stopped on late truth is
# inconclusive: PLANT_TRUTH silent past the watchdog (input_stale) or the
# reference extrapolated from late samples beyond a joint's acceleration
# limit (accel) or off the prediction (jump) is the host not keeping real
# time (docs/OPERATIONS.md, check-distributed), the same for the LCM rig and
# the RSI rig. 0 (and why, on stderr) when NAME's run is such a run.
late_truth_stop() { # NAME
    grep -q '"captured": true' "$out/$1/report/summary.json" 2>/dev/null && return 1
    local faults
    faults=$(grep -E '^hil-rig \| .* fault [a-z_]+:' "$out/$1.out")
    [ -n "$faults" ] || return 1
    grep -qvE ' fault (input_stale|accel|jump):' <<<"$faults" && return 1
    echo "check-rsi: try $try: the $1 run stopped on late truth (the host did not keep real time; load average" \
        "$(cut -d" " -f1-3 /proc/loadavg)): $(head -1 <<<"$faults" | sed 's/^hil-rig | //')" >&2
    return 0
}

verdict=2
for try in $(seq 1 "$tries"); do
    if [ -d "$out/lcm" ]; then # the try before, kept for a look
        rm -rf "$out/try$((try - 1))" && mkdir -p "$out/try$((try - 1))" &&
            mv "$out"/lcm* "$out"/rsi* "$out/try$((try - 1))/" 2>/dev/null
    fi
    rm -rf "$out/lcm" "$out/rsi"
    run lcm config/sets/capture.ini --realtime
    late_truth_stop lcm && continue
    run rsi config/sets/capture-rsi.ini
    if grep -q '"captured": true' "$out/lcm/report/summary.json" 2>/dev/null && late_truth_stop rsi; then
        continue
    fi
    if compare "$out/lcm" "$out/rsi" "$out/rsi.out"; then
        verdict=0
        break
    fi
    verdict=1
    echo "check-rsi: try $try failed" >&2
done
case $verdict in
0)
    echo "check-rsi: ok"
    [ "$keep" = 1 ] || rm -rf "$out"
    exit 0
    ;;
2)
    echo "check-rsi: INCONCLUSIVE: every try stopped on late truth ($tries tries, CHECK_RSI_TRIES);" \
        "runs kept in $out" >&2
    exit 2
    ;;
*)
    echo "check-rsi: FAIL (above); runs kept in $out" >&2
    exit 1
    ;;
esac
