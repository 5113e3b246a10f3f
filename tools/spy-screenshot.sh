#!/usr/bin/env bash
# Prove that lcm-spy starts and decodes the project's channels: run it under
# Xvfb (a virtual X server: no display needed) on URL, wait, save a
# screenshot of the screen. Something must be publishing on URL meanwhile.
#   tools/spy-screenshot.sh URL OUT.png [SECONDS]
# Exit 0 with OUT.png written; 1 when Xvfb, java or the spy fails.
set -euo pipefail
url=$1; out=$2; wait_s=${3:-8}
here=$(cd "$(dirname "$0")/.." && pwd)
classes=$(mktemp -d)
disp=":$((90 + RANDOM % 100))"
cleanup() {
  [ -n "${spy_pid:-}" ] && kill "$spy_pid" 2>/dev/null || true
  [ -n "${x_pid:-}" ] && kill "$x_pid" 2>/dev/null || true
  wait 2>/dev/null || true
  rm -rf "$classes"
}
trap cleanup EXIT INT TERM
command -v Xvfb >/dev/null || { echo "spy-screenshot: Xvfb missing (Debian xvfb)" >&2; exit 1; }
javac -nowarn -d "$classes" "$here/tools/Screenshot.java"
Xvfb "$disp" -screen 0 800x600x24 -nolisten tcp >/dev/null 2>&1 &
x_pid=$!
sleep 1
kill -0 "$x_pid" 2>/dev/null || { echo "spy-screenshot: Xvfb did not start on $disp" >&2; exit 1; }
DISPLAY=$disp "$here/tools/spy.sh" --lcm-url="$url" >"$classes/spy.log" 2>&1 &
spy_pid=$!
sleep "$wait_s"
kill -0 "$spy_pid" 2>/dev/null || { echo "spy-screenshot: lcm-spy exited:" >&2; cat "$classes/spy.log" >&2; exit 1; }
DISPLAY=$disp java -cp "$classes" Screenshot "$out"
echo "spy-screenshot: $out"
