# Regenerative brake controller: build, tables, tests, demo, bench.
# `make demo` and `make test` do their own set-up on a fresh Debian 12 machine
# (Debian packages, a Python venv in build/, Unity from its pinned wheel).

BUILD      ?= build
VENV       := $(BUILD)/venv
PY         := $(VENV)/bin/python3
SYS_PY     ?= /usr/bin/python3
CC         ?= gcc
UNITY_DIR  ?= $(BUILD)/unity

CSTD   := -std=c11
WARN   := -Wall -Wextra -Werror -Wconversion -Wsign-conversion -Wshadow -Wstrict-prototypes
OPT_host := -O2 -g
OPT_asan := -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all
LDFLAGS_host :=
LDFLAGS_asan := -fsanitize=address,undefined

# Each layer gets only the include paths it may use (DESIGN §2): a wrong
# include in firmware/ fails to build.
FW_INC   := -Ifirmware -Ihal -Itables/generated
HOST_INC := -Ifirmware -Ihal -Ihost_sim -Itables/generated
TEST_INC := $(HOST_INC) -Itests/fakes -I$(UNITY_DIR) -DUNITY_INCLUDE_DOUBLE

# One source list for the controller, whatever the target.
FW_SRCS        := $(sort $(wildcard firmware/*.c))
GEN_CALIB_SRCS := $(sort $(filter-out tables/generated/calib_fields.c,$(wildcard tables/generated/calib_*.c)))
GEN_HOST_SRCS  := $(sort $(filter-out $(GEN_CALIB_SRCS),$(wildcard tables/generated/*.c)))
HOST_LIB_SRCS  := $(sort $(filter-out %_main.c,$(wildcard host_sim/*.c)))
FAKE_SRCS      := $(sort $(wildcard tests/fakes/*.c))
FW_TEST_SRCS   := $(sort $(wildcard tests/firmware/test_*.c))
SIM_TEST_SRCS  := $(sort $(wildcard tests/sim/test_*.c))
UNITY_SRC      := $(UNITY_DIR)/unity.c

fw_like = $(filter firmware/% $(GEN_CALIB_SRCS),$(1))
inc_for = $(if $(call fw_like,$(1)),$(FW_INC),$(if $(filter tests/%,$(1)),$(TEST_INC),$(HOST_INC)))

obj = $(patsubst %.c,$(BUILD)/$(1)/obj/%.o,$(2))

.DEFAULT_GOAL := all
# Keep every object: they are intermediate files of the pattern chains.
.SECONDARY:
.PHONY: all setup apt venv unity tables tables-check test test-build demo bench clean distclean help fp-check

help:
	@echo "make            build build/host/sil and build/host/bench"
	@echo "make demo       Table 4 cases + UDDS, side by side with the paper, plots in $(BUILD)/demo"
	@echo "make test       every test (Unity unit + SIL, sanitizers, pytest, tables-check, no-FP check)"
	@echo "make bench      controller step cost and SIL speed on UDDS"
	@echo "make tables     regenerate tables/generated from tables/*.toml"
	@echo "make tables-check  fail if tables/generated is stale"
	@echo "make setup      install Debian packages, the venv and Unity (done by demo/test)"

# ---------------------------------------------------------------- set-up
APT_PKGS := build-essential python3 python3-venv python3-pip ca-certificates

$(BUILD)/.apt-stamp: tools/setup/install_debs.sh
	@mkdir -p $(BUILD)
	@sh tools/setup/install_debs.sh $(APT_PKGS)
	@touch $@

$(VENV)/.stamp: requirements.txt $(BUILD)/.apt-stamp
	@echo "venv: $(VENV) from requirements.txt"
	@rm -rf $(VENV)
	@$(SYS_PY) -m venv $(VENV)
	@$(VENV)/bin/pip install --quiet --disable-pip-version-check --no-input -r requirements.txt
	@touch $@

$(BUILD)/unity/unity.c: tools/setup/fetch_unity.py $(VENV)/.stamp
	@$(PY) tools/setup/fetch_unity.py --dest $(BUILD)/unity --download-dir $(BUILD)/dl

apt: $(BUILD)/.apt-stamp
venv: $(VENV)/.stamp
unity: $(UNITY_SRC)
setup: apt venv unity

# ---------------------------------------------------------------- tables
tables: $(VENV)/.stamp
	$(PY) tools/gen_tables.py

tables-check: $(VENV)/.stamp
	$(PY) tools/gen_tables.py --check

# ---------------------------------------------------------------- objects
define variant_rules
$(BUILD)/$(1)/obj/%.o: %.c
	@mkdir -p $$(@D)
	$$(CC) $$(CSTD) $$(WARN) $$(OPT_$(1)) $$(call inc_for,$$<) -DBRAKE_SOURCE_DIR='"$$(CURDIR)"' -MMD -MP -c $$< -o $$@

$(BUILD)/$(1)/unity/unity.o: $$(UNITY_SRC)
	@mkdir -p $$(@D)
	$$(CC) $$(CSTD) $$(WARN) $$(OPT_$(1)) -DUNITY_INCLUDE_DOUBLE -I$$(UNITY_DIR) -c $$< -o $$@

$(BUILD)/$(1)/test/firmware/%: $(BUILD)/$(1)/obj/tests/firmware/%.o $(call obj,$(1),$(FW_SRCS) $(FAKE_SRCS)) $(BUILD)/$(1)/unity/unity.o
	@mkdir -p $$(@D)
	$$(CC) $$(LDFLAGS_$(1)) $$^ -o $$@

$(BUILD)/$(1)/test/sim/%: $(BUILD)/$(1)/obj/tests/sim/%.o $(call obj,$(1),$(FW_SRCS) $(GEN_CALIB_SRCS) $(GEN_HOST_SRCS) $(HOST_LIB_SRCS) $(FAKE_SRCS)) $(BUILD)/$(1)/unity/unity.o
	@mkdir -p $$(@D)
	$$(CC) $$(LDFLAGS_$(1)) $$^ -lm -o $$@
endef
$(eval $(call variant_rules,host))
$(eval $(call variant_rules,asan))

# tests/ objects need Unity's header to exist first
$(BUILD)/host/obj/tests/%.o $(BUILD)/asan/obj/tests/%.o: | $(UNITY_SRC)

HOST_OBJS := $(call obj,host,$(FW_SRCS) $(GEN_CALIB_SRCS) $(GEN_HOST_SRCS) $(HOST_LIB_SRCS))

$(BUILD)/host/sil: $(BUILD)/host/obj/host_sim/sil_main.o $(HOST_OBJS)
	$(CC) $^ -lm -o $@

$(BUILD)/host/bench: $(BUILD)/host/obj/host_sim/bench_main.o $(HOST_OBJS)
	$(CC) $^ -lm -o $@

HAL_LINUX_OBJS := $(call obj,host,$(wildcard hal/linux/*.c))

all: $(BUILD)/.apt-stamp $(BUILD)/host/sil $(BUILD)/host/bench $(HAL_LINUX_OBJS)

FW_TEST_BINS  := $(foreach v,host asan,$(patsubst tests/firmware/%.c,$(BUILD)/$(v)/test/firmware/%,$(FW_TEST_SRCS)))
SIM_TEST_BINS := $(foreach v,host asan,$(patsubst tests/sim/%.c,$(BUILD)/$(v)/test/sim/%,$(SIM_TEST_SRCS)))

# Firmware must stay integer-only: compile it once more with the x86 FPU and
# SSE registers forbidden, so any float or double arithmetic fails to build.
FP_CHECK_OBJS := $(patsubst %.c,$(BUILD)/fpcheck/%.o,$(FW_SRCS) $(GEN_CALIB_SRCS))
$(BUILD)/fpcheck/%.o: %.c
	@mkdir -p $(@D)
	@$(CC) $(CSTD) $(WARN) -O2 -mgeneral-regs-only $(FW_INC) -c $< -o $@
fp-check: $(FP_CHECK_OBJS)

test-build: setup all $(FW_TEST_BINS) $(SIM_TEST_BINS) $(FP_CHECK_OBJS)

test: test-build
	@$(PY) tools/run_tests.py --build $(BUILD) --python $(PY)

# ---------------------------------------------------------------- demo, bench
demo: setup all
	@$(PY) tools/demo.py --sil $(BUILD)/host/sil --out $(BUILD)/demo

bench: setup $(BUILD)/host/bench
	@$(BUILD)/host/bench

clean:
	rm -rf $(BUILD)/host $(BUILD)/asan $(BUILD)/fpcheck $(BUILD)/demo $(BUILD)/test-results

distclean:
	rm -rf $(BUILD)

-include $(shell find $(BUILD)/host/obj $(BUILD)/asan/obj -name '*.d' 2>/dev/null)
