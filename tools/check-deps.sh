#!/usr/bin/env bash
# make check-deps: every program, library and runtime file that the build and
# the tests use must come from a Debian package that deps/debian.txt names, or
# that one of those pulls in (Pre-Depends/Depends, as installed here), or from
# Debian's essential/required set, or from the build itself (build/bin/hil-*).
# Then a package missing from the list is named here, with the line to add,
# instead of failing as a link error or a test deep in `make check`.
#
# What is checked is found by scans that a new call site matches, so that it
# is seen without editing this file:
#   - Makefile recipes and $(shell ...) calls: the command words, make
#     variables such as $(CC) expanded by make itself;
#   - every tracked shell script (tools/*.sh, .ci/run, ...): its command
#     words, `command -v X`, its #! interpreter, and the modules that python
#     heredocs import;
#   - C sources: tp_spawn*(..., "prog"), exec*("prog"), popen/system("prog"),
#     argv arrays {"prog", ...} given to a spawn or exec call, "/usr/bin/prog";
#   - process sets (config/**/*.ini, exec = prog), started by hil-launch;
#   - absolute files named in recipes, scripts and C (/usr/share/java/*.jar);
#   - pkg-config modules (PKGS_* and $(call pkg_*,...)): their .pc files;
#   - the build's link lines (make -n: one test, every executable, one fuzz
#     target and one benchmark; plain and SANITIZE=1), each given to its
#     compiler again with -###: the linker, the crt files, every -l library
#     and the sanitizer and libFuzzer runtimes it would link.
# What no scan sees is in EXTRA below, each with where it is used.
#
#   tools/check-deps.sh [--deps-file=FILE] [--quiet] [--selftest] [--why=PACKAGE]
#     --deps-file=FILE  check against FILE instead of deps/debian.txt
#     --quiet           print only problems and the summary line
#     --selftest        show that the check can fail: copies of the list each
#                       lacking one needed package must be refused, naming it
#     --why=PACKAGE     how PACKAGE comes in: the chain of Depends from the list
# Offline and quick: dpkg, dpkg-query, pkg-config, make -n, compilers' -###.
# Exit 0 all covered (the last line says so), 1 something is missing.
set -uo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
deps_file=deps/debian.txt
quiet=0
selftest=0
why=""
for a in "$@"; do
  case "$a" in
    --deps-file=*) deps_file=${a#--deps-file=} ;;
    -q | --quiet) quiet=1 ;;
    --selftest) selftest=1 ;;
    --why=*) why=${a#--why=} ;;
    -h | --help) awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "$0"; exit 0 ;;
    *) echo "check-deps: unknown option $a (see --help)" >&2; exit 2 ;;
  esac
done
[ -r "$deps_file" ] || { echo "check-deps: cannot read $deps_file" >&2; exit 2; }

tmp=$(mktemp -d /tmp/check-deps.XXXXXX)
trap 'rm -rf "$tmp"' EXIT

# What no scan finds, or what it finds but is not to be required:
# NAME KIND WHERE. KIND: cmd (required), optional (reported, never fails),
# skip (not part of the build or the tests: listed, not checked).
cat >"$tmp/extra" <<'EOF'
git          optional  launch/launch_rundir.c run_cmd("git rev-parse HEAD"): a run's manifest git_commit ("unknown" without git; results.sh and this script do without it too)
taskset      cmd       bench/bench_*.c argv built element by element (and tools/run-default.sh, tools/soak.sh with HIL_CPUS)
sh           cmd       make runs every recipe with /bin/sh
clang-format skip      Makefile `make format`: a developer's tool, not run by the build or the tests
EOF

# ---- the packages: the list, and what it pulls in -------------------------------
# closure_of FILE: listed (its packages), CLOSURE[pkg] (the dependency closure
# over what is installed: the listed packages and the essential/required
# ones, their Pre-Depends and Depends recursively; of an "a | b" the first
# alternative installed, of a virtual package its first installed provider,
# as apt chooses) and notinst (listed but not installed)
dpkg-query -W -f='${Package}\t${db:Status-Abbrev}\t${Essential}\t${Priority}\t${Provides}\t${Pre-Depends}, ${Depends}\n' \
  2>/dev/null >"$tmp/status"
declare -A CLOSURE=()
closure_of() {
  mapfile -t listed < <(sed -e 's/#.*//' -e 's/[[:space:]]//g' "$1" | grep -v '^$')
  printf '%s\n' "${listed[@]}" | awk -F'\t' -v out="$tmp/closure" -v notinst="$tmp/notinstalled" '
    function strip(s) { gsub(/\([^)]*\)/, "", s); gsub(/[ \t]/, "", s); sub(/:.*/, "", s); return s }
    NR == FNR { if ($1 != "") want[$1] = 1; next }
    $2 !~ /^ii/ { next }
    {
      inst[$1] = 1; deps[$1] = $6
      if ($3 == "yes" || $4 == "required") root[$1] = 1
      n = split($5, pr, ",")
      for (i = 1; i <= n; i++) { v = strip(pr[i]); if (v != "" && !(v in prov)) prov[v] = $1 }
    }
    function pick(alt,   a, n, i, x) {
      n = split(alt, a, "|")
      for (i = 1; i <= n; i++) { x = strip(a[i]); if (x in inst) return x; if (x in prov) return prov[x] }
      return ""
    }
    function add(p, from) { if (!(p in in_c)) { in_c[p] = from; q[++qn] = p } }
    END {
      printf "" > out; printf "" > notinst
      for (p in want) if (p in inst) add(p, "(in the list)"); else print p > notinst
      for (p in root) add(p, "(essential or required)")
      for (k = 1; k <= qn; k++) {
        n = split(deps[q[k]], g, ",")
        for (i = 1; i <= n; i++) { x = pick(g[i]); if (x != "") add(x, q[k]) }
      }
      for (p in in_c) print p "\t" in_c[p] > out
    }' - "$tmp/status"
  CLOSURE=()
  while IFS=$'\t' read -r p from; do CLOSURE[$p]=$from; done <"$tmp/closure"
  mapfile -t notinst <"$tmp/notinstalled"
}

if [ -n "$why" ]; then
  closure_of "$deps_file"
  [ -n "${CLOSURE[$why]:-}" ] || { echo "check-deps: $why is not pulled in by $deps_file (nor essential or required)"; exit 1; }
  chain=$why p=$why
  while [ "${CLOSURE[$p]:0:1}" != "(" ]; do p=${CLOSURE[$p]}; chain="$p -> $chain"; done
  echo "check-deps: $why: ${CLOSURE[$p]} ${chain}"
  exit 0
fi

# ---- scan: shell ---------------------------------------------------------------
# A small shell lexer: quotes, $(...), `...`, <(...), heredocs, case
# patterns, [[ ]], (( )), comments, assignments, redirections. It prints
#   cmd NAME FILE:LINE      a word in command position
#   uses NAME FILE:LINE     command -v NAME
#   func NAME FILE:LINE     a function the file defines
#   pyimport MOD FILE:LINE  an import of a heredoc fed to python
# With make=1 the input is a Makefile: only recipe lines (a leading tab) are
# read, $(VAR) in command position is printed as "makevar VAR", other make
# references are opaque words, $$ is the shell $ (twice over in a define).
SHELL_SCAN='
function emit(k, w) { printf "%s\t%s\t%s:%d\n", k, w, FILENAME, FNR }
function reset_word() { word = ""; lit = ""; inword = 0; dyn = 0; mvar = "" }
function push(c) {
  sp++; ctx[sp] = c; s_word[sp] = word; s_lit[sp] = lit; s_cmd[sp] = cmdpos; s_pd[sp] = pd; s_red[sp] = redir
  s_cw[sp] = casew; s_cp[sp] = casepat; s_ic[sp] = incase; s_fl[sp] = forl; s_db[sp] = dbl; s_uq[sp] = uq
  s_ca[sp] = cmdarg; s_fn[sp] = fn
  pd = 0; redir = 0; casew = 0; casepat = 0; incase = 0; forl = 0; dbl = 0; uq = 0; cmdarg = 0; fn = 0
  reset_word(); cmdpos = (c != "A")
}
function pop() {
  word = s_word[sp]; lit = s_lit[sp]; inword = 1; dyn = 1; cmdpos = s_cmd[sp]; pd = s_pd[sp]; redir = s_red[sp]
  casew = s_cw[sp]; casepat = s_cp[sp]; incase = s_ic[sp]; forl = s_fl[sp]; dbl = s_db[sp]; uq = s_uq[sp]
  cmdarg = s_ca[sp]; fn = s_fn[sp]; sp--
}
function endword(   w, dynw, litw, mv) {
  if (!inword) { mvar = ""; return }
  w = word; dynw = dyn; litw = lit; mv = mvar; reset_word()
  if (redir) { redir = 0; return }
  if (dbl) { if (w == "]]") dbl = 0; return }
  if (casew) { if (w == "in") { casew = 0; casepat = 1 } return }
  if (casepat) { if (w == "esac") { casepat = 0; incase--; cmdpos = 0 } return }
  if (forl) { if (w == "do") { forl = 0; cmdpos = 1 } return }
  if (uq) { if (w ~ /^-/) return; uq = 0; if (!dynw) emit("uses", w); return }
  if (cmdarg) { cmdarg = 0; if (w == "-v" || w == "-V") { uq = 1; return } }
  if (!cmdpos) return
  if (litw ~ /^[A-Za-z_][A-Za-z0-9_]*(\[[^]]*\])?\+?=/) return
  if (!dynw) {
    if (w ~ /^(if|then|else|elif|do|while|until|!|\{|time|exec|nohup)$/) return
    if (w ~ /^(fi|done|esac|\})$/) { cmdpos = 0; return }
    if (w == "for" || w == "select") { forl = 1; return }
    if (w == "case") { casew = 1; incase++; cmdpos = 0; return }
    if (w == "[[") { dbl = 1; cmdpos = 0; return }
    if (w == "command") { cmdarg = 1; return }
    if (w == "function") { fn = 1; return }
  }
  cmdpos = 0
  if (fn) { fn = 0; emit("func", w); return }
  if (dynw) { if (mv != "" && w == "$(" mv ")") { emit("makevar", mv); lastcmd = mv } return }
  if (w ~ /^[0-9]+$/) return
  if (w ~ BUILTIN) return
  lastcmd = w
  emit("cmd", w)
}
function skipto(op, cl, from,   d, j, ch) {  # index of the cl matching the op at from
  d = 0
  for (j = from; j <= L; j++) { ch = substr(line, j, 1); if (ch == op) d++; else if (ch == cl) { d--; if (!d) return j } }
  return L
}
BEGIN {
  BUILTIN = "^(:|\\.|source|alias|bg|bind|break|builtin|caller|cd|compgen|complete|continue|declare|dirs|disown|echo|enable|eval|exit|export|false|fc|fg|getopts|hash|help|history|jobs|kill|let|local|logout|mapfile|popd|printf|pushd|pwd|read|readarray|readonly|return|set|shift|shopt|suspend|test|times|trap|true|type|typeset|ulimit|umask|unalias|unset|wait|\\[)$"
}
FNR == 1 { sp = 0; ctx[0] = "T"; pd = 0; reset_word(); cmdpos = 1; sq = 0; hd = ""; nh = 0; dbl = 0; casew = 0
           casepat = 0; incase = 0; forl = 0; uq = 0; cmdarg = 0; fn = 0; redir = 0; cont = 0; lastcmd = ""; indef = 0 }
{
  line = $0
  if (hd != "") {            # a heredoc body
    t = line; if (hdtab) sub(/^\t+/, "", t)
    if (t == hd) { hd = ""; if (nh > hi) { hi++; hd = hq[hi]; hdtab = ht[hi]; hpy = hp[hi] } else nh = 0; next }
    if (hpy && line ~ /^[ \t]*(import|from)[ \t]/) {
      t = line; sub(/^[ \t]*/, "", t)
      if (t ~ /^from/) { split(t, f, /[ \t]+/); emit("pyimport", f[2]) }
      else { sub(/^import[ \t]+/, "", t); sub(/[ \t]+as[ \t].*/, "", t); gsub(/[ \t]/, "", t)
             n = split(t, f, ","); for (k = 1; k <= n; k++) emit("pyimport", f[k]) }
    }
    next
  }
  if (make && !cont) {
    if (line ~ /^define[ \t]/) { indef = 1; next }
    if (line ~ /^endef/) { indef = 0; next }
    if (line !~ /^\t/) next
    sub(/^\t[@+ \t-]*/, "", line)
  }
  if (make && indef) gsub(/\$\$/, "$", line)
  if (!cont && ctx[sp] != "D" && !sq) lastcmd = ""
  cont = 0
  L = length(line)
  for (i = 1; i <= L; i++) {
    c = substr(line, i, 1); c2 = substr(line, i, 2)
    if (sq) { if (c == "\047") sq = 0; continue }
    top = ctx[sp]
    if (make && c == "$") {
      n2 = substr(line, i + 1, 1)
      if (n2 == "$") { i++; c2 = substr(line, i, 2) }
      else if (n2 == "(" || n2 == "{") {
        j = skipto(n2, n2 == "(" ? ")" : "}", i + 1)
        ref = substr(line, i + 2, j - i - 2)
        if (!inword && ref ~ /^[A-Za-z_][A-Za-z0-9_]*$/) mvar = ref
        word = word "$(" ref ")"; inword = 1; dyn = 1; i = j; continue
      } else { word = word "$" n2; inword = 1; dyn = 1; i++; continue }
    }
    if (top == "D") {
      if (c == "\\") { word = word substr(line, i + 1, 1); i++; continue }
      if (c == "\"") { sp--; continue }
      if (c2 == "$(" && substr(line, i + 2, 1) != "(") { push("C"); i++; continue }
      if (c == "`") { push("B"); continue }
      if (c == "$") dyn = 1
      word = word c; if (!dyn) lit = lit c
      continue
    }
    if (casepat && c != ")" && c != " " && c != "\t" && c != ";") { inword = 1; word = word c; continue }
    if (casepat && c == ")") { reset_word(); casepat = 0; cmdpos = 1; continue }
    if (c == "\\") { if (i == L) { cont = 1; break } word = word substr(line, i + 1, 1); lit = lit substr(line, i + 1, 1); inword = 1; i++; continue }
    if (c == "\047") { sq = 1; inword = 1; continue }
    if (c == "\"") { inword = 1; sp++; ctx[sp] = "D"; continue }
    if (c == "#" && !inword) break
    if (c == " " || c == "\t") { endword(); continue }
    if (c == "`") { if (top == "B") { endword(); pop() } else push("B"); continue }
    if (c2 == "$(") {
      if (substr(line, i + 2, 1) == "(") { i = skipto("(", ")", i + 1); inword = 1; dyn = 1; continue }
      push("C"); i++; continue
    }
    if (c2 == "${") { i = skipto("{", "}", i + 1); inword = 1; dyn = 1; continue }
    if (c == "$") { inword = 1; dyn = 1; word = word c; continue }
    if (dbl && c ~ /[()|&<>;]/) { endword(); continue }
    if (top == "A") { if (c == ")") { pop(); reset_word() } continue }
    if (c == "(") {
      if (inword && lit ~ /=$/) { push("A"); continue }
      if (substr(line, i + 1, 1) == ")") {         # name() or name ()
        if (inword) { emit("func", word); reset_word() } else if (lastcmd != "") emit("func", lastcmd)
        i++; cmdpos = 1; continue
      }
      if (!inword && substr(line, i + 1, 1) == "(") { i = skipto("(", ")", i); forl = 0; cmdpos = 0; continue }
      endword(); pd++; cmdpos = 1; continue
    }
    if (c == ")") { endword(); if (top == "C" && pd == 0) pop(); else if (pd > 0) pd--; continue }
    if (c2 == "<(" || c2 == ">(") { endword(); inword = 1; push("C"); i++; continue }
    if (c == "<" || c == ">") {
      if (inword && word ~ /^[0-9]+$/ && !dyn) reset_word(); else endword()
      if (substr(line, i, 3) == "<<<") { i += 2; redir = 1; continue }
      if (c2 == "<<") {
        i += 2; tab = 0; if (substr(line, i, 1) == "-") { tab = 1; i++ }
        while (substr(line, i, 1) == " ") i++
        dl = ""
        for (; i <= L; i++) { ch = substr(line, i, 1); if (ch ~ /[ \t;|&<>)]/) break; if (ch != "\047" && ch != "\"" && ch != "\\") dl = dl ch }
        i--; nh++; hq[nh] = dl; ht[nh] = tab; hp[nh] = (lastcmd ~ /(^|\/)python3?(\.[0-9]+)?$/); continue
      }
      while (substr(line, i + 1, 1) ~ /[<>&|]/) i++
      redir = 1; continue
    }
    if (c == ";" || c == "&" || c == "|") {
      endword()
      if (c2 == ";;" || c2 == ";&") { i++; if (incase) casepat = 1; continue }
      if (c2 == "&&" || c2 == "||") i++
      else if (c == "&" && substr(line, i + 1, 1) == ">") { i++; redir = 1; continue }
      if (forl && c == ";") continue
      cmdpos = 1; continue
    }
    inword = 1; word = word c; if (!dyn) lit = lit c
  }
  if (cont || sq) next
  if (ctx[sp] == "D") { word = word "\n"; next }
  endword()
  if (!dbl) cmdpos = 1
  forl = 0
  if (nh > 0) { hi = 1; hd = hq[1]; hdtab = ht[1]; hpy = hp[1] }
}'

# The shell scripts: every tracked file that starts with a shell #!.
list_files() { git ls-files "$@" 2>/dev/null || find . -type f -not -path './.git/*' | sed 's|^\./||'; }
mapfile -t scripts < <(list_files | while read -r f; do
    case "$f" in build/* | runs/* | campaigns/*) continue ;; esac
    [ -f "$f" ] && head -n 1 "$f" 2>/dev/null | grep -qE '^#!.*[/ ](ba|da)?sh( |$)' && echo "$f"
  done | sort -u)
mapfile -t csrc < <(list_files | grep -E '\.(c|h|cpp)$' | grep -v -E '^(build|runs|campaigns)/')
# Makefile with its continuation lines joined (the joined line keeps the
# number of its first one)
awk '{ if (sub(/\\$/, "")) { buf = buf $0 " "; n++; next } print buf $0; for (; n > 0; n--) print ""; buf = "" }' \
  Makefile >"$tmp/Makefile"
{
  awk -v make=0 "$SHELL_SCAN" "${scripts[@]}"
  for f in "${scripts[@]}"; do
    read -r -a sb < <(head -n 1 "$f" | sed 's/^#![[:space:]]*//')
    printf 'cmd\t%s\t%s:1\n' "${sb[0]}" "$f"
    [ "$(basename "${sb[0]}")" = env ] && [ -n "${sb[1]:-}" ] && printf 'cmd\t%s\t%s:1\n' "${sb[1]}" "$f"
  done
  (cd "$tmp" && awk -v make=1 "$SHELL_SCAN" Makefile)
  # $(shell ...) anywhere in the Makefile: the text up to its matching paren,
  # lexed as a recipe line of its own
  awk '{ s = $0
    while ((i = index(s, "$(shell ")) > 0) {
      d = 0; for (j = i + 1; j <= length(s); j++) { ch = substr(s, j, 1); if (ch == "(") d++; else if (ch == ")") { d--; if (!d) break } }
      printf "%d\t%s\n", NR, substr(s, i + 8, j - i - 8); s = substr(s, j + 1) } }' "$tmp/Makefile" |
    while IFS=$'\t' read -r n body; do
      printf '\t%s\n' "$body" >"$tmp/Makefile.$n"
      (cd "$tmp" && awk -v make=1 "$SHELL_SCAN" "Makefile.$n") | sed "s/Makefile\.$n:1\$/Makefile:$n/"
    done
  # tp_spawn(dir, tag, "prog", ...) / tp_spawnl / tp_spawnv
  grep -n -o -E 'tp_spawn[lv]?\([^,]+,[^,]+, *"[^"]+"' "${csrc[@]}" |
    sed -E 's/^([^:]+:[0-9]+):.*"([^"]+)"$/cmd\t\2\t\1/'
  # exec*("prog", ...), popen/system/g_spawn_command_line*("prog ...")
  grep -n -o -E '\b(exec[lv]p?e?|popen|system|g_spawn_command_line_a?sync) *\( *"[^" ]+' "${csrc[@]}" |
    sed -E 's/^([^:]+:[0-9]+):.*"([^"]+)$/cmd\t\2\t\1/'
  # a literal "/usr/bin/prog" (or /bin, /usr/sbin, /sbin)
  grep -n -o -E '"/(usr/)?s?bin/[A-Za-z0-9._+-]+"' "${csrc[@]}" | sed -E 's/^([^:]+:[0-9]+):"(.*)"$/cmd\t\2\t\1/'
  # NAME[] = {"prog", ...} where NAME is then given to a spawn or exec call in the file
  awk '
    function flush(a) { for (a in arr) if (a in used) print "cmd\t" arr[a] "\t" where[a]; split("", arr); split("", used) }
    FNR == 1 { flush() }
    match($0, /[A-Za-z_][A-Za-z0-9_]* *\[[^]]*\] *= *\{ *(\([^)]*\) *)?"[^"]+"/) {
      s = substr($0, RSTART, RLENGTH); nm = s; sub(/ *\[.*/, "", nm); v = s; sub(/^[^"]*"/, "", v); sub(/"$/, "", v)
      if ((v !~ /^-/ && v !~ /\//) || v ~ /^\/(usr\/)?s?bin\//) { arr[nm] = v; where[nm] = FILENAME ":" FNR }
    }
    /(g_spawn[a-z_]*|exec[lv]p?e?|tp_spawn[a-z_]*|posix_spawnp?) *\(/ {
      t = $0; gsub(/[A-Za-z_][A-Za-z0-9_]* *\[/, " ", t)   # an element (names[i]) is not the argv
      gsub(/[^A-Za-z0-9_]+/, " ", t); n = split(t, w, " "); for (i = 1; i <= n; i++) used[w[i]] = 1 }
    END { flush() }' "${csrc[@]}"
  # process sets: exec = prog (started by hil-launch)
  grep -r -n -E '^[[:space:]]*exec[[:space:]]*=' --include='*.ini' config 2>/dev/null |
    sed -E 's/^([^:]+:[0-9]+):[[:space:]]*exec[[:space:]]*=[[:space:]]*([^[:space:]]+).*/cmd\t\2\t\1/'
  # absolute files in recipes, scripts and C (comment lines left out)
  awk '/^[ \t]*(#|\/?\*|\/\/)/ { next }
    { s = $0; while (match(s, /\/usr\/(share|lib|include)\/[A-Za-z0-9._+\/-]*[A-Za-z0-9]/)) {
        print "file\t" substr(s, RSTART, RLENGTH) "\t" FILENAME ":" FNR; s = substr(s, RSTART + RLENGTH) } }' \
    Makefile "${scripts[@]}" "${csrc[@]}"
} >"$tmp/found"

# ---- make: variables in command position, pkg-config modules, link lines ------------
make_print() { # make variable assignments (HIL_PRINT=NAMES ...) -> "NAME<tab>VALUE" lines
  local ev='__hil_check_deps_print: ; @$(foreach e,$(HIL_PRINT),printf "%s\t%s\n" "$(e)" "$($(e))";)'
  make -s --no-print-directory HIL_DEPS_CHECKED=1 "$@" --eval="$ev" __hil_check_deps_print 2>/dev/null
}
# One read of the Makefile (plain), one with SANITIZE=1: the variables in
# command position, MODULES, every PKGS_* (pkg-config modules) and __T, the
# targets whose link lines are looked at below.
targets_expr='$(firstword $(TESTS)) $(BINS) $(firstword $(FUZZ_BINS)) $(firstword $(BENCHES))'
make_print HIL_PRINT="$(awk -F'\t' '$1 == "makevar" { print $2 }' "$tmp/found" | sort -u | tr '\n' ' ') MODULES __T \
  \$(filter PKGS_%,\$(.VARIABLES))" __T="$targets_expr" >"$tmp/makevars"
make_print SANITIZE=1 HIL_PRINT=__T __T="$targets_expr" | sed 's/^__T/__T_SAN/' >>"$tmp/makevars"
modules=$(awk -F'\t' '$1 == "MODULES" { print $2 }' "$tmp/makevars")
awk -F'\t' '$1 ~ /^PKGS_/' "$tmp/makevars" | while IFS=$'\t' read -r v mods; do
  n=$(grep -n -m1 -E "^$v[[:space:]]*[:?]?=" Makefile | cut -d: -f1)
  for m in $mods; do printf 'pc\t%s\tMakefile:%s (%s)\n' "$m" "${n:-?}" "$v"; done
done >>"$tmp/found"
grep -n -o -E '\$\(call pkg_[a-z]+,[^$)]+\)' Makefile | sed -E 's/^([0-9]+):\$\(call pkg_[a-z]+,([^)]*)\)/\1\t\2/' |
  while IFS=$'\t' read -r n mods; do for m in $mods; do printf 'pc\t%s\tMakefile:%s\n' "$m" "$n"; done; done >>"$tmp/found"

# Link lines: make -n -B of one test, every executable, one fuzz target and
# one benchmark, plain and SANITIZE=1; each line that links (-o, no -c) is
# given to its compiler again with -### and a stand-in object for the
# project's own; the linker's command line is then read: its program, every
# absolute file, every -l resolved along its -L directories as ld does.
: >"$tmp/links"
for san in 0 1; do
  v=__T; [ "$san" = 1 ] && v=__T_SAN
  targets=$(awk -F'\t' -v v=$v '$1 == v { print $2 }' "$tmp/makevars")
  [ -n "$targets" ] || continue
  # shellcheck disable=SC2086 # targets: one word each
  make -n -B --no-print-directory HIL_DEPS_CHECKED=1 SANITIZE=$san $targets 2>/dev/null |
    awk '$0 !~ / -c / && / -o / && $1 !~ /^(ar|mkdir|rm|touch|cp|mv|lcm-gen|javac|jar|tools\/)$/' >>"$tmp/links"
done
# the project's objects and archives, and the output, as one stand-in: the
# link lines of executables with the same flags are then one line
: >"$tmp/stand-in.o"
awk -v si="$tmp/stand-in.o" '{ out = $1; for (i = 2; i <= NF; i++) {
    x = $i; if ($(i - 1) == "-o") x = si ".out"; else if (x ~ /\.(o|a)$/ && x !~ /^\//) x = si
    if (x != si || last != si) out = out " " x; last = x }
  print out }' "$tmp/links" | sort -u >"$tmp/links.u"
: >"$tmp/ldlines"
while read -r -a w; do
  ld=$("${w[@]}" -### 2>&1 | grep -E '(collect2|/ld(\.[a-z]+)?)"? ' | tail -n 1)
  [ -n "$ld" ] && printf '%s\t%s\n' "${w[0]}" "$ld" >>"$tmp/ldlines"
done <"$tmp/links.u"
awk -F'\t' -v tmpd="$tmp" '
  { cc = $1; line = $2; gsub(/"/, "", line); n = split(line, t, " "); nl = 0; nL = 0
    for (i = 1; i <= n; i++) {
      x = t[i]
      if (i == 1) { print "file\t" x "\tthe linker of the " cc " link lines"; continue }
      if (x ~ /^-plugin-opt/ || x ~ /^--?[a-z-]+=/) continue
      if (x ~ /^-L/) { L[++nL] = substr(x, 3); continue }
      if (x ~ /^-l/) { if (!((cc, x) in seen)) { seen[cc, x] = 1; lib[++nl] = x } continue }
      if (x ~ /^\// && index(x, tmpd) != 1) print "file\t" x "\t" cc " link lines of the build"
    }
    for (k = 1; k <= nl; k++) {
      printf "lib\t%s\t%s link lines of the build", lib[k], cc
      for (j = 1; j <= nL; j++) printf "\t%s", L[j]
      printf "\n"
    }
  }' "$tmp/ldlines" >"$tmp/linked"
# (a file by its directory's real path: clang finds /lib/x86_64-linux-gnu/crti.o, gcc /usr/lib/...)
declare -A CANON=()
canon() { # PATH -> $canon
  local d=${1%/*}
  [ -n "${CANON[$d]:-}" ] || CANON[$d]=$(realpath -m "$d")
  canon=${CANON[$d]}/${1##*/}
}
while IFS=$'\t' read -r k f w; do
  [ "$k" = file ] && canon "$f" && printf 'file\t%s\t%s\n' "$canon" "$w"; done <"$tmp/linked" >>"$tmp/found"
grep '^lib' "$tmp/linked" | sort -u >"$tmp/libs"

# ---- items -------------------------------------------------------------------------
awk -F'\t' '$1 == "func"' "$tmp/found" >"$tmp/funcs"
# Makefile variables in command position by their values; functions a script
# defines are no commands of it; then one item per KIND and NAME with the
# first three places it is used in (+N more). An EXTRA line sets the kind of
# a name that a scan also finds (optional, skip).
awk -F'\t' '
  FILENAME ~ /makevars$/ { split($2, v, " "); val[$1] = v[1]; next }
  FILENAME ~ /extra$/ { nm = $0; sub(/[ \t].*/, "", nm); r = $0; sub(/^[^ \t]+[ \t]+/, "", r)
                        k = r; sub(/[ \t].*/, "", k); sub(/^[^ \t]+[ \t]+/, "", r)
                        kind_of[nm] = k; ex[nm] = r; next }
  FILENAME ~ /funcs$/ { split($3, a, ":"); fn[a[1] SUBSEP $2] = 1; next }
  $1 == "func" { next }
  { if ($1 == "makevar") { if (!($2 in val) || val[$2] == "") next; $1 = "cmd"; $2 = val[$2] }
    split($3, a, ":"); if ($1 == "cmd" && (a[1] SUBSEP $2) in fn) next
    rec[++nr] = $1 "\t" $2 "\t" $3 }
  END {
    for (nm in kind_of) { key = kind_of[nm] "\t" nm; order[++no] = key; cnt[key] = 1; w[key] = ex[nm] }
    for (i = 1; i <= nr; i++) {
      split(rec[i], f, "\t"); k = (f[1] == "uses") ? "cmd" : f[1]
      if (k == "cmd" && (f[2] in kind_of)) k = kind_of[f[2]]
      key = k "\t" f[2]
      if (!(key in cnt)) { order[++no] = key; cnt[key] = 0 }
      if (index(w[key], f[3]) == 0) { if (++cnt[key] <= 3) w[key] = w[key] (w[key] == "" ? "" : "; ") f[3]; else more[key]++ }
    }
    for (i = 1; i <= no; i++) { k = order[i]; print k "\t" w[k] (more[k] ? sprintf(" (+%d more)", more[k]) : "") }
  }' OFS='\t' "$tmp/makevars" "$tmp/extra" "$tmp/funcs" "$tmp/found" | sort -t$'\t' -k1,1 -k2,2 >"$tmp/items"

# ---- resolve each item to the paths dpkg may know it by -------------------------------
# Each step of the way to the file: the path as found, each symlink it goes
# through, the real path; each also as its /usr-merged twin (dpkg knows
# /bin/ip, PATH finds /usr/sbin/ip). Every step that a package owns must be
# owned by a covered package (the -dev package of libfoo.so and the library
# package of the libfoo.so.N it points to; gcc's /usr/bin/gcc and gcc-12's
# gcc-12); /etc/alternatives links, owned by none, do not count.
: >"$tmp/seeds"
addc() { printf '%s\t%s\n' "$1" "$2" >>"$tmp/seeds"; } # ID PATH
python_bin=""
id=0
declare -a I_KIND I_NAME I_WHERE I_PATH I_NOTE I_STATE
new_item() { id=$((id + 1)); I_KIND[$id]=$1 I_NAME[$id]=$2 I_WHERE[$id]=$3 I_PATH[$id]="" I_NOTE[$id]="" I_STATE[$id]=""; }
while IFS=$'\t' read -r kind name where; do
  new_item "$kind" "$name" "$where"
  case "$kind" in
    skip) I_STATE[$id]=skip ;;
    cmd | optional)
      p=""
      case "$name" in
        hil-*)
          for m in $modules; do for e in c cpp; do
            [ -z "$p" ] && [ -f "$m/main_${name#hil-}.$e" ] && p="$m/main_${name#hil-}.$e"; done; done
          if [ -n "$p" ]; then I_STATE[$id]=built I_PATH[$id]="build/bin/$name" I_NOTE[$id]="built from $p"
          else I_STATE[$id]=nobuild I_NOTE[$id]="nothing in this tree builds it (no <module>/main_${name#hil-}.c)"; fi
          continue ;;
        /*) p=$name ;;
        */*) if [ -e "$name" ]; then I_STATE[$id]=built I_PATH[$id]=$name I_NOTE[$id]="in this tree"
             else I_STATE[$id]=nobuild I_NOTE[$id]="no such file in this tree"; fi
             continue ;;
        *) p=$(command -v -- "$name" 2>/dev/null) || p="" ;;
      esac
      if [ "${p#/}" = "$p" ]; then  # not on PATH (or a builtin here): Debian's places
        p=""; for d in /usr/bin /usr/sbin /bin /sbin; do [ -x "$d/$name" ] && { p=$d/$name; break; }; done
      fi
      [ -n "$p" ] && [ -e "$p" ] || { I_STATE[$id]=notfound; continue; }
      I_PATH[$id]=$p
      addc "$id" "$p"
      # on PATH outside Debian's places (pyenv, /usr/local): Debian's own is
      # what a fresh machine has, so it is checked too
      case "$p" in /usr/bin/* | /usr/sbin/* | /bin/* | /sbin/*) ;;
        *) for d in /usr/bin /usr/sbin /bin /sbin; do
             [ -x "$d/$name" ] && { addc "$id.sys" "$d/$name"; I_NOTE[$id]=$d/$name; break; }; done ;;
      esac
      [ "$name" = python3 ] && python_bin=$p
      ;;
    file)
      I_PATH[$id]=$name
      if [ -e "$name" ]; then addc "$id" "$name"; else I_STATE[$id]=notfound; fi ;;
    pc)
      if pcf=$(pkg-config --path "$name" 2>/dev/null) && [ -n "$pcf" ] && pkg-config --cflags --libs "$name" >/dev/null 2>&1; then
        I_PATH[$id]=$pcf; addc "$id" "$pcf"
      else
        I_STATE[$id]=notfound I_NOTE[$id]=$(pkg-config --print-errors --cflags "$name" 2>&1 | head -n 1)
      fi ;;
    pyimport) ;; # below, once the interpreter is known
  esac
done <"$tmp/items"

# python modules: where Debian's python3 finds each (a pyenv or venv python3
# on PATH here is not what a fresh Debian has)
py=""
for c in /usr/bin/python3 "$python_bin"; do [ -n "$c" ] && [ -x "$c" ] && { py=$c; break; }; done
pymods=()
for ((k = 1; k <= id; k++)); do [ "${I_KIND[$k]}" = pyimport ] && pymods+=("${I_NAME[$k]}"); done
: >"$tmp/pymods"
if [ ${#pymods[@]} -gt 0 ] && [ -n "$py" ]; then
  "$py" -I -c '
import importlib.util, sys
for m in sys.argv[1:]:
    try:
        s = importlib.util.find_spec(m)
    except Exception:
        s = None
    print(m + "\t" + ("MISSING" if s is None else (s.origin or "built-in")))' "${pymods[@]}" >"$tmp/pymods" 2>/dev/null
fi
for ((k = 1; k <= id; k++)); do
  [ "${I_KIND[$k]}" = pyimport ] || continue
  m=${I_NAME[$k]}
  case "$m" in hil | hil.*) I_STATE[$k]=built I_NOTE[$k]="lcm-gen -p output, build/gen/python"; continue ;; esac
  # the project's own modules beside the scripts that import them (tools/hil_lcmlog.py)
  if [ -f "tools/$m.py" ] || [ -f "mcap/$m.py" ]; then I_STATE[$k]=built I_NOTE[$k]="the project's ${m}.py"; continue; fi
  o=$(awk -F'\t' -v m="$m" '$1 == m { print $2; exit }' "$tmp/pymods")
  case "$o" in
    "" | MISSING) I_STATE[$k]=notfound ;;
    built-in | frozen) I_PATH[$k]="$py (built in)"; addc "$k" "$py" ;;
    *) I_PATH[$k]=$o; addc "$k" "$o" ;;
  esac
done
# libraries: -lNAME along the -L directories (ld: in each, .so then .a);
# one item per library and file, with the compilers that link it
declare -A LIB_ID=()
while IFS=$'\t' read -r kind name where rest; do
  IFS=$'\t' read -r -a dirs <<<"$rest"
  l=${name#-l} p=""
  for d in "${dirs[@]}"; do
    if [ "${l#:}" != "$l" ]; then [ -e "$d/${l#:}" ] && { p="$d/${l#:}"; break; }
    else for e in so a; do [ -e "$d/lib$l.$e" ] && { p="$d/lib$l.$e"; break 2; }; done; fi
  done
  [ -n "$p" ] && canon "$p" && p=$canon
  if [ -n "${LIB_ID[$name|$p]:-}" ]; then
    k=${LIB_ID[$name|$p]}; I_WHERE[$k]="${I_WHERE[$k]%% link lines*}, ${where%% link lines*} link lines of the build"; continue
  fi
  new_item lib "$name" "$where"
  LIB_ID[$name|$p]=$id
  if [ -n "$p" ]; then I_PATH[$id]=$p; addc "$id" "$p"; else I_STATE[$id]=notfound; fi
done <"$tmp/libs"

# the steps, for all seeds at once: symlinks read by find -printf %l a level
# at a time, real paths by one realpath
: >"$tmp/links-of"
cut -f2 "$tmp/seeds" | sort -u >"$tmp/frontier"
cp "$tmp/frontier" "$tmp/visited"
for _ in 1 2 3 4 5 6 7 8; do
  [ -s "$tmp/frontier" ] || break
  tr '\n' '\0' <"$tmp/frontier" | find -files0-from - -maxdepth 0 -type l -printf '%p\t%l\n' 2>/dev/null |
    awk -F'\t' '
      function norm(p,   n, a, i, o, k, out) { n = split(p, a, "/"); k = 0
        for (i = 1; i <= n; i++) { if (a[i] == "" || a[i] == ".") continue; if (a[i] == "..") { if (k) k--; continue } o[++k] = a[i] }
        out = ""; for (i = 1; i <= k; i++) out = out "/" o[i]; return out == "" ? "/" : out }
      { t = $2; if (t !~ /^\//) { d = $1; sub(/\/[^\/]*$/, "", d); t = d "/" t } print $1 "\t" norm(t) }' >"$tmp/new-links"
  cat "$tmp/new-links" >>"$tmp/links-of"
  cut -f2 "$tmp/new-links" | sort -u | comm -23 - "$tmp/visited" >"$tmp/frontier"
  sort -u "$tmp/visited" "$tmp/frontier" -o "$tmp/visited"
done
cut -f2 "$tmp/seeds" | sort -u >"$tmp/seed-paths"
tr '\n' '\0' <"$tmp/seed-paths" | xargs -0 -r realpath -m -- 2>/dev/null | paste "$tmp/seed-paths" - >"$tmp/real-of"
# cand: ID STEP PATH, and the /usr-merged twin of each
awk -F'\t' '
  function twin(p) { if (p ~ /^\/usr\/(bin|sbin|lib|lib64)\//) return substr(p, 5)
                     if (p ~ /^\/(bin|sbin|lib|lib64)\//) return "/usr" p; return "" }
  function out(id, st, p,   t) { print id "\t" st "\t" p; t = twin(p); if (t != "") print id "\t" st "\t" t }
  FILENAME ~ /links-of$/ { link[$1] = $2; next }
  FILENAME ~ /real-of$/ { real[$1] = $2; next }
  { p = $2; for (st = 1; st <= 9; st++) { out($1, st, p); if (!(p in link)) break; p = link[p] }
    if (($2 in real) && real[$2] != "") out($1, 10, real[$2]) }' "$tmp/links-of" "$tmp/real-of" "$tmp/seeds" >"$tmp/cand"

# ---- owners ------------------------------------------------------------------------
# dpkg -S PATH... prints "pkg[:arch][, pkg2]: PATH" (diversions left out)
cut -f3 "$tmp/cand" | sort -u | tr '\n' '\0' | xargs -0 -r dpkg -S 2>/dev/null | grep -v '^diversion by' |
  awk '{ i = index($0, ": "); pk = substr($0, 1, i - 1); p = substr($0, i + 2); gsub(/:[a-z0-9_]+/, "", pk); gsub(/ /, "", pk)
         print p "\t" pk }' >"$tmp/owners"
declare -A OWN=()
# OWN[item]: the owners of each step, steps separated by ";", packages by ","
while IFS=$'\t' read -r i o; do OWN[$i]=$o; done < <(awk -F'\t' '
  NR == FNR { own[$1] = own[$1] (own[$1] == "" ? "" : ",") $2; next }
  ($3 in own) { n = split(own[$3], ps, ",")
                for (j = 1; j <= n; j++) if (!(($1, $2, ps[j]) in seen)) {
                  seen[$1, $2, ps[j]] = 1; k = $1 SUBSEP $2
                  if (!(k in o)) { steps[$1] = steps[$1] " " $2 }
                  o[k] = o[k] (o[k] == "" ? "" : ",") ps[j] } }
  END { for (i in steps) { n = split(steps[i], st, " "); line = ""
          for (j = 1; j <= n; j++) line = line (j > 1 ? ";" : "") o[i, st[j]]
          print i "\t" line } }' "$tmp/owners" "$tmp/cand")

# The package to name in a fix: the owner, or the one people install for it.
suggest() {
  case "$1" in
    python3-minimal | python3.[0-9]* | libpython3.[0-9]*-stdlib | libpython3.[0-9]*-minimal) echo python3 ;;
    *) echo "$1" ;;
  esac
}
# A missing file's package where its path tells (offline: no Contents lists).
hint_for_path() {
  case "$1" in
    */llvm-[0-9]*/lib/clang/*/libclang_rt.*) local v=${1#*/llvm-}; echo "libclang-rt-${v%%/*}-dev" ;;
  esac
}
# covered OWNERS: status 0 when every step has a package in the closure;
# prints the packages that cover (status 0) or the first step's owners that
# do not (status 1); nothing when no step has an owner
covered() {
  local step p ok steps pkgs out=""
  IFS=';' read -r -a steps <<<"$1"
  for step in "${steps[@]}"; do
    IFS=',' read -r -a pkgs <<<"$step"
    ok=""
    for p in "${pkgs[@]}"; do [ -n "${CLOSURE[$p]:-}" ] && { ok=$p; break; }; done
    [ -n "$ok" ] || { echo "${pkgs[0]}"; return 1; }
    case ", $out, " in *", $ok, "*) ;; *) out=${out:+$out, }$ok ;; esac
  done
  echo "$out"
  [ -n "$out" ]
}

# ---- the verdict -------------------------------------------------------------------
# verdict: every item against CLOSURE; prints the list (unless --quiet), the
# notes, each problem and the summary line; status 1 when anything is missing
verdict() {
  local k kind name where path st label opt owners sys_owners ok sok o h p n fixes=()
  problems=() notes=() rows=()
  nok=0
  for ((k = 1; k <= id; k++)); do
    kind=${I_KIND[$k]} name=${I_NAME[$k]} where=${I_WHERE[$k]} path=${I_PATH[$k]} st=${I_STATE[$k]}
    label=$kind opt=0
    case "$kind" in optional) label=cmd? opt=1 ;; pyimport) label=pymod ;; esac
    case "$kind" in cmd | optional) what="program $name" ;; file) what="file $name" ;; lib) what="library $name" ;;
      pc) what="pkg-config module $name" ;; pyimport) what="python module $name" ;; *) what="$kind $name" ;; esac
    at=""; [ "$path" != "$name" ] && [ -n "$path" ] && at="$path, "
    case "$st" in
      skip) row "$label" "$name" "(not checked)" "$where"; continue ;;
      built) row "$label" "$name" "${path:+$path, }${I_NOTE[$k]}" "$where"; nok=$((nok + 1)); continue ;;
      nobuild) problems+=("MISSING $what: used in $where; ${I_NOTE[$k]}"); continue ;;
      notfound)
        if [ "$opt" = 1 ]; then notes+=("note: optional $name is not here (used in $where)"); continue; fi
        case "$kind" in
          pc) problems+=("MISSING $what: used in $where; ${I_NOTE[$k]:-pkg-config does not find it}: add the -dev package that has $name.pc to $deps_file") ;;
          pyimport) problems+=("MISSING $what: imported in $where; ${py:-no Debian python3} does not find it: add its Debian package (python3-...) to $deps_file") ;;
          *) h=""; [ "$kind" = file ] && h=$(hint_for_path "$name")
             if [ -n "$h" ]; then fixes+=("$h"); problems+=("MISSING $what: used in $where; no such file here; it is in Debian package $h: add the line: $h")
             elif [ "$kind" = file ]; then problems+=("MISSING $what: used in $where; no such file here: add the Debian package that has it to $deps_file (apt-file search $name)")
             else problems+=("MISSING $what: used in $where; not on PATH nor in /usr/bin, /usr/sbin: add the Debian package that has it to $deps_file (apt-file search bin/${name##*/})"); fi ;;
        esac
        continue ;;
    esac
    owners=${OWN[$k]:-} sys_owners=${OWN[$k.sys]:-}
    if ok=$(covered "$owners"); then
      row "$label" "$name" "$path ($ok)" "$where"; nok=$((nok + 1))
    elif [ -n "$sys_owners" ] && sok=$(covered "$sys_owners"); then
      row "$label" "$name" "${I_NOTE[$k]} ($sok)" "$where"; nok=$((nok + 1))
      notes+=("note: $name on PATH here is $path, of no Debian package; Debian's ${I_NOTE[$k]} ($sok), what a fresh machine runs, is covered")
    elif [ "$opt" = 1 ]; then
      row "$label" "$name" "$path (${ok:-no package}: optional, not covered)" "$where"
      notes+=("note: optional $name ($path, ${ok:-no package}) is not covered by $deps_file (used in $where)")
    else
      o=$ok
      [ -z "$o" ] && [ -n "$sys_owners" ] && o=$(covered "$sys_owners")
      if [ -n "$o" ]; then
        fixes+=("$(suggest "$o")")
        problems+=("MISSING $what (${at}Debian package $o): used in $where; $o is neither in $deps_file nor pulled in by a package there: add the line: $(suggest "$o")")
      else
        problems+=("MISSING $what: used in $where; $path is of no Debian package (installed by hand?): add the Debian package that has it to $deps_file")
      fi
    fi
  done
  for p in "${notinst[@]}"; do problems+=("MISSING package $p: in $deps_file but not installed here: run make deps (as root)"); done

  if [ "$quiet" = 0 ]; then
    echo "check-deps: what the build and the tests use (kind, name, file (package), where):"
    printf '  %s\n' "${rows[@]}"
  fi
  for n in "${notes[@]}"; do echo "check-deps: $n"; done
  if [ ${#problems[@]} -gt 0 ]; then
    printf '%s\n' "${problems[@]}"
    echo "check-deps: FAILED: ${#problems[@]} not covered by $deps_file (${#listed[@]} packages; ${#CLOSURE[@]} with what they pull in and Debian's essential set)"
    if [ ${#fixes[@]} -gt 0 ]; then
      echo "check-deps: add to $deps_file:"
      printf '%s\n' "${fixes[@]}" | sort -u | sed 's/^/  /'
    fi
    return 1
  fi
  echo "check-deps: ok: the $nok programs, libraries and files the build and the tests use come from $deps_file (${#listed[@]} packages; ${#CLOSURE[@]} with what they pull in and Debian's essential set) or the build"
}

row() { rows+=("$(printf '%-6s %-30s %-58s %s' "$1" "$2" "$3" "$4")"); }

# ---- selftest ------------------------------------------------------------------
# The verdict (this tree's items, as installed here) once per package taken
# out of a copy of the list: gnuplot-nox (a program hil-report spawns),
# libclang-rt-14-dev (runtimes of the fuzz link) and libode-dev (a pkg-config
# module). Each must give status 1 and "add the line: PACKAGE".
if [ "$selftest" = 1 ]; then
  fails=0
  for p in gnuplot-nox libclang-rt-14-dev libode-dev; do
    grep -qx "$p" "$deps_file" || { echo "check-deps selftest: FAILED: $p is not in $deps_file"; fails=$((fails + 1)); continue; }
    grep -vx "$p" "$deps_file" >"$tmp/without-$p.txt"
    out=$(quiet=1; closure_of "$tmp/without-$p.txt"; deps_file="$tmp/without-$p.txt"; verdict 2>&1)
    rc=$?
    if [ "$rc" -eq 1 ] && grep -q "add the line: $p\$" <<<"$out"; then
      first=$(grep -m1 "add the line: $p\$" <<<"$out" | sed -E 's/^MISSING (.*) \((.*, )?Debian package [^)]*\): used in ([^;]*);.*/\1, used in \3/')
      echo "check-deps selftest: without $p: refused, $(grep -c '^MISSING' <<<"$out") missing, e.g. $first: 'add the line: $p'"
    else
      echo "check-deps selftest: FAILED: without $p: status $rc, and no 'add the line: $p':"
      printf '%s\n' "$out" | sed 's/^/  /'
      fails=$((fails + 1))
    fi
  done
  out=$(quiet=1; closure_of "$deps_file"; verdict 2>&1)
  rc=$?
  [ "$rc" -eq 0 ] || { echo "check-deps selftest: FAILED: $deps_file itself is refused:"; printf '%s\n' "$out"; fails=$((fails + 1)); }
  [ "$fails" -eq 0 ] && echo "check-deps selftest: ok: each of the 3 packages taken out was named; $deps_file itself passes"
  exit $((fails > 0))
fi

closure_of "$deps_file"
verdict
