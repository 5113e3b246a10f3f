#!/usr/bin/env bash
# make results: regenerate docs/RESULTS.md and its figures, and the generated
# sections of docs/ESTIMATOR.md, from real runs.
#
#   tools/results.sh BUILD_DIR [PART...]     PART: results, estimator, families (default all three)
#
# results (docs/RESULTS.md, figures in docs/img/results/):
# 1. The capture run of the paper scenario (lockstep), its headline table and
#    Figures 7 and 8 (copied to docs/img/results/).
# 2. The plant's integration error: the plant-side checkout at the default
#    1 ms ODE step against the same run at a step eight times smaller
#    (hil-truthdiff on the two logs).
# 3. A Monte Carlo campaign (hil-campaign config/campaign/paper.ini with
#    RESULTS_RUNS runs, default 20) and its histograms.
# estimator (docs/ESTIMATOR.md, between its <!-- NAME begin --> and
# <!-- NAME end --> comments):
# 4. The estimator consistency campaigns: config/campaign/ident_span.ini
#    (the identification manoeuvre with the test camera over the span of
#    issue 17) and config/campaign/ident_rig.ini (its first draws on the full
#    rig; RESULTS_RIG=0 skips it, RESULTS_SPAN=0 ident_span), each table with
#    its command and wall time.
# families (docs/RESULTS.md, between <!-- family_NAME begin --> and
# <!-- family_NAME end --> inside its "Scenario families" section):
# 5. The scenario families of issue 18, config/campaign/family_NAME.ini for
#    each NAME of RESULTS_FAMILIES (default: blackout offnominal carriers
#    drift fast drift_ident): the arms' table of each campaign with its command and wall
#    time, and its box plots of the capture cost and the time to capture
#    (docs/img/results/family_NAME_*.png). A campaign goes to
#    runs/families/family_NAME/ (its wall time, exit, date and commit in
#    runs/families/family_NAME.wall); RESULTS_REUSE=1 remakes the sections
#    from the campaigns already there instead of running them again.
# QUICK=1: a small smoke run of the same steps (4 campaign runs, 8 draws of
# ident_span, no ident_rig, 2 draws per family) whose pages go to
# runs/results-quick/ instead of docs/ (the committed pages stay as they are).
# The runs themselves stay in runs/ (not committed).
set -euo pipefail
build=${1:-build}
shift || true
parts=${*:-results estimator families}
bin="$build/bin"
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
quick=${QUICK:-0}
[ "$quick" = 0 ] || quick=1
if [ "$quick" = 1 ]; then
  runs=${RESULTS_RUNS:-4}
  ident_runs=(--runs=8)
  family_runs=(--runs=2)
  rig=${RESULTS_RIG:-0}
  docs=runs/results-quick
  famdir=runs/results-quick/families
  mkdir -p "$docs"
  cp docs/ESTIMATOR.md "$docs/ESTIMATOR.md"
  cp docs/RESULTS.md "$docs/RESULTS.md"
else
  runs=${RESULTS_RUNS:-20}
  ident_runs=()
  family_runs=()
  famdir=runs/families
  rig=${RESULTS_RIG:-1}
  docs=docs
fi
img=$docs/img/results
mkdir -p "$img" runs

say() { echo "results: $*" >&2; }
want() { case " $parts " in *" $1 "*) return 0 ;; *) return 1 ;; esac; }
for p in $parts; do
  case $p in results | estimator | families) ;; *) say "unknown part '$p' (results, estimator, families)"; exit 2 ;; esac
done

if want results; then
# ---- 1. capture run --------------------------------------------------------
say "capture run of config/scenario/paper.ini (lockstep)"
cap=$(mktemp -d "runs/$(date -u +%Y%m%d-%H%M%S)-results-XXXX")
crc=0
"$bin/hil-launch" config/sets/capture.ini --lockstep --until=done --run-dir="$cap" --lcm-url=auto >"$cap.out" 2>&1 || crc=$?
"$bin/hil-report" "$cap" --brief >"$cap/brief.txt" 2>&1 || true
cp "$cap/report/fig7_closed_loop.png" "$img/fig7_closed_loop.png"
cp "$cap/report/fig8_estimation.png" "$img/fig8_estimation.png"
cp "$cap/report/camera_error.png" "$img/camera_error.png"
cp "$cap/report/rig_equivalence.png" "$img/rig_equivalence.png"

# ---- 1b. identification manoeuvre (test camera) --------------------------------
say "identification manoeuvre with the test camera (config/sets/ident-fakecam.ini)"
idn=$(mktemp -d "runs/$(date -u +%Y%m%d-%H%M%S)-ident-XXXX")
irc=0
"$bin/hil-launch" config/sets/ident-fakecam.ini --lockstep --until=done --run-dir="$idn" --lcm-url=auto >"$idn.out" 2>&1 || irc=$?
"$bin/hil-report" "$idn" --brief >"$idn/brief.txt" 2>&1 || true
cp "$idn/report/fig8_estimation.png" "$img/fig8_estimation_ident.png"
cp "$idn/report/fig7_closed_loop.png" "$img/fig7_closed_loop_ident.png"
# and with the full rig, where the rig's supervisor stops it today
idr=$(mktemp -d "runs/$(date -u +%Y%m%d-%H%M%S)-identrig-XXXX")
rrc=0
"$bin/hil-launch" config/sets/capture-ident.ini --lockstep --until=done --run-dir="$idr" --lcm-url=auto >"$idr.out" 2>&1 || rrc=$?
"$bin/hil-report" "$idr" --brief >"$idr/brief.txt" 2>&1 || true

# ---- 2. integration error -----------------------------------------------------
say "plant-side checkout at dt = 1 ms and 0.125 ms"
fine_scn=$(mktemp --suffix=.ini)
sed -e 's/^dt[[:space:]]*=.*/dt = 0.000125/' config/scenario/paper.ini >"$fine_scn"
coarse=$(mktemp -d "runs/$(date -u +%Y%m%d-%H%M%S)-dt1ms-XXXX")
fine=$(mktemp -d "runs/$(date -u +%Y%m%d-%H%M%S)-dt125us-XXXX")
"$bin/hil-launch" config/sets/plant-side.ini --lockstep --run-dir="$coarse" --lcm-url=auto >"$coarse.out" 2>&1
"$bin/hil-launch" config/sets/plant-side.ini --lockstep --run-dir="$fine" --lcm-url=auto --scenario="$fine_scn" \
  >"$fine.out" 2>&1
"$bin/hil-truthdiff" "$coarse/run.lcmlog" "$fine/run.lcmlog" >"$fine/truthdiff.txt"
rm -f "$fine_scn"

# ---- 3. campaign -------------------------------------------------------------
say "campaign of $runs runs (config/campaign/paper.ini)"
camp=$(mktemp -d "runs/$(date -u +%Y%m%d-%H%M%S)-campaign-XXXX")
"$bin/hil-campaign" config/campaign/paper.ini --runs="$runs" --out="$camp" >"$camp.out" 2>&1 || true
for h in hist_final_dP hist_m0_err hist_capture_time; do
  [ -f "$camp/$h.png" ] && cp "$camp/$h.png" "$img/$h.png"
done

# ---- the page ------------------------------------------------------------------
# The arms' section (docs/OPERATIONS.md "Arms", issue 18) is kept as it is
# between its markers: this script does not run that experiment yet.
arms_block=$(sed -n '/^<!-- arms begin/,/^<!-- arms end -->/p' docs/RESULTS.md 2>/dev/null || true)
# and so is the scenario families' section, whose family sections part 5 (families) writes
families_block=$(sed -n '/^<!-- families begin/,/^<!-- families end -->/p' docs/RESULTS.md 2>/dev/null || true)
{
  echo "# Results"
  echo
  echo "Regenerated by \`make results\` ($(date -u +%Y-%m-%d), commit $(git rev-parse --short HEAD 2>/dev/null || echo '?'),"
  echo "on $(nproc) cores). Every number below comes from the runs named here; nothing is typed in by hand."
  echo
  echo "## The capture run of the paper scenario"
  echo
  echo "\`make run\` (lockstep, \`config/scenario/paper.ini\`; hil-launch exit $crc). Run directory \`$cap\`:"
  echo
  echo '```'
  cat "$cap/brief.txt"
  echo '```'
  echo
  echo "![Figure 7 of the run: position and angle errors of G relative to E over time](img/results/fig7_closed_loop.png)"
  echo
  echo "![Figure 8 of the run: estimation errors of m0 and b0 per estimator method](img/results/fig8_estimation.png)"
  echo
  echo "The camera against what it looked at (the rig's actual camera and mockup poses) and against space truth,"
  echo "and the rig's kinematic-equivalence error:"
  echo
  echo "![Camera error](img/results/camera_error.png)"
  echo
  echo "![Rig equivalence error](img/results/rig_equivalence.png)"
  echo
  echo "## The identification manoeuvre"
  echo
  echo "\`config/controller_ident.ini\` ([manoeuvre] enabled: 120 s of end-effector excursions about the target,"
  echo "camera kept on the bundle, before the approach). With the test camera \`hil-fakecam\` (CAMERA_POSE from"
  echo "truth, 1 mm / 1 deg noise), \`config/sets/ident-fakecam.ini\` (hil-launch exit $irc), run \`$idn\`:"
  echo
  echo '```'
  cat "$idn/brief.txt"
  echo '```'
  echo
  echo "![Figure 8 with the manoeuvre](img/results/fig8_estimation_ident.png)"
  echo
  echo "With the full rig and the rendered camera, \`config/sets/capture-ident.ini\` (hil-launch exit $rrc), run"
  if [ "$rrc" -eq 0 ]; then
    echo "\`$idr\` (the manoeuvre shaped for the rig, docs/CONTROLLER.md; the rig's placement, docs/RIG.md):"
  else
    echo "\`$idr\`: the run did not capture (hil-launch's exit codes: docs/OPERATIONS.md); its summary:"
  fi
  echo
  echo '```'
  cat "$idr/brief.txt"
  echo '```'
  echo
  echo "## The plant's integration error"
  echo
  echo "The plant-side checkout (\`config/sets/plant-side.ini\`) at the default ODE step of 1 ms against the same"
  echo "run at 0.125 ms (\`hil-truthdiff\` on the two logs; ODE's \`dWorldStep\` is first order):"
  echo
  echo '```'
  cat "$fine/truthdiff.txt"
  echo '```'
  echo
  echo "## A Monte Carlo campaign"
  echo
  echo "\`hil-campaign config/campaign/paper.ini --runs=$runs\`: true carrier mass and centroid and the target's"
  echo "drift drawn from the ranges of that file; each run a lockstep capture run. Directory \`$camp\`:"
  echo
  echo '```'
  sed -n '/^campaign: config/,$p' "$camp.out" | head -n 20
  echo '```'
  echo
  for h in hist_final_dP hist_m0_err hist_capture_time; do
    [ -f "$img/$h.png" ] && echo "![${h#hist_}](img/results/$h.png)" && echo
  done
  if [ -n "$arms_block" ]; then
    echo "$arms_block"
    echo
  fi
  if [ -n "$families_block" ]; then
    echo "$families_block"
    echo
  fi
} >"$docs/RESULTS.md"
say "wrote $docs/RESULTS.md and $img/"
fi

# ---- 4. estimator consistency campaigns -> docs/ESTIMATOR.md ----------------
# splice FILE NAME CONTENT: replace what lies between FILE's "<!-- NAME begin"
# and "<!-- NAME end -->" lines with CONTENT's lines (markers appended at the
# end when FILE has none yet).
splice() {
  local file=$1 name=$2 content=$3
  if ! grep -q "^<!-- $name begin" "$file"; then
    printf '\n<!-- %s begin -->\n<!-- %s end -->\n' "$name" "$name" >>"$file"
  fi
  awk -v name="$name" -v content="$content" '
    $0 ~ "^<!-- " name " begin" { print; while ((getline line < content) > 0) print line; skip = 1; next }
    $0 ~ "^<!-- " name " end -->" { skip = 0 }
    !skip { print }' "$file" >"$file.tmp"
  mv "$file.tmp" "$file"
}

# consistency NAME RUN_ARGS...: run config/campaign/NAME.ini, write its
# generated section of ESTIMATOR.md.
consistency() {
  local name=$1
  shift
  local camp
  camp=$(mktemp -d "runs/$(date -u +%Y%m%d-%H%M%S)-$name-XXXX")
  local cmd="hil-campaign config/campaign/$name.ini${*:+ $*}"
  say "$cmd (into $camp)"
  local t0 t1 crc=0
  t0=$(date +%s)
  "$bin/hil-campaign" "config/campaign/$name.ini" "$@" --out="$camp" >"$camp.out" 2>&1 || crc=$?
  t1=$(date +%s)
  local sec=$camp.section
  {
    echo "<!-- generated by tools/results.sh (make results): edits between these markers are overwritten -->"
    echo
    echo "\`$cmd\` ($(date -u +%Y-%m-%d), commit $(git rev-parse --short HEAD 2>/dev/null || echo '?'), $(nproc) cores"
    echo "shared with other work, two runs at a time): wall time $((t1 - t0)) s, hil-campaign exit $crc."
    echo "Directory \`$camp\` (per run: \`estimates.csv\`; the table: \`estimator_consistency.csv\`):"
    echo
    echo '```'
    sed -n '/^  runs with a summary/p; /^  pre-run check/p' "$camp/campaign.txt"
    echo '```'
    echo
    cat "$camp/estimator_consistency.md"
    echo
    local refused
    refused=$(grep -c '^  run [0-9]*: not capturable' "$camp/campaign.txt" || true)
    if [ "$refused" -gt 0 ]; then
      echo "<details><summary>the $refused draws the pre-run check refused (not launched, not in the table)</summary>"
      echo
      echo '```'
      grep '^  run [0-9]*: not' "$camp/campaign.txt" | sed 's/^  //'
      echo '```'
      echo
      echo "</details>"
      echo
    fi
  } >"$sec"
  splice "$docs/ESTIMATOR.md" "$name" "$sec"
  say "wrote the $name section of $docs/ESTIMATOR.md (wall $((t1 - t0)) s)"
}

if want estimator; then
  if [ "${RESULTS_SPAN:-1}" = 1 ]; then
    consistency ident_span "${ident_runs[@]}"
  fi
  if [ "$rig" = 1 ]; then
    consistency ident_rig
  fi
fi

# ---- 5. scenario families -> docs/RESULTS.md ---------------------------------
# family NAME: run config/campaign/family_NAME.ini into $famdir/family_NAME
# (or, with RESULTS_REUSE=1, take the campaign already there), write its
# section of RESULTS.md and copy its box plots.
family() {
  local name=family_$1
  local file=config/campaign/$name.ini camp=$famdir/$name
  local cmd="hil-campaign $file${family_runs[*]:+ ${family_runs[*]}}"
  mkdir -p "$famdir"
  if [ "${RESULTS_REUSE:-0}" = 1 ] && [ -f "$camp/campaign.txt" ] && [ -f "$camp.wall" ]; then
    say "$cmd: reusing $camp"
  else
    say "$cmd (into $camp)"
    rm -rf "$camp"
    local t0 crc=0
    t0=$(date +%s)
    "$bin/hil-campaign" "$file" "${family_runs[@]}" --out="$camp" >"$camp.out" 2>&1 || crc=$?
    local rev
    rev=$(git rev-parse --short HEAD 2>/dev/null || echo '?')
    echo "$(($(date +%s) - t0)) $crc $(date -u +%Y-%m-%d) $rev" >"$camp.wall"
  fi
  local wall crc day commit
  read -r wall crc day commit <"$camp.wall"
  local pic
  for pic in box_capture_cost_dP_mm_s box_time_to_capture_s box_final_dP_mm; do
    [ -f "$camp/$pic.png" ] && cp "$camp/$pic.png" "$img/${name}_$pic.png"
  done
  local sec=$camp.section
  {
    echo "<!-- generated by tools/results.sh (make results): edits between these markers are overwritten -->"
    echo
    echo "\`$cmd\` ($day, commit $commit, $(nproc) cores shared with other work, two runs at a"
    echo "time):"
    echo "wall time $wall s, hil-campaign exit $crc. Directory \`$camp\`; the family's physical reason and"
    echo "its draws:"
    echo
    echo '```'
    sed -n '/^# Family/,/^$/p' "$file" | sed 's/^# \{0,1\}//'
    echo '```'
    echo
    echo "The arms' table (\`$camp/campaign.txt\`; per-draw values in \`arms.csv\`):"
    echo
    echo '```'
    awk '/^arm [^ ]*:$/ { arm = $2 } /^  pre-run check/ { sub(/^  /, ""); print arm " " $0 }' \
      "$camp/campaign.txt"
    sed -n '/^arms (/,/^verdict/p' "$camp/campaign.txt"
    echo '```'
    echo
    for pic in box_capture_cost_dP_mm_s box_time_to_capture_s box_final_dP_mm; do
      [ -f "$img/${name}_$pic.png" ] || continue
      echo "![$1: ${pic#box_} per arm](img/results/${name}_$pic.png)"
      echo
    done
  } >"$sec"
  if ! grep -q '^<!-- families begin' "$docs/RESULTS.md"; then
    printf '\n<!-- families begin: the scenario families of issue 18 (tools/results.sh part families) -->\n%s\n%s\n' \
      '## Scenario families' '<!-- families end -->' >>"$docs/RESULTS.md"
  fi
  if ! grep -q "^<!-- $name begin" "$docs/RESULTS.md"; then
    # a new family's markers go at the end of the families' section
    awk -v name="$name" '
      /^<!-- families end -->/ { print "<!-- " name " begin -->"; print "<!-- " name " end -->" }
      { print }' "$docs/RESULTS.md" >"$docs/RESULTS.md.tmp"
    mv "$docs/RESULTS.md.tmp" "$docs/RESULTS.md"
  fi
  splice "$docs/RESULTS.md" "$name" "$sec"
  say "wrote the $name section of $docs/RESULTS.md (wall $wall s)"
}

if want families; then
  for f in ${RESULTS_FAMILIES:-blackout offnominal carriers drift fast drift_ident}; do
    family "$f"
  done
fi
