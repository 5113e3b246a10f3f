# Space-robot capture HIL testbed: plain GNU make, pkg-config for every
# dependency, out-of-tree outputs in build/ (build/san/ with SANITIZE=1).
#
# Layout convention (no Makefile edit needed to add code):
#   <module>/main_<name>.c|.cpp  -> build/bin/hil-<name>
#   <module>/other .c|.cpp       -> build/lib/lib<module>.a
#   tests/test_<x>.c             -> build/tests/test_<x>  (run by `make check`)
#   bench/bench_<x>.c            -> build/bench/bench_<x> (run by `make bench`)
#   lcmtypes/<t>.lcm             -> lcm-gen C (compiled into libhiltypes.a), Java jar, Python

MODULES := common plant camera estimator controller rig tools

ifeq ($(SANITIZE),1)
BUILD ?= build/san
SANFLAGS := -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer
else
BUILD ?= build
SANFLAGS :=
endif

CC  ?= cc
CXX ?= g++
OPT ?= -O2 -g

# pkg-config packages: the base set links into everything, the others where needed.
PKGS_BASE   := lcm glib-2.0
PKGS_plant  := ode
PKGS_camera := opencv4 apriltag osmesa
PKGS_ALL    := $(PKGS_BASE) ode opencv4 apriltag osmesa eigen3 check

# Dependencies' headers are system headers: our warnings must not fire in them.
pkg_cflags = $(shell pkg-config --cflags $(1) 2>/dev/null | sed -e 's/-I/-isystem /g')
pkg_libs   = $(shell pkg-config --libs $(1) 2>/dev/null)

WARN     := -Wall -Wextra -Werror -Wshadow -Wpointer-arith -Wformat=2 -Wundef -Wvla
CWARN    := $(WARN) -Wstrict-prototypes -Wmissing-prototypes -Wold-style-definition
CPPFLAGS += -I. -I$(BUILD)/gen/c -D_GNU_SOURCE -MMD -MP
CFLAGS   += -std=c11 $(OPT) $(CWARN) $(SANFLAGS) $(call pkg_cflags,$(PKGS_ALL))
CXXFLAGS += -std=c++17 $(OPT) $(WARN) $(SANFLAGS) $(call pkg_cflags,$(PKGS_ALL))
# lcm-gen output warns under strict flags: it gets its own, quieter ones.
GENFLAGS := -std=c11 $(OPT) -w $(SANFLAGS) -include tools/lcmgen-calloc.h $(call pkg_cflags,lcm glib-2.0)
LDFLAGS  += $(SANFLAGS)
# OpenCV: only the modules used (calib3d: PnP and undistortion in camera/;
# imgcodecs, imgproc: PNG/JPEG and drawing in camera/ and tools/plot.cpp),
# not the ~50 libraries `pkg-config --libs opencv4` names.
OPENCV_LIBS := -lopencv_calib3d -lopencv_imgcodecs -lopencv_imgproc -lopencv_core
LIBS_ALL := $(call pkg_libs,$(filter-out opencv4,$(PKGS_ALL))) $(OPENCV_LIBS) -lm -lpthread

# ---- generated LCM types ----------------------------------------------------
# lcm-gen C per type, plus the node library's typed descriptors
# (hil_msgtypes.h/.c by tools/gen-msgtypes.sh: HIL_MSG(T) -> &hil_msgtype_T).
LCM_SRC   := $(wildcard lcmtypes/*.lcm)
GEN_C     := $(patsubst lcmtypes/%.lcm,$(BUILD)/gen/c/hil_%.c,$(LCM_SRC))
MSGTYPES_C := $(BUILD)/gen/c/hil_msgtypes.c
MSGTYPES_H := $(BUILD)/gen/c/hil/hil_msgtypes.h
GEN_O     := $(GEN_C:.c=.o) $(MSGTYPES_C:.c=.o)
TYPES_LIB := $(BUILD)/lib/libhiltypes.a
TYPES_JAR := $(BUILD)/share/java/hil_types.jar
STAMP_C   := $(BUILD)/gen/c/.stamp

$(STAMP_C): $(LCM_SRC) tools/gen-msgtypes.sh
	@mkdir -p $(BUILD)/gen/c/hil
	lcm-gen -c --c-cpath $(BUILD)/gen/c --c-hpath $(BUILD)/gen/c/hil --cinclude hil $(LCM_SRC)
	tools/gen-msgtypes.sh $(MSGTYPES_H) $(MSGTYPES_C) $(LCM_SRC)
	@touch $@
$(GEN_C) $(MSGTYPES_C) $(MSGTYPES_H): $(STAMP_C) ;
# (and on the stamp: the descriptors hold sizeof of every type, which changes
# when a type gains a field while hil_msgtypes.c itself stays the same)
$(BUILD)/gen/c/hil_msgtypes.o: $(MSGTYPES_C) common/hil_node.h $(STAMP_C)
	$(CC) $(GENFLAGS) -I. -I$(BUILD)/gen/c -c $< -o $@
$(BUILD)/gen/c/%.o: $(BUILD)/gen/c/%.c tools/lcmgen-calloc.h
	$(CC) $(GENFLAGS) -I$(BUILD)/gen/c -c $< -o $@
$(TYPES_LIB): $(GEN_O)
	@mkdir -p $(@D)
	ar rcs $@ $^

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

# ---- project code -------------------------------------------------------------
# Every object depends on the generated headers existing.
define module_rules
$(1)_SRC  := $$(filter-out $(1)/main_%,$$(wildcard $(1)/*.c $(1)/*.cpp))
$(1)_OBJ  := $$(patsubst %,$(BUILD)/obj/%.o,$$(basename $$($(1)_SRC)))
$(1)_MAIN := $$(wildcard $(1)/main_*.c $(1)/main_*.cpp)
$(1)_LIB  := $$(if $$($(1)_SRC),$(BUILD)/lib/lib$(1).a)
$$($(1)_LIB): $$($(1)_OBJ)
	@mkdir -p $$(@D)
	ar rcs $$@ $$^
endef
$(foreach m,$(MODULES),$(eval $(call module_rules,$(m))))

ALL_LIBS := $(foreach m,$(filter-out common,$(MODULES)),$($(m)_LIB)) $(common_LIB) $(TYPES_LIB)
LINK_LIBS = -Wl,--start-group $(ALL_LIBS) -Wl,--end-group $(LIBS_ALL)

BINS := $(foreach m,$(MODULES),$(foreach f,$($(m)_MAIN),$(BUILD)/bin/hil-$(patsubst main_%,%,$(basename $(notdir $(f))))))

# An executable links its own module's library, those its module names in
# USES_<module>, common and the types (tests and benchmarks link them all).
USES_controller := estimator
bin_libs = $(foreach u,$(1) $(USES_$(1)),$($(u)_LIB)) $(common_LIB) $(TYPES_LIB)
define bin_rule
$(BUILD)/bin/hil-$(patsubst main_%,%,$(basename $(notdir $(2)))): $(BUILD)/obj/$(basename $(2)).o $(call bin_libs,$(1))
	@mkdir -p $$(@D)
	$(CXX) $(LDFLAGS) $$< -Wl,--start-group $(call bin_libs,$(1)) -Wl,--end-group $(LIBS_ALL) -o $$@
endef
$(foreach m,$(MODULES),$(foreach f,$($(m)_MAIN),$(eval $(call bin_rule,$(m),$(f)))))

$(BUILD)/obj/%.o: %.c $(STAMP_C)
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@
$(BUILD)/obj/%.o: %.cpp $(STAMP_C)
	@mkdir -p $(@D)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) -c $< -o $@

TEST_SRC  := $(wildcard tests/test_*.c)
TESTS     := $(patsubst tests/%.c,$(BUILD)/tests/%,$(TEST_SRC))
BENCH_SRC := $(wildcard bench/bench_*.c)
BENCHES   := $(patsubst bench/%.c,$(BUILD)/bench/%,$(BENCH_SRC))

$(BUILD)/tests/%: $(BUILD)/obj/tests/%.o $(ALL_LIBS)
	@mkdir -p $(@D)
	$(CXX) $(LDFLAGS) $< $(LINK_LIBS) -o $@
$(BUILD)/bench/%: $(BUILD)/obj/bench/%.o $(ALL_LIBS)
	@mkdir -p $(@D)
	$(CXX) $(LDFLAGS) $< $(LINK_LIBS) -o $@

# ---- targets -------------------------------------------------------------------
.PHONY: all check bench run deps clean format types-java types-python
.DEFAULT_GOAL := all

# The entry points first make sure the Debian packages are there (installing
# them when root), then run themselves again, so that the pkg-config flags are
# read after the install and nothing compiles before it.
ENTRY_GOALS := all check bench run
ifneq ($(HIL_DEPS_CHECKED),1)
$(ENTRY_GOALS):
	@tools/deps.sh ensure
	@$(MAKE) --no-print-directory HIL_DEPS_CHECKED=1 $@
else
all: $(BINS) $(TYPES_JAR) $(BUILD)/gen/python/.stamp

# Tests run one binary at a time so that their LCM traffic and timing stay
# apart; each prints Check's summary line. HIL_BIN lets them find the
# executables they launch.
check: all $(TESTS)
	@tools/run-tests.sh $(BUILD) $(TESTS)

bench: all $(BENCHES)
	@set -e; for b in $(BENCHES); do echo "== $$b"; HIL_BIN=$(BUILD)/bin HIL_ROOT=$(CURDIR) $$b; done

run: all
	@tools/run-default.sh $(BUILD)
endif

types-java: $(TYPES_JAR)
types-python: $(BUILD)/gen/python/.stamp

# Install the Debian packages (idempotent; needs root, says so otherwise).
deps:
	@tools/deps.sh install

format:
	clang-format -i $(foreach m,$(MODULES) tests bench,$(wildcard $(m)/*.c $(m)/*.cpp $(m)/*.h))

clean:
	rm -rf build

-include $(shell find $(BUILD)/obj -name '*.d' 2>/dev/null)
