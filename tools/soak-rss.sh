#!/usr/bin/env bash
# Resident memory of every process of a running hil-launch set, over time.
# The pids come from the run directory's launch.log ("NAME: started (pid
# N)", one line per start, restarts included); a pid counts only while its
# parent is the launcher, so a reused pid is never sampled. The launcher
# itself is sampled as "hil-launch". The simulated time of each sample is
# the launcher's last status line in CONSOLE (its stdout; "-" for none).
# Ends when the launcher has exited.
#
#   tools/soak-rss.sh LAUNCH_PID RUN_DIR OUT.csv [PERIOD_S] [CONSOLE]
#
# OUT.csv: wall_s,sim_s,process,pid,rss_kib (wall_s from the sampler's start).
set -uo pipefail
lpid=${1:?usage: soak-rss.sh LAUNCH_PID RUN_DIR OUT.csv [PERIOD_S] [CONSOLE]}
run=${2:?run directory}
out=${3:?output csv}
period=${4:-5}
console=${5:--}

rss_of() { # pid -> KiB, or nothing
  awk '/^VmRSS:/ { print $2; exit }' "/proc/$1/status" 2>/dev/null
}
ppid_of() {
  local stat
  stat=$(cat "/proc/$1/stat" 2>/dev/null) || return 1
  stat=${stat##*) } # after the command name, which may hold spaces
  set -- $stat
  echo "$2"
}

echo "wall_s,sim_s,process,pid,rss_kib" >"$out"
t0=$(date +%s.%N)
while kill -0 "$lpid" 2>/dev/null; do
  now=$(date +%s.%N)
  wall=$(awk -v a="$t0" -v b="$now" 'BEGIN { printf "%.1f", b - a }')
  sim=""
  if [ "$console" != "-" ] && [ -r "$console" ]; then
    sim=$(grep -o 'status: t [0-9.]* s' "$console" 2>/dev/null | tail -n 1 | awk '{ print $3 }')
  fi
  declare -A pid_of=()
  if [ -r "$run/launch.log" ]; then
    while read -r name pid; do pid_of[$name]=$pid; done < <(
      sed -n 's/^hil-launch: \([^ ]*\): started (pid \([0-9]*\)).*/\1 \2/p' "$run/launch.log")
  fi
  k=$(rss_of "$lpid")
  [ -n "$k" ] && echo "$wall,$sim,hil-launch,$lpid,$k" >>"$out"
  for name in "${!pid_of[@]}"; do
    pid=${pid_of[$name]}
    [ "$(ppid_of "$pid")" = "$lpid" ] || continue
    k=$(rss_of "$pid")
    [ -n "$k" ] && echo "$wall,$sim,$name,$pid,$k" >>"$out"
  done
  unset pid_of
  sleep "$period"
done
exit 0
