#!/usr/bin/env bash
# make check-slurm: hil-campaign's Slurm backend on a one-node Slurm cluster
# made here (docs/OPERATIONS.md, "Campaigns on a cluster"). As root, in a
# temporary directory: munged with a key of its own, slurmctld and slurmd
# from a generated slurm.conf (their own ports, state and spool, no
# systemd, no cgroups: proctrack/linuxproc, task/none), torn down at the
# end whatever happens. Then a 4-draw campaign of the capture set (the
# pre-run check, camera, estimator and controller; the set's duration cut
# to CHECK_SLURM_S simulated s, default 2, so that a run takes seconds):
#   1. local: hil-campaign --out L C.ini (2 at a time);
#   2. Slurm: hil-campaign --backend=slurm --shared-dir S --wait C.ini, one
#      array task per job, each on --lcm-url auto;
#   3. every run's log channel for channel identical to the local one's
#      (tools/channel-hashes.sh --compare: payloads, the header's run
#      identity masked) and S's campaign.txt and results.csv equal to L's;
#      tasks that ran at the same time (their manifests' start and end) on
#      URLs of their own;
#   4. hil-campaign --report-only S: the same tables again from the files;
#   5. a run made to fail (its status) and one made to vanish (its status and
#      run directory removed): hil-campaign --resume S --wait submits exactly
#      those two, and the tables equal L's again.
# Where Slurm cannot run here (not root, a package missing, a daemon that
# will not start, as slurmd may in a container) it says exactly why and
# exits 77, which `make check-slurm` reports as SKIP (CHECK_SLURM_REQUIRED=1:
# a failure instead).
#
#   tools/check-slurm.sh BUILD_DIR
#   CHECK_SLURM_PORT: slurmctld's port (slurmd's the next; default 16800 + 2 * (pid % 50))
#   CHECK_SLURM_KEEP=1: keep the temporary directory (its path is printed)
#   Wall time measured here (2 cores shared with 6 other agents, load 20-47): 64-220 s, the cluster up in 1-2 s
#   (docs/OPERATIONS.md, "Campaigns on a cluster").
set -uo pipefail
build=${1:-build}
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
t0=$(date +%s)

skip() {
  echo "check-slurm: SKIP: $*"
  exit 77
}
fail() {
  echo "check-slurm: FAILED: $*"
  exit 1
}

[ "$(id -u)" -eq 0 ] ||
  skip "the test cluster's daemons (munged, slurmctld, slurmd) run as root here; run as root, as CI does"
for p in munged munge unmunge slurmctld slurmd sbatch squeue sinfo; do
  command -v "$p" >/dev/null || skip "no $p on PATH (Debian packages slurm-wlm and munge, deps/debian.txt: make deps)"
done
[ -x "$build/bin/hil-campaign" ] || fail "no $build/bin/hil-campaign (make all)"
bin=$(cd "$build/bin" && pwd)

tmp=$(mktemp -d /tmp/hil-slurm-XXXXXX)
chmod 755 "$tmp"
daemons=()
cleanup() {
  for p in "${daemons[@]}"; do kill -TERM "$p" 2>/dev/null; done
  for _ in 1 2 3 4 5 6 7 8 9 10; do
    alive=0
    for p in "${daemons[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ $alive -eq 0 ] && break
    sleep 0.3
  done
  for p in "${daemons[@]}"; do kill -KILL "$p" 2>/dev/null; done
  wait 2>/dev/null
  if [ -n "${CHECK_SLURM_KEEP:-}" ]; then echo "check-slurm: kept $tmp"; else rm -rf "$tmp"; fi
}
trap cleanup EXIT
trap 'echo "check-slurm: interrupted"; exit 130' INT TERM

# ---- munge: a key and a socket of its own ----------------------------------------
mkdir -p "$tmp/munge" "$tmp/log" "$tmp/state" "$tmp/spool"
chmod 755 "$tmp/munge"
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$tmp/munge/munge.key"
sock="$tmp/munge/munge.sock"
munged -F --socket="$sock" --key-file="$tmp/munge/munge.key" --log-file="$tmp/log/munged.log" \
  --pid-file="$tmp/munge/munged.pid" --seed-file="$tmp/munge/seed" --num-threads=2 >"$tmp/log/munged.out" 2>&1 &
daemons+=($!)
for _ in $(seq 50); do [ -S "$sock" ] && break; sleep 0.1; done
munge -n -S "$sock" 2>/dev/null | unmunge -S "$sock" >/dev/null 2>&1 ||
  skip "munged would not start or encode: $(tail -qn 2 "$tmp/log/munged.log" "$tmp/log/munged.out" 2>/dev/null |
    tr '\n' ' ')"

# ---- slurm.conf, slurmctld, slurmd ----------------------------------------------
node=$(hostname -s)
cpus=$(nproc)
mem=$(awk '/MemTotal/ { print int($2 / 1024 / 2) }' /proc/meminfo)
port=${CHECK_SLURM_PORT:-$((16800 + 2 * ($$ % 50)))}
conf="$tmp/slurm.conf"
cat >"$conf" <<EOF
# A one-node cluster for tools/check-slurm.sh (generated; removed at its end)
ClusterName=hilcheck
SlurmctldHost=$node(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
AuthInfo=socket=$sock
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
ReturnToService=2
SchedulerType=sched/backfill
InactiveLimit=0
MinJobAge=300
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=hilcheck Nodes=$node Default=YES MaxTime=10 State=UP
EOF
export SLURM_CONF="$conf"
slurmctld -D -f "$conf" >"$tmp/log/slurmctld.out" 2>&1 &
daemons+=($!)
# niced as the local campaign is: the tasks inherit it (a test shares the machine)
nice -n 10 slurmd -D -f "$conf" >"$tmp/log/slurmd.out" 2>&1 &
daemons+=($!)
state=""
for _ in $(seq 60); do
  state=$(sinfo -h -N -o %T 2>/dev/null | head -n 1)
  [ "$state" = idle ] && break
  for p in "${daemons[@]}"; do
    kill -0 "$p" 2>/dev/null ||
      skip "a Slurm daemon exited at start: $(tail -qn 3 "$tmp"/log/slurm*.log "$tmp"/log/slurm*.out 2>/dev/null |
        grep -v '^$' | tail -n 4 | tr '\n' ' ')"
  done
  sleep 0.5
done
[ "$state" = idle ] ||
  skip "the node did not come up idle in 30 s (sinfo: '${state:-no answer}'):" \
    "$(tail -n 3 "$tmp/log/slurmd.log" 2>/dev/null | tr '\n' ' ')"
echo "check-slurm: one-node cluster up ($node, $cpus CPUs, ports $port-$((port + 1))) in $(($(date +%s) - t0)) s"

# ---- the campaign: 4 draws of the capture set, cut short ----------------------
sed "s/^duration *=.*/duration = ${CHECK_SLURM_S:-2}/" config/sets/capture.ini >"$tmp/capture-short.ini"
grep -q "^duration = ${CHECK_SLURM_S:-2}\$" "$tmp/capture-short.ini" ||
  fail "config/sets/capture.ini has no [set] duration to cut"
cat >"$tmp/c.ini" <<EOF
# tools/check-slurm.sh's campaign: 4 draws of the capture set cut short
[campaign]
scenario = config/scenario/paper.ini
set = $tmp/capture-short.ini
runs = 4
parallel = 2
seed = 21
times = 1; 2
[vary]
truth.m0 = uniform 560 740
truth.b0 = uniform 0.50 0.58; uniform -0.02 0.02; uniform 0.78 0.85
target.v = uniform -0.003 0.003; uniform -0.003 0.003; uniform -0.001 0.001
EOF
export HIL_BIN="$bin"
camp() { timeout 240 nice -n 10 "$bin/hil-campaign" "$@"; }

t1=$(date +%s)
camp --out "$tmp/local" "$tmp/c.ini" >"$tmp/log/local.out" 2>&1 ||
  { cat "$tmp/log/local.out"; fail "the local campaign failed"; }
t2=$(date +%s)
camp --backend=slurm --shared-dir "$tmp/slurm" --wait "$tmp/c.ini" >"$tmp/log/slurm.out" 2>&1 ||
  { cat "$tmp/log/slurm.out" "$tmp"/slurm/slurm/*.out 2>/dev/null; fail "the Slurm campaign failed"; }
t3=$(date +%s)
echo "check-slurm: local campaign $((t2 - t1)) s, Slurm array $((t3 - t2)) s"
grep -q "Slurm array [0-9]*: 4 task(s) 0-3, job offset 0" "$tmp/log/slurm.out" ||
  { cat "$tmp/log/slurm.out"; fail "the first submission was not one array of tasks 0-3"; }
ntask=$(ls "$tmp"/slurm/slurm/*.out 2>/dev/null | wc -l)
[ "$ntask" -eq 4 ] || fail "expected 4 task outputs in $tmp/slurm/slurm/, found $ntask"

# A run's URL and its start and end (ms since the epoch), from its manifest.
url_span() {
  local url st en
  url=$(sed -n 's/^lcm_url=//p' "$1" | head -n 1)
  st=$(date -d "$(sed -n 's/^start_time=//p' "$1" | head -n 1)" +%s%3N)
  en=$(date -d "$(sed -n 's/^end_time=//p' "$1" | head -n 1)" +%s%3N)
  echo "$url $st $en"
}

# Each run's log against the local one's, then the tables.
same_runs() {
  local k
  for k in 0000 0001 0002 0003; do
    [ -s "$tmp/slurm/run-$k/run.lcmlog" ] || fail "run-$k: no log from its Slurm task"
    tools/channel-hashes.sh --compare "$tmp/local/run-$k/run.lcmlog" "$tmp/slurm/run-$k/run.lcmlog" \
      >"$tmp/log/cmp-$k" 2>&1 ||
      { cat "$tmp/log/cmp-$k"; fail "run-$k: the Slurm task's log differs from the local run's"; }
    grep -q ' 0 common\| DIFFER' "$tmp/log/cmp-$k" &&
      { cat "$tmp/log/cmp-$k"; fail "run-$k: a channel differs or is empty"; }
    # every channel in full: both stop at the set's duration, not on a wall clock
    awk '$2 != $3 { bad = 1 } END { exit bad }' "$tmp/log/cmp-$k" ||
      { cat "$tmp/log/cmp-$k"; fail "run-$k: channel counts differ"; }
  done
}
same_tables() {
  local f
  for f in campaign.txt results.csv estimator_consistency.csv estimates.csv; do
    diff -u "$tmp/local/$f" "$tmp/slurm/$f" >"$tmp/log/diff-$f" ||
      { cat "$tmp/log/diff-$f"; fail "$1: $f differs from the local campaign's"; }
  done
}
same_runs
same_tables "the Slurm campaign"
# The URL rule: tasks that ran at the same time on the node had URLs of their own.
overlap=0
for a in 0 1 2 3; do
  for b in 0 1 2 3; do
    [ $a -lt $b ] || continue
    read -r ua sa ea < <(url_span "$tmp/slurm/run-000$a/manifest.ini")
    read -r ub sb eb < <(url_span "$tmp/slurm/run-000$b/manifest.ini")
    if [ "$sa" -lt "$eb" ] && [ "$sb" -lt "$ea" ]; then
      overlap=$((overlap + 1))
      [ "$ua" != "$ub" ] || fail "run-000$a and run-000$b ran at the same time on one URL, $ua"
    fi
  done
done
nch=$(wc -l <"$tmp/log/cmp-0000")
echo "check-slurm: 4 runs identical to the local ones ($nch channels each), campaign.txt and results.csv equal;" \
  "$overlap pair(s) of tasks ran at once, each on a URL of its own"

camp --report-only "$tmp/slurm" >"$tmp/log/report.out" 2>&1 ||
  { cat "$tmp/log/report.out"; fail "--report-only failed"; }
same_tables "--report-only"

# A failed job and a vanished one: --resume submits those two only.
sed -i 's/^complete=1/complete=0/' "$tmp/slurm/run-0001.status.ini"
rm -rf "$tmp/slurm/run-0002" "$tmp/slurm/run-0002.status.ini" "$tmp/slurm/run-0002.json"
camp --resume "$tmp/slurm" --wait >"$tmp/log/resume.out" 2>&1 ||
  { cat "$tmp/log/resume.out"; fail "--resume failed"; }
grep -q "Slurm array [0-9]*: 2 task(s) 1-2, job offset 0" "$tmp/log/resume.out" ||
  { cat "$tmp/log/resume.out"; fail "--resume did not submit exactly jobs 1 and 2"; }
ls -d "$tmp"/slurm/run-0001.attempt-* >/dev/null 2>&1 ||
  fail "the failed job's earlier run directory was not kept aside"
same_runs
same_tables "after --resume"
echo "check-slurm: --report-only equal; --resume submitted jobs 1-2 only, tables equal again"
echo "check-slurm: PASSED in $(($(date +%s) - t0)) s"
