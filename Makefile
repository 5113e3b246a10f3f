# Space-robot capture HIL testbed: plain GNU make, pkg-config for every
# dependency, out-of-tree outputs in build/ (build/san/ with SANITIZE=1).
#
# Layout convention (no Makefile edit needed to add code):
#   <module>/main_<name>.c|.cpp  -> build/bin/hil-<name>
#   <module>/other .c|.cpp       -> build/lib/lib<module>.a
#   tests/test_<x>.c             -> build/tests/test_<x>  (run by `make check`)
#   bench/bench_<x>.c            -> build/bench/bench_<x> (run by `make bench`)
#   tests/lib/<x>.c              -> build/lib/libtesthelp.a (helpers, declared in tests/<x>.h;
#                                   every test and benchmark links it)
#   lcmtypes/<t>.lcm             -> lcm-gen C (compiled into libhiltypes.a), Java jar, Python
#   lcmtypes/hil_msgtype.h       -> the descriptor every generated type fills (the types layer)

# In layer order: a module uses only modules before it (USES_<module>), so
# libraries link in the reverse of this order without --start-group.
MODULES := common plant camera estimator rig calib controller launch tools report campaign mcap

ifeq ($(SANITIZE),1)
BUILD ?= build/san
SANFLAGS := -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer
# Debian's gcc links --as-needed except under -fsanitize (its spec:
# %{!fsanitize=*:--as-needed}), so without this every sanitized process and
# test loads each library it names, about 250 with OpenCV's modules: 0.3 s
# of CPU to start one hil-controller, and LeakSanitizer scans them all at the
# exit of every forked check (test_linalg: 24 s of CPU, 2 s with it).
SAN_LDFLAGS := -Wl,--as-needed
# -O1, as AddressSanitizer's documentation advises, and line tables only
# (-g1: a report's stack names file and line): the sanitizer build compiles in
# half the CPU time of -O2 -g (Eigen's decompositions in common/hil_linalg.cpp
# alone took 100 s at -O2 -g), and CI builds it on every run.
OPT ?= -O1 -g1
else
BUILD ?= build
SANFLAGS :=
SAN_LDFLAGS :=
endif

CC  ?= cc
CXX ?= g++
OPT ?= -O2 -g

# pkg-config packages per module: every module compiles with the base set
# and its own PKGS_<module>, and an executable links the base set, its
# module's and those of the modules it uses (USES_<module> below). Libraries
# pkg-config would over-link (opencv4 names every OpenCV module) are given
# by hand in LIBS_<module>. Tests and benchmarks link everything.
# libsodium: the bus's message MACs (common/hil_auth.h), in every process's node
PKGS_BASE       := lcm glib-2.0 libsodium
PKGS_common     := eigen3
PKGS_plant      := ode
# opencv_videoio: hil-camera's v4l2 and video-file sources; aravis (below) its gige source
PKGS_camera     := opencv4 apriltag osmesa
LIBS_camera     := -lopencv_calib3d -lopencv_videoio -lopencv_imgcodecs -lopencv_imgproc -lopencv_core
# expat: the KUKA RSI packets (rig/rsi_xml.c)
PKGS_rig        := opencv4 expat
LIBS_rig        := -lopencv_imgcodecs -lopencv_imgproc -lopencv_core
PKGS_estimator  := eigen3
PKGS_controller := eigen3
PKGS_ALL        := $(PKGS_BASE) ode opencv4 apriltag osmesa eigen3 expat check

# Dependencies' headers are system headers: our warnings must not fire in
# them. Every pkg-config call is made once, when the Makefile is read
# (simply expanded variables), never per compile.
pkg_cflags = $(shell pkg-config --cflags $(1) 2>/dev/null | sed -e 's/-I/-isystem /g')
pkg_libs   = $(shell pkg-config --libs $(1) 2>/dev/null)
# aravis-0.8 (camera/source_gige.c): its .pc's own Cflags and Libs with its public
# Requires, by hand: the .pc also names libusb-1.0 (Requires.private), which Debian
# 12's libaravis-dev does not pull in, and pkg-config would refuse the whole list.
ARAVIS_LIBS     := -laravis-0.8 $(call pkg_libs,gio-2.0 gobject-2.0)
XCFLAGS_camera  := -isystem /usr/include/aravis-0.8 $(call pkg_cflags,gio-2.0 gobject-2.0)
LIBS_camera     += $(ARAVIS_LIBS)

WARN     := -Wall -Wextra -Werror -Wshadow -Wpointer-arith -Wformat=2 -Wundef -Wvla
CWARN    := $(WARN) -Wstrict-prototypes -Wmissing-prototypes -Wold-style-definition
CPPFLAGS := -I. -I$(BUILD)/gen/c -D_GNU_SOURCE -MMD -MP $(CPPFLAGS)
CFLAGS   := -std=c11 $(OPT) $(CWARN) $(SANFLAGS) $(CFLAGS)
CXXFLAGS := -std=c++17 $(OPT) $(WARN) $(SANFLAGS) $(CXXFLAGS)
BASE_CFLAGS := $(call pkg_cflags,$(PKGS_BASE))
ALL_CFLAGS  := $(call pkg_cflags,$(PKGS_ALL)) $(XCFLAGS_camera)
# lcm-gen output warns under strict flags: it gets its own, quieter ones.
GENFLAGS := -std=c11 $(OPT) -w $(SANFLAGS) -include tools/lcmgen-calloc.h $(BASE_CFLAGS)
# gold (binutils, with build-essential) links the 140 executables and tests,
# each against every library, in a fifth of ld.bfd's CPU time; bfd where gold
# is missing.
FUSE_LD  := $(shell ld.gold --version >/dev/null 2>&1 && echo -fuse-ld=gold)
LDFLAGS  := $(SANFLAGS) $(SAN_LDFLAGS) $(FUSE_LD) $(LDFLAGS)
LIBS_ALL := $(call pkg_libs,$(PKGS_ALL)) $(ARAVIS_LIBS) -lm -lpthread

# ---- generated LCM types ----------------------------------------------------
# lcm-gen C per type, plus the typed descriptors (hil_msgtypes.h/.c by
# tools/gen-msgtypes.sh: HIL_MSG(T) -> &hil_msgtype_T). The types layer,
# below common: the generated code includes only lcm-gen's headers and
# lcmtypes/hil_msgtype.h, and needs no symbol of common.
LCM_SRC   := $(wildcard lcmtypes/*.lcm)
GEN_C     := $(patsubst lcmtypes/%.lcm,$(BUILD)/gen/c/hil_%.c,$(LCM_SRC))
MSGTYPES_C := $(BUILD)/gen/c/hil_msgtypes.c
MSGTYPES_H := $(BUILD)/gen/c/hil/hil_msgtypes.h
# CSV writers per type (hil-report --csv), by tools/gen-csv.sh.
CSV_C     := $(BUILD)/gen/c/hil_csv.c
CSV_H     := $(BUILD)/gen/c/hil/hil_csv.h
# JSON Schemas and writers per type (hil-mcap), by tools/gen-json.sh.
JSON_C    := $(BUILD)/gen/c/hil_json.c
JSON_H    := $(BUILD)/gen/c/hil/hil_json.h
GEN_O     := $(GEN_C:.c=.o) $(MSGTYPES_C:.c=.o) $(CSV_C:.c=.o) $(JSON_C:.c=.o)
TYPES_LIB := $(BUILD)/lib/libhiltypes.a
TYPES_JAR := $(BUILD)/share/java/hil_types.jar
STAMP_C   := $(BUILD)/gen/c/.stamp

# Generated into a scratch directory, then only the files whose content
# changed are moved in, so that editing one .lcm file rebuilds only what
# includes its header (tools/move-if-changed.sh).
$(STAMP_C): $(LCM_SRC) tools/gen-msgtypes.sh tools/gen-csv.sh tools/gen-json.sh tools/move-if-changed.sh
	@rm -rf $(BUILD)/gen/c.new && mkdir -p $(BUILD)/gen/c.new/hil $(BUILD)/gen/c/hil
	lcm-gen -c --c-cpath $(BUILD)/gen/c.new --c-hpath $(BUILD)/gen/c.new/hil --cinclude hil $(LCM_SRC)
	tools/gen-msgtypes.sh $(BUILD)/gen/c.new/hil/hil_msgtypes.h $(BUILD)/gen/c.new/hil_msgtypes.c $(LCM_SRC)
	tools/gen-csv.sh $(BUILD)/gen/c.new/hil/hil_csv.h $(BUILD)/gen/c.new/hil_csv.c $(LCM_SRC)
	tools/gen-json.sh $(BUILD)/gen/c.new/hil/hil_json.h $(BUILD)/gen/c.new/hil_json.c $(LCM_SRC)
	@tools/move-if-changed.sh $(BUILD)/gen/c.new $(BUILD)/gen/c
	@touch $@
GEN_H     := $(patsubst lcmtypes/%.lcm,$(BUILD)/gen/c/hil/hil_%.h,$(LCM_SRC))
# A recipe (not an empty one) so that make reads their times again after
# the stamp's: the files lcm-gen left unchanged stay older than what was
# built from them.
$(GEN_C) $(GEN_H) $(MSGTYPES_C) $(MSGTYPES_H) $(CSV_C) $(CSV_H) $(JSON_C) $(JSON_H): $(STAMP_C)
	@:
$(BUILD)/gen/c/hil_msgtypes.o: $(MSGTYPES_C) $(GEN_H) lcmtypes/hil_msgtype.h
	$(CC) $(GENFLAGS) -I. -I$(BUILD)/gen/c -c $< -o $@
$(BUILD)/gen/c/%.o: $(BUILD)/gen/c/%.c tools/lcmgen-calloc.h
	$(CC) $(GENFLAGS) -I$(BUILD)/gen/c -c $< -o $@
$(TYPES_LIB): $(GEN_O)
	@mkdir -p $(@D)
	rm -f $@ && ar rcs $@ $^

# Java jar (for lcm-spy) and Python modules (for analysis scripts).
$(TYPES_JAR): $(LCM_SRC)
	@rm -rf $(BUILD)/gen/java && mkdir -p $(BUILD)/gen/java/classes $(@D)
	lcm-gen -j --jpath $(BUILD)/gen/java $(LCM_SRC)
	javac -nowarn -d $(BUILD)/gen/java/classes -cp /usr/share/java/lcm.jar $(BUILD)/gen/java/hil/*.java
	jar cf $@ -C $(BUILD)/gen/java/classes .
$(BUILD)/gen/python/.stamp: $(LCM_SRC)
	@mkdir -p $(BUILD)/gen/python
	lcm-gen -p --ppath $(BUILD)/gen/python $(LCM_SRC)
	@touch $@

# ---- Python: the MCAP writer of hil-mcap and the tests' MCAP reader -----------
# The Foxglove SDK (the writer) and the MCAP project's `mcap` reader, pinned in
# deps/python.txt, in a venv of build/ (Debian 12 refuses a system pip);
# made again when the list changes. One venv for plain and SANITIZE builds.
VENV       := build/venv
VENV_STAMP := $(VENV)/.stamp
$(VENV_STAMP): deps/python.txt
	rm -rf $(VENV) && python3 -m venv $(VENV)
	$(VENV)/bin/pip install --disable-pip-version-check --no-input -q -r deps/python.txt
	@touch $@
# hil-mcap runs the venv's python on mcap/mcap_writer.py of this tree.
$(BUILD)/obj/mcap/mcap_app.o: CPPFLAGS += -DHIL_MCAP_PYTHON='"$(CURDIR)/$(VENV)/bin/python3"' \
    -DHIL_MCAP_WRITER='"$(CURDIR)/mcap/mcap_writer.py"'

# ---- project code -------------------------------------------------------------
# Objects need the generated headers to exist (order-only); which of them an
# object includes is in its .d file (-MMD), so a changed type rebuilds only
# its includers. A module's objects compile with its own packages' flags.
define module_rules
$(1)_SRC  := $$(filter-out $(1)/main_%,$$(wildcard $(1)/*.c $(1)/*.cpp))
$(1)_OBJ  := $$(patsubst %,$(BUILD)/obj/%.o,$$(basename $$($(1)_SRC)))
$(1)_MAIN := $$(wildcard $(1)/main_*.c $(1)/main_*.cpp)
$(1)_LIB  := $$(if $$($(1)_SRC),$(BUILD)/lib/lib$(1).a)
$(1)_PKGS := $(PKGS_BASE) $$(sort $$(PKGS_$(1)) $$(foreach u,$$(USES_$(1)),$$(PKGS_$$(u))))
$(1)_PKG_CFLAGS := $$(call pkg_cflags,$$($(1)_PKGS)) $$(XCFLAGS_$(1)) $$(foreach u,$$(USES_$(1)),$$(XCFLAGS_$$(u)))
$(1)_PKG_LIBS := $$(call pkg_libs,$(PKGS_BASE) $$(filter-out opencv4,$$($(1)_PKGS))) \
                 $$(LIBS_$(1)) $$(foreach u,$$(USES_$(1)),$$(LIBS_$$(u))) -lm -lpthread
$(BUILD)/obj/$(1)/%.o: MOD_CFLAGS := $$($(1)_PKG_CFLAGS)
# The list of the library's objects, rewritten when it changes (a deleted
# or moved source then rebuilds the library, which is made anew: ar never
# drops a member by itself).
$(1)_LIST := $(BUILD)/lib/lib$(1).objs
$$(if $$($(1)_LIB),$$(shell mkdir -p $(BUILD)/lib && { echo '$$($(1)_OBJ)' | cmp -s - $$($(1)_LIST) || \
    echo '$$($(1)_OBJ)' > $$($(1)_LIST); }))
$$($(1)_LIB): $$($(1)_OBJ) $$($(1)_LIST)
	@mkdir -p $$(@D)
	rm -f $$@ && ar rcs $$@ $$(filter %.o,$$^)
endef
# the pose plausibility (estimator/est_plaus.h) reads the camera's bundle and
# intrinsics with the camera's loaders and holds a pose's covariance to the
# camera's floor (camera/pose_floor.h)
USES_estimator  := camera
USES_controller := estimator rig plant camera
# hil-calibrate: the camera's calibration core and the rig's loader (robot A's
# tool on its flange, [tool_a] of rig.ini)
USES_calib      := camera rig
# the report and hil-chainnoise read a run directory's files through
# launch/run_dir.h, the campaign reads sets through launch/hil_set.h; the
# report's z of m0 is estimator/estimator.h's, the calibration share of its
# error budget camera/calerr.h's
USES_tools      := launch estimator
USES_report     := launch estimator camera
USES_campaign   := launch
# hil-mcap: the run directory's files (launch/run_dir.h) and the camera's
# intrinsics loader (camera/camera.h) for the scene
USES_mcap       := launch camera
$(foreach m,$(MODULES),$(eval $(call module_rules,$(m))))

# Link order: the reverse of MODULES (each library before those it uses),
# then the types.
reverse = $(if $(1),$(call reverse,$(wordlist 2,$(words $(1)),$(1))) $(firstword $(1)))
LINK_ORDER := $(call reverse,$(MODULES))
ALL_LIBS := $(strip $(foreach m,$(LINK_ORDER),$($(m)_LIB)) $(TYPES_LIB))
LINK_LIBS = $(ALL_LIBS) $(LIBS_ALL)

BINS := $(foreach m,$(MODULES),$(foreach f,$($(m)_MAIN),$(BUILD)/bin/hil-$(patsubst main_%,%,$(basename $(notdir $(f))))))

# An executable links its own module's library, those its module names in
# USES_<module>, common and the types, in link order (tests and benchmarks
# link them all).
bin_libs = $(strip $(foreach m,$(LINK_ORDER),$(if $(filter $(m),$(1) $(USES_$(1)) common),$($(m)_LIB))) $(TYPES_LIB))
define bin_rule
$(BUILD)/bin/hil-$(patsubst main_%,%,$(basename $(notdir $(2)))): $(BUILD)/obj/$(basename $(2)).o $(call bin_libs,$(1))
	@mkdir -p $$(@D)
	$(CXX) $(LDFLAGS) $$< $(call bin_libs,$(1)) $$($(1)_PKG_LIBS) -o $$@
endef
$(foreach m,$(MODULES),$(foreach f,$($(m)_MAIN),$(eval $(call bin_rule,$(m),$(f)))))

# Tests and benchmarks see every package (MOD_CFLAGS defaults to all).
MOD_CFLAGS := $(ALL_CFLAGS)
$(BUILD)/obj/%.o: %.c | $(STAMP_C)
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(CFLAGS) $(MOD_CFLAGS) -c $< -o $@
$(BUILD)/obj/%.o: %.cpp | $(STAMP_C)
	@mkdir -p $(@D)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) $(MOD_CFLAGS) -c $< -o $@

TEST_SRC  := $(wildcard tests/test_*.c)
TESTS     := $(patsubst tests/%.c,$(BUILD)/tests/%,$(TEST_SRC))
BENCH_SRC := $(wildcard bench/bench_*.c)
BENCHES   := $(patsubst bench/%.c,$(BUILD)/bench/%,$(BENCH_SRC))

# The tests' helpers: a library above every module (tests and benchmarks only).
TESTHELP_SRC := $(wildcard tests/lib/*.c)
TESTHELP_LIB := $(BUILD)/lib/libtesthelp.a
$(TESTHELP_LIB): $(patsubst %.c,$(BUILD)/obj/%.o,$(TESTHELP_SRC))
	@mkdir -p $(@D)
	rm -f $@ && ar rcs $@ $^

$(BUILD)/tests/%: $(BUILD)/obj/tests/%.o $(TESTHELP_LIB) $(ALL_LIBS)
	@mkdir -p $(@D)
	$(CXX) $(LDFLAGS) $< $(TESTHELP_LIB) $(LINK_LIBS) -o $@
$(BUILD)/bench/%: $(BUILD)/obj/bench/%.o $(TESTHELP_LIB) $(ALL_LIBS)
	@mkdir -p $(@D)
	$(CXX) $(LDFLAGS) $< $(TESTHELP_LIB) $(LINK_LIBS) -o $@

# ---- targets -------------------------------------------------------------------
.PHONY: all check check-build bench run checkout results soak check-distributed check-flood check-rsi check-slurm deps clean format format-check java spy types-java types-python
.DEFAULT_GOAL := all

# The entry points first make sure the Debian packages are there (installing
# them when root), then run themselves again, so that the pkg-config flags are
# read after the install and nothing compiles before it.
ENTRY_GOALS := all check check-build bench run checkout results soak check-distributed check-flood check-rsi check-slurm
ifneq ($(HIL_DEPS_CHECKED),1)
$(ENTRY_GOALS):
	@tools/deps.sh ensure
	@$(MAKE) --no-print-directory HIL_DEPS_CHECKED=1 $@
else
# C only: javac is needed by `make java` (the types jar) and `make spy`.
all: $(BINS) $(BUILD)/gen/python/.stamp $(VENV_STAMP)

# Tests run one binary at a time so that their LCM traffic and timing stay
# apart; each prints Check's summary line. HIL_BIN lets them find the
# executables they launch.
# `make check -jN` runs N test binaries at a time (tools/run-tests.sh: each
# on an LCM URL of its own).
TEST_JOBS = $(or $(patsubst -j%,%,$(filter -j%,$(MAKEFLAGS))),1)
check: all $(TESTS)
	@tools/run-tests.sh -j $(TEST_JOBS) $(BUILD) $(TESTS)
# what `make check` builds, without running it (.ci/run builds the sanitizer
# pass this way, at the lowest priority, while the plain pass's tests run)
check-build: all $(TESTS)

bench: all $(BENCHES)
	@set -e; for b in $(BENCHES); do echo "== $$b"; HIL_BIN=$(BUILD)/bin HIL_ROOT=$(CURDIR) $$b; done

# The capture run of SCENARIO (default config/scenario/paper.ini) in lockstep,
# or in real time with REALTIME=1; `make checkout`: the plant side alone.
run: all
	@tools/run-default.sh $(BUILD) config/sets/capture.ini --until=done \
	  $(if $(filter 1,$(REALTIME)),--realtime --timeout=600,--lockstep) $(if $(SCENARIO),--scenario=$(SCENARIO))

checkout: all
	@tools/run-default.sh $(BUILD) config/sets/plant-side.ini

# docs/RESULTS.md and docs/img/results/ from real runs (RESULTS_RUNS campaign runs),
# docs/ESTIMATOR.md's consistency tables (config/campaign/ident_span.ini,
# ident_rig.ini; RESULTS_RIG=0 skips the rig's, RESULTS_SPAN=0 ident_span) and
# the scenario families (config/campaign/family_*.ini; RESULTS_FAMILIES names
# them, RESULTS_REUSE=1 remakes their sections from runs/families/).
# PARTS=results, estimator or families: one of the three. QUICK=1: a small
# smoke run into runs/results-quick/, docs/ untouched.
results: all
	@QUICK=$(QUICK) tools/results.sh $(BUILD) $(PARTS)

# The full capture set in lockstep for SOAK_S simulated s (two hours by
# default): RSS flat, no rejects, no lockstep timeouts (not part of check).
SOAK_S ?= 7200
soak: all
	@SOAK_S=$(SOAK_S) tools/soak.sh $(BUILD)

# The plant side and the capture set across network namespaces as hosts,
# lockstep against one host and real time (root; says so otherwise).
check-distributed: all
	@tools/check-distributed.sh $(BUILD)

# The real-time capture set under a 1000-fold CAMERA_POSE flood against the
# same set undisturbed (docs/OPERATIONS.md, "Floods"; about 70 s).
check-flood: all
	@tools/check-flood.sh $(BUILD)

# The real-time capture set with both robots behind KUKA RSI (two
# hil-rsi-robot emulators, hil-rig --rsi) against the LCM rig in real time
# (docs/RIG.md, "RSI"; about 70 s).
check-rsi: all
	@tools/check-rsi.sh $(BUILD)

# hil-campaign's Slurm backend on a one-node cluster that the check starts
# and stops itself (root; docs/OPERATIONS.md, "Campaigns on a cluster"):
# a 4-draw campaign locally and as a job array, the runs and tables equal,
# --report-only and --resume. Its exit 77 is a SKIP, said with the reason
# (not root, no Slurm, a daemon that will not start); CHECK_SLURM_REQUIRED=1
# makes it a failure.
check-slurm: all
	@tools/check-slurm.sh $(BUILD); rc=$$?; \
	if [ $$rc -eq 77 ] && [ "$${CHECK_SLURM_REQUIRED:-0}" != 1 ]; then echo "SKIP check-slurm (the reason above)"; \
	elif [ $$rc -ne 0 ]; then exit $$rc; fi
endif

java types-java: $(TYPES_JAR)
spy: $(TYPES_JAR)
	tools/spy.sh $(if $(LCM_URL),--lcm-url=$(LCM_URL))
types-python: $(BUILD)/gen/python/.stamp

# Install the Debian packages (idempotent; needs root, says so otherwise).
deps:
	@tools/deps.sh install

# Every program, library and runtime file that the build and the tests use
# comes from a package of deps/debian.txt, or one that it pulls in, or the
# build (tools/check-deps.sh: offline, seconds; names the line to add).
# check-deps-selftest: the check refuses copies of the list lacking a package.
.PHONY: check-deps check-deps-selftest
check-deps:
	@tools/check-deps.sh
check-deps-selftest:
	@tools/check-deps.sh --selftest

# ---- fuzzing: clang libFuzzer + ASan/UBSan (fuzz/fuzz_<x>.c -> build/fuzz/fuzz_<x>) ----
# `make fuzz` runs each target FUZZ_SECONDS (default 60) from its committed
# seeds (fuzz/corpus/<x>/) into build/fuzz/corpus/<x>/; `make fuzz-ci` runs
# each FUZZ_CI_SECONDS (default 12), FUZZ_JOBS at a time (default: the cores;
# three targets on two cores: about 25 s).
# Project sources the targets exercise are compiled again with clang's
# coverage instrumentation (tools/fuzz.sh prints executions and coverage).
FUZZ_CC      ?= clang
FUZZ_SECONDS ?= 60
FUZZ_CI_SECONDS ?= 12
FUZZ_DIR     := $(BUILD)/fuzz
FUZZ_SRC     := $(wildcard fuzz/fuzz_*.c)
FUZZ_BINS    := $(patsubst fuzz/%.c,$(FUZZ_DIR)/%,$(FUZZ_SRC))
FUZZ_LIBSRC  := common/hil_msg.c common/hil_node.c common/hil_seqtrack.c common/hil_inflow.c common/hil_auth.c common/hil_log.c common/hil_config.c common/hil_robot.c \
                plant/joints.c plant/gyro.c common/hil_rand.c
FUZZ_SAN     := -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer
FUZZ_GEN_O   := $(patsubst $(BUILD)/gen/c/%.c,$(FUZZ_DIR)/gen/%.o,$(GEN_C) $(MSGTYPES_C))
FUZZ_LIB_O   := $(patsubst %.c,$(FUZZ_DIR)/obj/%.o,$(FUZZ_LIBSRC))
$(FUZZ_DIR)/gen/%.o: $(BUILD)/gen/c/%.c $(STAMP_C) tools/lcmgen-calloc.h
	@mkdir -p $(@D)
	$(FUZZ_CC) -std=c11 -g -O1 -w $(FUZZ_SAN) -fsanitize=fuzzer-no-link -include tools/lcmgen-calloc.h -I. -I$(BUILD)/gen/c $(call pkg_cflags,lcm glib-2.0) -c $< -o $@
$(FUZZ_DIR)/obj/%.o: %.c $(STAMP_C)
	@mkdir -p $(@D)
	$(FUZZ_CC) -std=c11 -g -O1 $(CWARN) $(FUZZ_SAN) -fsanitize=fuzzer-no-link -I. -I$(BUILD)/gen/c -D_GNU_SOURCE -MMD -MP $(call pkg_cflags,lcm glib-2.0) -c $< -o $@
# kept (not deleted as intermediates), so that fuzz-ci after fuzz-build (as .ci/run does) only runs
.SECONDARY: $(FUZZ_LIB_O) $(FUZZ_GEN_O) $(patsubst fuzz/%.c,$(FUZZ_DIR)/obj/fuzz/%.o,$(FUZZ_SRC))
$(FUZZ_DIR)/fuzz_%: $(FUZZ_DIR)/obj/fuzz/fuzz_%.o $(FUZZ_LIB_O) $(FUZZ_GEN_O)
	$(FUZZ_CC) $(FUZZ_SAN) -fsanitize=fuzzer $^ $(call pkg_libs,lcm glib-2.0 libsodium) -lm -o $@

.PHONY: fuzz fuzz-ci fuzz-build
fuzz-build: $(FUZZ_BINS)
fuzz: $(FUZZ_BINS)
	@tools/fuzz.sh $(FUZZ_SECONDS) $(FUZZ_BINS)
fuzz-ci: $(FUZZ_BINS)
	@tools/fuzz.sh $(FUZZ_CI_SECONDS) $(FUZZ_BINS)

# The style is .clang-format's: `make format` applies it, `make
# format-check` (run by .ci/run) fails naming each file that differs.
FORMAT_SRC := $(sort $(foreach m,$(MODULES) tests tests/lib bench fuzz lcmtypes,$(wildcard $(m)/*.c $(m)/*.cpp $(m)/*.h)))
format:
	clang-format -i $(FORMAT_SRC)
# one clang-format over every file (a process per file took 20 s in CI); each
# file it would change named once, any other failure shown as it came
format-check:
	@out=$$(clang-format --dry-run -Werror $(FORMAT_SRC) 2>&1); rc=$$?; \
	bad=$$(printf '%s\n' "$$out" | sed -n 's/^\(.*\):[0-9]*:[0-9]*: error: code should be clang-formatted.*/\1/p' | sort -u); \
	for f in $$bad; do echo "format-check: $$f is not formatted (make format)"; done; \
	if [ $$rc != 0 ] && [ -z "$$bad" ]; then printf '%s\n' "$$out"; fi; \
	[ $$rc = 0 ] && echo "format-check: $(words $(FORMAT_SRC)) files formatted"

clean:
	rm -rf build

-include $(shell find $(BUILD)/obj $(FUZZ_DIR)/obj -name '*.d' 2>/dev/null)
