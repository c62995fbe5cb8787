# Regenerative brake controller: build, tables, tests, demo, bench.
# `make demo` and `make test` do their own set-up on a fresh Debian 12 machine
# (Debian packages, a Python venv in build/, Unity from its pinned wheel).

BUILD      ?= build
VENV       := $(BUILD)/venv
PY         := $(VENV)/bin/python3
SYS_PY     ?= /usr/bin/python3
CC         ?= gcc

# Quiet build: one short line per step; `make V=1` prints the full commands.
V ?= 0
ifeq ($(V),1)
step =
else
step = @printf '  %-8s %s\n' '$(1)' '$(2)';
endif
UNITY_DIR  ?= $(BUILD)/unity

CSTD   := -std=c11
WARN   := -Wall -Wextra -Werror -Wconversion -Wsign-conversion -Wshadow -Wstrict-prototypes
# Host objects carry both machine code and GCC's LTO form (-ffat-lto-objects):
# every link works as before, and sil and bench link with LTO (HOST_LTO_LINK)
# so the controller's small fixed-point helpers inline into the SIL's loop.
OPT_host_base := -O2 -g -flto=auto -ffat-lto-objects
# Profile-guided optimisation of the host build (PGO=0 turns it off): the SIL
# is built once instrumented ($(BUILD)/pgogen, -fprofile-generate), run on a
# training set that leaves out UDDS, the bench's headline cycle (PGO_TRAIN
# below), and every host object is then compiled with that profile. The
# results are the same bit for bit (no floating-point option changes); the
# code is laid out and inlined for the paths the runs take. Objects the
# training does not reach keep -O2's speed (-fprofile-partial-training).
PGO ?= 1
PGO_STAMP := $(BUILD)/pgo/.trained
# The instrumented objects name their auxiliary files after the host objects
# (-dumpdir/-dumpbase): the counts land beside them (X.gcda next to X.o), where
# the profile-use compile looks, and GCC's keys of static functions, made from
# that name, agree between the two builds.
OPT_pgogen = -O2 -g -fprofile-generate -fprofile-update=single \
             -dumpdir $(patsubst $(BUILD)/pgogen/%,$(BUILD)/host/%,$(@D))/ -dumpbase $(basename $(@F))
ifeq ($(PGO),1)
PGO_USE       := -fprofile-use -fprofile-partial-training -Wno-missing-profile
PGO_DEP_host  := $(PGO_STAMP)
else
PGO_USE       :=
PGO_DEP_host  :=
endif
OPT_host := $(OPT_host_base) $(PGO_USE)
OPT_tool := -O2 -g
HOST_LTO_LINK := -flto=auto -O2 $(PGO_USE)
OPT_asan := -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all
LDFLAGS_host :=
LDFLAGS_asan := -fsanitize=address,undefined

# Each layer gets only the include paths it may use (docs/ARCHITECTURE.md): a wrong
# include in firmware/ fails to build.
FW_INC   := -Ifirmware -Ihal -Itables/generated
HOST_INC := -Ifirmware -Ihal -Ihost_sim -Itables/generated
TEST_INC := $(HOST_INC) -Itests/fakes -I$(UNITY_DIR) -DUNITY_INCLUDE_DOUBLE

# One source list for the controller, whatever the target.
FW_SRCS        := $(sort $(wildcard firmware/*.c))
GEN_CALIB_SRCS := $(sort $(filter-out tables/generated/calib_fields.c,$(wildcard tables/generated/calib_*.c)))
GEN_HOST_SRCS  := $(sort $(filter-out $(GEN_CALIB_SRCS),$(wildcard tables/generated/*.c)))
# fv_file.c, host_random.c: the freshness file and the nonces, used by both ends of the links (hal/fv_file.h, hal/host_random.h).
HOST_LIB_SRCS  := $(sort $(filter-out %_main.c,$(wildcard host_sim/*.c))) hal/linux/fv_file.c hal/linux/host_random.c
FAKE_SRCS      := $(sort $(wildcard tests/fakes/*.c))
FW_TEST_SRCS   := $(sort $(wildcard tests/firmware/test_*.c))
SIM_TEST_SRCS  := $(sort $(wildcard tests/sim/test_*.c))
UNITY_SRC      := $(UNITY_DIR)/unity.c

fw_like = $(filter-out tables/generated/calib_fields.c,$(filter firmware/% tables/generated/calib_%,$(1)))
inc_for = $(if $(call fw_like,$(1)),$(FW_INC),$(if $(filter tests/%,$(1)),$(TEST_INC),$(HOST_INC)))

obj = $(patsubst %.c,$(BUILD)/$(1)/obj/%.o,$(2))

.DEFAULT_GOAL := all
# Keep every object: they are intermediate files of the pattern chains.
.SECONDARY:
.PHONY: all setup apt venv unity tables tables-check test test-build demo bench clean distclean help fp-check

help:
	@echo "The two commands (each does its own set-up on a fresh Debian 12 machine):"
	@echo "  make demo          Table 4 cases + UDDS beside the paper's figures, plots, in $(BUILD)/demo"
	@echo "  make test          every test (tools/run_tests.py); ends with 'N passed, N failed'"
	@echo "Build:"
	@echo "  make / make all    $(BUILD)/host/sil, $(BUILD)/host/bench and $(BUILD)/host/brake_ecu (profile-guided)"
	@echo "  make PGO=0 ...     the same without the profile build (quicker rebuilds while editing; same results)"
	@echo "  make lib           $(BUILD)/host/libbrakesim.so (the sil CLI in-process: brakesim.run, sweeps)"
	@echo "  make test-build    everything make test runs, without running it"
	@echo "  make fp-check      compile firmware/ with FPU/SSE registers forbidden (integer-only check)"
	@echo "Set-up (done by demo and test when needed):"
	@echo "  make setup         apt + venv + unity"
	@echo "  make apt           base Debian packages (build-essential, python3-venv, ...)"
	@echo "  make venv          Python venv $(VENV) from requirements.txt"
	@echo "  make unity         Unity from its pinned wheel into $(BUILD)/unity"
	@echo "  make link-apt      Debian liblcm-dev + liblcm-bin (LCM link)"
	@echo "  make canlink-plugin python-can interface lcm (the SIL's LCM link) into the venv; part of setup"
	@echo "  make vcan-apt      Debian kernel, qemu-system-x86, busybox-static, can-utils (vcan VM)"
	@echo "  make target-apt    Debian arm-none-eabi toolchain + qemu-system-arm (Cortex-M4)"
	@echo "  make hard-apt      Debian clang-14, llvm-14, cppcheck, lcov (fuzz, MISRA, coverage)"
	@echo "Calibration:"
	@echo "  make tables        regenerate tables/generated from tables/*.toml"
	@echo "  make tables-check  fail if tables/generated is stale (part of make test)"
	@echo "  make a2l           the A2Ls of build/host/brake_ecu and the VCU image (calibration tools over XCP)"
	@echo "Cortex-M4 target:"
	@echo "  make target        VCU image vcu.elf/.hex/.bin + vcu_cal.bin, pil.elf, cmac_pil.elf in $(BUILD)/cortexm"
	@echo "                     (VEHICLE=NAME: the calibration tables/NAME.toml in its sector; default ma2020)"
	@echo "  make pil           processor-in-the-loop in qemu, bitwise against the host, every strategy"
	@echo "  make target-report make pil, then flash, RAM, stack, float-helper and instruction budgets"
	@echo "  make cmac-pil      the firmware's AES-128 CMAC in qemu against Python cryptography and the host"
	@echo "  make flash         write vcu.bin and vcu_cal.bin with st-flash, else openocd (ST-LINK; not run in CI)"
	@echo "  make flash-cal     write only the calibration sector vcu_cal.bin (VEHICLE=NAME, default ma2020)"
	@echo "Links:"
	@echo "  make test-vcan     the vcan link inside a qemu Linux VM (equivalence, outside readers, faults)"
	@echo "Measurements (write docs/ or $(BUILD)/):"
	@echo "  make results       every strategy on both vehicles and three cycles, into docs/RESULTS.md"
	@echo "  make abs-stops     full-pedal ABS stops and split mu, into docs/RESULTS.md"
	@echo "  make fault-matrix  every injectable failure mode of the safety concept on four scenarios, into docs/FAULT_MATRIX.md"
	@echo "  make safety-doc    docs/SAFETY.md's tables from docs/safety/failure_modes.toml and firmware/diag.*"
	@echo "  make maps          loss, CVT and optimal-split maps of the second paper in $(BUILD)/maps"
	@echo "  make sweep         a scenario sweep on Dask (SWEEP_SPEC=tools/sweeps/X.toml; tools/sweep.py) in $(BUILD)/sweeps"
	@echo "  make robustness    the 10 000-stop robustness study into docs/ROBUSTNESS.md (~130 s of CPU, 2 workers)"
	@echo "  make bench         controller step cost, SIL speed (whole sil process per cycle and vehicle), link latency (LCM, vcan in the VM; ~9 min)"
	@echo "Hardening:"
	@echo "  make fuzz-build    libFuzzer targets and their generated seed corpora in $(BUILD)/fuzz"
	@echo "  make fuzz-smoke    200 000 executions per fuzz target (part of make test)"
	@echo "  make fuzz          10 000 000 executions per fuzz target (~45 min)"
	@echo "  make fuzz-dt1      the CAN fuzz target with ticks at least 1 us apart, 10 000 000 executions"
	@echo "  make misra         cppcheck MISRA C:2012; fails on a finding not in tools/misra_deviations.txt"
	@echo "  make mutation      every firmware mutant of tests/mutants.toml must fail the tests (results in $(BUILD)/mutation)"
	@echo "  make coverage-build  Unity + SIL tests built with gcc --coverage in $(BUILD)/cov"
	@echo "  make coverage      run them; lcov report in $(BUILD)/coverage (>= 95 % lines, 90 % branches)"
	@echo "Cleaning:"
	@echo "  make clean         remove build outputs, keep the venv, Unity and downloads"
	@echo "  make clean-cortexm remove $(BUILD)/cortexm only"
	@echo "  make clean-hardening  remove fuzz objects and binaries, coverage and MISRA outputs"
	@echo "  make distclean     remove the whole $(BUILD)/"
	@echo "  make help          this text"
	@echo "Any target with V=1 prints the full compiler and tool commands (default: one short line per step)."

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

# python-can's "lcm" interface (tools/canlink/pycan_lcm.py) needs an installed distribution for
# its can.interface entry point: tools/canlink staged with lcm/brake_link.lcm and installed into
# the venv (built by tools/setup/canlink_wheel.py: the venv has no wheel package). A stamp of its
# own, after the venv's: a change here never rebuilds the venv.
CANLINK_PLUGIN_SRCS := $(sort $(wildcard tools/canlink/*.py)) tools/canlink/pyproject.toml lcm/brake_link.lcm \
                       tools/setup/canlink_wheel.py
$(VENV)/.canlink-plugin-stamp: $(VENV)/.stamp $(CANLINK_PLUGIN_SRCS)
	@echo "canlink-plugin: python-can interface lcm into $(VENV)"
	@rm -rf $(BUILD)/canlink-plugin && mkdir -p $(BUILD)/canlink-plugin/canlink
	@cp tools/canlink/*.py lcm/brake_link.lcm $(BUILD)/canlink-plugin/canlink/
	@cp tools/canlink/pyproject.toml tools/setup/canlink_wheel.py $(BUILD)/canlink-plugin/
	@$(VENV)/bin/pip install --quiet --disable-pip-version-check --no-input --no-deps --no-build-isolation \
	    --no-index $(BUILD)/canlink-plugin
	@touch $@

apt: $(BUILD)/.apt-stamp
venv: $(VENV)/.stamp
.PHONY: canlink-plugin
canlink-plugin: $(VENV)/.canlink-plugin-stamp
setup: canlink-plugin
unity: $(UNITY_SRC)
setup: apt venv unity

# ---------------------------------------------------------------- tables
# The generator runs the firmware's own calib_check on every calibration it
# compiles (build/host/calib_check_tool), so it needs that tool built first.
CALIB_CHECK_TOOL := $(BUILD)/host/calib_check_tool
GEN_TABLES_ARGS  := --calib-check-tool $(CALIB_CHECK_TOOL)
tables: $(VENV)/.stamp $(CALIB_CHECK_TOOL)
	$(call step,GEN,$@)$(PY) tools/gen_tables.py $(GEN_TABLES_ARGS)

tables-check: $(VENV)/.stamp $(CALIB_CHECK_TOOL)
	$(call step,GEN,$@)$(PY) tools/gen_tables.py --check $(GEN_TABLES_ARGS)

# An edited tables/*.toml (or generator, or struct header) regenerates
# tables/generated/ through ordinary dependencies: every generated file
# depends on one stamp, remade by one generator run, which rewrites only the
# files whose text changed (so only their objects are rebuilt).
TABLES_STAMP := $(BUILD)/tables.stamp
TABLES_DEPS  := $(wildcard tables/*.toml) tools/gen_tables.py $(wildcard tools/brakecal/*.py) \
                firmware/brake_calib.h host_sim/plant_params.h $(CALIB_CHECK_TOOL)
# The generator needs only Python's standard library (3.11: tomllib), so a
# plain `make` runs it with the system Python and needs no venv.
$(TABLES_STAMP): $(TABLES_DEPS)
	$(call step,GEN,tables/generated)$(SYS_PY) tools/gen_tables.py $(GEN_TABLES_ARGS) >/dev/null
	@touch $@
# The generated files: those there and those every source names (file
# name = vehicle name, which the generator checks).
TABLES_NAMES := $(basename $(notdir $(wildcard tables/*.toml)))
TABLES_GEN   := $(sort $(wildcard tables/generated/*.c tables/generated/*.h) \
                  $(foreach n,$(TABLES_NAMES),$(foreach k,calib plant,tables/generated/$(k)_$(n).c tables/generated/$(k)_$(n).h)) \
                  $(foreach f,vehicles calib_fields,tables/generated/$(f).c tables/generated/$(f).h))
$(TABLES_GEN): $(TABLES_STAMP) ;

# ---------------------------------------------------------------- objects
define variant_rules
$(BUILD)/$(1)/obj/%.o: %.c $$(PGO_DEP_$(1))
	@mkdir -p $$(@D)
	$$(call step,CC,$$@)$$(CC) $$(CSTD) $$(WARN) $$(OPT_$(1)) $$(call inc_for,$$<) -MMD -MP -c $$< -o $$@

$(BUILD)/$(1)/unity/unity.o: $$(UNITY_SRC)
	@mkdir -p $$(@D)
	$$(call step,CC,$$@)$$(CC) $$(CSTD) $$(WARN) $$(OPT_$(1)) -DUNITY_INCLUDE_DOUBLE -I$$(UNITY_DIR) -c $$< -o $$@

$(BUILD)/$(1)/test/firmware/%: $(BUILD)/$(1)/obj/tests/firmware/%.o $(call obj,$(1),$(FW_SRCS) $(FAKE_SRCS)) $(BUILD)/$(1)/unity/unity.o
	@mkdir -p $$(@D)
	$$(call step,LD,$$@)$$(CC) $$(LDFLAGS_$(1)) $$^ -o $$@

$(BUILD)/$(1)/test/sim/%: $(BUILD)/$(1)/obj/tests/sim/%.o $(call obj,$(1),$(FW_SRCS) $(GEN_CALIB_SRCS) $(GEN_HOST_SRCS) $(HOST_LIB_SRCS) $(FAKE_SRCS)) $(BUILD)/$(1)/unity/unity.o
	@mkdir -p $$(@D)
	$$(call step,LD,$$@)$$(CC) $$(LDFLAGS_$(1)) $$^ -lm -o $$@
endef
$(eval $(call variant_rules,host))
$(eval $(call variant_rules,asan))
$(eval $(call variant_rules,pgogen))
$(eval $(call variant_rules,tool))

# tests/ objects need Unity's header to exist first. Named explicitly: a
# pattern rule without a recipe adds no prerequisite to another pattern rule,
# so make -j could compile a test before Unity was fetched.
TEST_OBJ_SRCS := $(FW_TEST_SRCS) $(SIM_TEST_SRCS) $(sort $(wildcard tests/sim/*.c tests/fakes/*.c tests/fuzz/*.c))
$(foreach v,host asan cov,$(call obj,$(v),$(TEST_OBJ_SRCS))): | $(UNITY_SRC)

# The application loop's test: firmware/app/ on the fake HAL of tests/fakes/ (every variant).
APP_TEST_VARIANTS := host asan cov
$(foreach v,$(APP_TEST_VARIANTS),$(BUILD)/$(v)/obj/tests/firmware/test_app.o): TEST_INC += -Ifirmware/app
$(foreach v,$(APP_TEST_VARIANTS),$(BUILD)/$(v)/test/firmware/test_app): $(BUILD)/%/test/firmware/test_app: $(BUILD)/%/obj/firmware/app/app.o

# The XCP slave's test also covers the application's service of it and the VCU's XCP on CAN framing.
$(foreach v,$(APP_TEST_VARIANTS),$(BUILD)/$(v)/obj/tests/firmware/test_xcp.o): TEST_INC += -Ihal/cortexm -Ifirmware/app
$(foreach v,$(APP_TEST_VARIANTS),$(BUILD)/$(v)/test/firmware/test_xcp): $(BUILD)/%/test/firmware/test_xcp: $(BUILD)/%/obj/hal/cortexm/xcp_can.o \
    $(BUILD)/%/obj/firmware/app/app.o

# hal/linux/can_raw.c's bounded send, on a socket pair (no CAN interface needed).
$(foreach v,$(APP_TEST_VARIANTS),$(BUILD)/$(v)/test/sim/test_can_raw): $(BUILD)/%/test/sim/test_can_raw: $(BUILD)/%/obj/hal/linux/can_raw.o

HOST_OBJS := $(call obj,host,$(FW_SRCS) $(GEN_CALIB_SRCS) $(GEN_HOST_SRCS) $(HOST_LIB_SRCS))

$(BUILD)/host/sil: $(BUILD)/host/obj/host_sim/sil_main.o $(HOST_OBJS)
	$(call step,LD,$@)$(CC) $(HOST_LTO_LINK) $^ -lm $(SIL_LDLIBS) -o $@

$(BUILD)/host/bench: $(BUILD)/host/obj/host_sim/bench_main.o $(HOST_OBJS)
	$(call step,LD,$@)$(CC) $(HOST_LTO_LINK) $^ -lm -o $@

HAL_LINUX_OBJS := $(call obj,host,$(wildcard hal/linux/*.c))

all: $(BUILD)/.apt-stamp $(BUILD)/host/sil $(BUILD)/host/bench $(HAL_LINUX_OBJS)

FW_TEST_BINS  := $(foreach v,host asan,$(patsubst tests/firmware/%.c,$(BUILD)/$(v)/test/firmware/%,$(FW_TEST_SRCS)))
SIM_TEST_BINS := $(foreach v,host asan,$(patsubst tests/sim/%.c,$(BUILD)/$(v)/test/sim/%,$(SIM_TEST_SRCS)))

# Firmware must stay integer-only: compile it once more with the x86 FPU and
# SSE registers forbidden, so any float or double arithmetic fails to build.
FP_CHECK_OBJS := $(patsubst %.c,$(BUILD)/fpcheck/%.o,$(FW_SRCS) $(sort $(wildcard firmware/app/*.c)) $(GEN_CALIB_SRCS))
$(BUILD)/fpcheck/%.o: %.c
	@mkdir -p $(@D)
	@$(CC) $(CSTD) $(WARN) -O2 -mgeneral-regs-only $(FW_INC) -c $< -o $@
fp-check: $(FP_CHECK_OBJS)

test-build: setup all $(FW_TEST_BINS) $(SIM_TEST_BINS) $(FP_CHECK_OBJS)

# make test builds with one job per core (JOBS) once the set-up is done: the
# Debian packages of every part first, one apt-get at a time, then the build.
JOBS       ?= $(shell nproc 2>/dev/null || echo 1)
APT_STAMPS := $(BUILD)/.apt-stamp $(BUILD)/.link-apt-stamp $(BUILD)/.tgt-apt-stamp $(BUILD)/.vcan-apt-stamp \
              $(BUILD)/.hard-apt-stamp
test:
	@$(MAKE) --no-print-directory setup $(APT_STAMPS)
	@$(MAKE) --no-print-directory -j$(JOBS) test-build
	@$(PY) tools/run_tests.py --build $(BUILD) --python $(PY)

# ---------------------------------------------------------------- demo, bench
demo: setup all
	@$(PY) tools/demo.py --sil $(BUILD)/host/sil --out $(BUILD)/demo

# cyclictest (Debian rt-tests) measures the host's own real-time floor beside the link bench.
BENCH_APT_PKGS := rt-tests
$(BUILD)/.bench-apt-stamp: tools/setup/install_debs.sh
	@mkdir -p $(BUILD)
	@sh tools/setup/install_debs.sh $(BENCH_APT_PKGS)
	@touch $@

bench: setup $(BUILD)/host/bench $(BUILD)/host/sil $(BUILD)/host/brake_ecu $(BUILD)/.vcan-apt-stamp \
       $(BUILD)/.bench-apt-stamp
	@$(BUILD)/host/bench
	@$(PY) tools/link_bench.py --sil $(BUILD)/host/sil --bench $(BUILD)/host/bench --vm --vm-out $(BUILD)/bench/vcan \
	    --json $(BUILD)/bench/links.json

# Results table (both vehicles, three cycles, every strategy and
# hydraulic variant) into build/results and docs/RESULTS.md.
.PHONY: results
# Full-pedal stops with ABS: block in docs/RESULTS.md.
.PHONY: abs-stops
abs-stops: setup all
	@$(PY) tools/abs_stops.py --sil $(BUILD)/host/sil --out $(BUILD)/abs_stops --doc docs/RESULTS.md

# Safety concept tables (hazards, failure modes, diagnostics) of docs/SAFETY.md
# from docs/safety/failure_modes.toml and the firmware's diagnostics table; also
# rewrites docs/FAULT_MATRIX.md's diagnostics table (no SIL run for either).
.PHONY: safety-doc
safety-doc: $(VENV)/.stamp
	@$(PY) tools/fault_matrix.py --table-only --doc docs/FAULT_MATRIX.md
	@$(PY) tools/safety_doc.py --doc docs/SAFETY.md

# Fault matrix of the diagnostics table: docs/FAULT_MATRIX.md.
.PHONY: fault-matrix
fault-matrix: setup all
	@$(PY) tools/fault_matrix.py --sil $(BUILD)/host/sil --out $(BUILD)/fault_matrix --doc docs/FAULT_MATRIX.md

results: setup all
	@$(PY) tools/results.py --sil $(BUILD)/host/sil --out $(BUILD)/results --doc docs/RESULTS.md

# Efficiency, CVT-ratio and optimal-split maps of the second paper (PNG + JSON).
.PHONY: maps
maps: $(VENV)/.stamp
	@$(PY) tools/effmaps.py --out $(BUILD)/maps

clean:
	$(call step,RM,$(BUILD)/host $(BUILD)/asan $(BUILD)/pgogen $(BUILD)/pgo $(BUILD)/tool $(BUILD)/fpcheck $(BUILD)/demo $(BUILD)/test-results)rm -rf $(BUILD)/host $(BUILD)/asan $(BUILD)/pgogen $(BUILD)/pgo $(BUILD)/tool $(BUILD)/fpcheck $(BUILD)/demo $(BUILD)/test-results

distclean:
	$(call step,RM,$(BUILD))rm -rf $(BUILD)

# ---- Cortex-M4 target: STM32F405 VCU image, qemu PIL image, budgets
# The firmware objects are FW_SRCS (+ the generated calibrations), the same
# list as the host's, compiled with the same warnings and include paths.
ARM_PREFIX   ?= arm-none-eabi-
ARM_CC       := $(ARM_PREFIX)gcc
QEMU_ARM     ?= qemu-system-arm
TGT          := $(BUILD)/cortexm
TGT_APT_PKGS := gcc-arm-none-eabi libnewlib-arm-none-eabi binutils-arm-none-eabi qemu-system-arm
TGT_ARCH     := -mcpu=cortex-m4 -mthumb -mfloat-abi=soft
TGT_CFLAGS   := $(CSTD) $(WARN) $(TGT_ARCH) -Os -g -ffunction-sections -fdata-sections -fstack-usage
TGT_LDFLAGS  := $(TGT_ARCH) --specs=nano.specs -nostartfiles -Wl,--gc-sections
# The VCU image is the one application loop (firmware/app/, FW_INC: it sees
# hal/hal.h only) linked with hal/cortexm/; the PIL image is a test program
# (tests/target/) on the same start-up and semihosting.
CORTEXM_INC  := $(FW_INC) -Ihal/cortexm
APP_SRCS     := firmware/app/app.c
VCU_APP_SRCS := $(APP_SRCS) firmware/app/vcu_main.c
VCU_HAL_SRCS := hal/cortexm/startup.c hal/cortexm/hal_stm32f4.c hal/cortexm/can_ring.c hal/cortexm/xcp_can.c
PIL_SRCS     := hal/cortexm/startup.c hal/cortexm/semihost.c tests/target/pil_io.c tests/target/pil_main.c hal/cortexm/pil_pack.c
# The VCU image's calibration: VEHICLE=NAME builds tables/NAME.toml's into
# its calibration sector (default ma2020); the code is the same for all.
VEHICLE      ?= ma2020
VCU_CALIB_SRC := tables/generated/calib_$(VEHICLE).c
VCU_OBJS     := $(patsubst %.c,$(TGT)/obj/%.o,$(FW_SRCS) $(VCU_CALIB_SRC) $(VCU_APP_SRCS) $(VCU_HAL_SRCS))
# The calibration sector's address (hal/cortexm/stm32f405.ld, sector 4).
VCU_CALIB_ADDR := 0x08010000
PIL_OBJS     := $(patsubst %.c,$(TGT)/obj/%.o,$(FW_SRCS) $(PIL_SRCS))
# The CMAC check image: the firmware's AES / CMAC objects on the PIL start-up and semihosting.
CMAC_PIL_SRCS := firmware/aes.c firmware/cmac.c firmware/secoc.c hal/cortexm/startup.c hal/cortexm/semihost.c tests/target/pil_io.c \
                 tests/target/cmac_pil_main.c
CMAC_PIL_OBJS := $(patsubst %.c,$(TGT)/obj/%.o,$(CMAC_PIL_SRCS))
.PHONY: target pil target-report flash flash-cal target-apt cmac-pil FORCE

$(BUILD)/.tgt-apt-stamp: tools/setup/install_debs.sh
	@mkdir -p $(BUILD)
	@sh tools/setup/install_debs.sh $(TGT_APT_PKGS)
	@touch $@
target-apt: $(BUILD)/.tgt-apt-stamp

$(TGT)/obj/%.o: %.c | $(BUILD)/.tgt-apt-stamp
	@mkdir -p $(@D)
	$(call step,CC,$@)$(ARM_CC) $(TGT_CFLAGS) $(if $(call fw_like,$<),$(FW_INC),$(CORTEXM_INC)) -MMD -MP -c $< -o $@

# The vehicle the last image was linked for: rewritten only when VEHICLE
# changes, so that changing it relinks.
$(TGT)/vehicle.txt: FORCE
	@mkdir -p $(@D)
	@test -f tables/$(VEHICLE).toml || { echo "VEHICLE=$(VEHICLE): no tables/$(VEHICLE).toml" \
	    "(calibrations: $(basename $(notdir $(wildcard tables/*.toml))))" >&2; exit 2; }
	@echo '$(VEHICLE)' | cmp -s - $@ || echo '$(VEHICLE)' > $@

$(TGT)/vcu.elf: $(VCU_OBJS) hal/cortexm/stm32f405.ld $(TGT)/vehicle.txt
	$(call step,LD,$@ [$(VEHICLE)])$(ARM_CC) $(TGT_LDFLAGS) -T hal/cortexm/stm32f405.ld -Wl,-Map=$(TGT)/vcu.map \
	    -Wl,--defsym=vcu_calib=calib_$(VEHICLE) $(VCU_OBJS) -o $@
	@printf '%s\n' $(VCU_OBJS:.o=.su) > $(TGT)/vcu.su.txt

# The code and the calibration sector as separate binaries (make flash-cal
# writes the second alone); vcu.hex and vcu.elf hold both.
$(TGT)/vcu.bin: $(TGT)/vcu.elf
	$(call step,OBJCOPY,$@)$(ARM_PREFIX)objcopy -O binary -R .calib $< $@
$(TGT)/vcu_cal.bin: $(TGT)/vcu.elf
	$(call step,OBJCOPY,$@)$(ARM_PREFIX)objcopy -O binary -j .calib $< $@

$(TGT)/pil.elf: $(PIL_OBJS) hal/cortexm/mps2_an386.ld
	$(call step,LD,$@)$(ARM_CC) $(TGT_LDFLAGS) -T hal/cortexm/mps2_an386.ld -Wl,-Map=$(TGT)/pil.map $(PIL_OBJS) -o $@

$(TGT)/cmac_pil.elf: $(CMAC_PIL_OBJS) hal/cortexm/mps2_an386.ld
	$(call step,LD,$@)$(ARM_CC) $(TGT_LDFLAGS) -T hal/cortexm/mps2_an386.ld -Wl,-Map=$(TGT)/cmac_pil.map $(CMAC_PIL_OBJS) -o $@

$(TGT)/%.hex: $(TGT)/%.elf
	$(call step,OBJCOPY,$@)$(ARM_PREFIX)objcopy -O ihex $< $@
$(TGT)/%.bin: $(TGT)/%.elf
	$(call step,OBJCOPY,$@)$(ARM_PREFIX)objcopy -O binary $< $@

# Host recorder of controller input vectors for PIL (host flags, + the PIL format header).
$(BUILD)/host/obj/host_sim/pil_record_main.o: host_sim/pil_record_main.c
	@mkdir -p $(@D)
	$(call step,CC,$@)$(CC) $(CSTD) $(WARN) $(OPT_host) $(HOST_INC) -Ihal/cortexm -MMD -MP -c $< -o $@
$(BUILD)/host/pil_record: $(BUILD)/host/obj/host_sim/pil_record_main.o $(BUILD)/host/obj/hal/cortexm/pil_pack.o $(HOST_OBJS)
	$(call step,LD,$@)$(CC) $^ -lm -o $@

target: $(TGT)/vcu.elf $(TGT)/vcu.hex $(TGT)/vcu.bin $(TGT)/vcu_cal.bin $(TGT)/pil.elf $(TGT)/cmac_pil.elf
	@$(ARM_PREFIX)size $(TGT)/vcu.elf $(TGT)/pil.elf $(TGT)/cmac_pil.elf

# The firmware's CMAC on the Cortex-M4 (qemu) against Python cryptography and
# the host (build/host/cmac_tool) on the cases of tests/tools/test_cmac_cross.py.
cmac-pil: $(VENV)/.stamp $(TGT)/cmac_pil.elf $(BUILD)/host/cmac_tool
	@$(PY) tools/cmac_pil.py --elf $(TGT)/cmac_pil.elf --tool $(BUILD)/host/cmac_tool --out $(TGT)/cmac_pil \
	    --qemu $(QEMU_ARM) --nm $(ARM_PREFIX)nm

pil: $(BUILD)/.apt-stamp target $(BUILD)/host/pil_record
	@$(SYS_PY) tools/pil.py --elf $(TGT)/pil.elf --recorder $(BUILD)/host/pil_record --out $(TGT)/pil \
	    --qemu $(QEMU_ARM) --nm $(ARM_PREFIX)nm

target-report: pil
	@$(SYS_PY) tools/target_report.py --elf $(TGT)/vcu.elf --pil-elf $(TGT)/pil.elf --prefix $(ARM_PREFIX) \
	    --su $$(cat $(TGT)/vcu.su.txt) --pil-results $(TGT)/pil/results.json --json $(TGT)/report.json

flash: target
	@if command -v st-flash >/dev/null 2>&1; then \
	    st-flash write $(TGT)/vcu.bin 0x08000000 && st-flash --reset write $(TGT)/vcu_cal.bin $(VCU_CALIB_ADDR); \
	elif command -v openocd >/dev/null 2>&1; then \
	    openocd -f interface/stlink.cfg -f target/stm32f4x.cfg -c "program $(TGT)/vcu.elf verify reset exit"; \
	else \
	    echo "flash: neither st-flash (Debian package stlink-tools) nor openocd (package openocd) is installed;" \
	         "install one, connect the ST-LINK and run make flash again" >&2; exit 1; \
	fi

# The calibration sector alone (VEHICLE=NAME): the code stays as flashed.
flash-cal: $(TGT)/vcu_cal.bin
	@if command -v st-flash >/dev/null 2>&1; then \
	    st-flash --reset write $(TGT)/vcu_cal.bin $(VCU_CALIB_ADDR); \
	elif command -v openocd >/dev/null 2>&1; then \
	    openocd -f interface/stlink.cfg -f target/stm32f4x.cfg \
	        -c "program $(TGT)/vcu_cal.bin $(VCU_CALIB_ADDR) verify reset exit"; \
	else \
	    echo "flash-cal: neither st-flash (Debian package stlink-tools) nor openocd (package openocd) is installed;" \
	         "install one, connect the ST-LINK and run make flash-cal again" >&2; exit 1; \
	fi

# make test runs the PIL comparison and the budget checks (tools/run_tests.py).
test-build: target $(BUILD)/host/pil_record
clean: clean-cortexm
clean-cortexm:
	$(call step,RM,$(TGT))rm -rf $(TGT)
.PHONY: clean-cortexm

-include $(shell find $(TGT)/obj -name '*.d' 2>/dev/null)
# A2L of each ECU image (tools/gen_a2l.py): addresses from the linked ELF,
# member offsets from the image's own compiler (the venv's Python: make setup).
A2L_DEPS := tools/gen_a2l.py tools/brakecal/a2l.py tables/generated/calib_fields.c firmware/brake_calib.h firmware/brake_io.h
.PHONY: a2l
$(BUILD)/host/brake_ecu.a2l: $(BUILD)/host/brake_ecu $(A2L_DEPS)
	$(call step,A2L,$@)$(PY) tools/gen_a2l.py --elf $< --symbol ecu_run --name brake_ecu --cc "$(CC)" --nm nm --out $@
$(TGT)/vcu.a2l: $(TGT)/vcu.elf $(A2L_DEPS)
	$(call step,A2L,$@)$(PY) tools/gen_a2l.py --elf $< --symbol vcu_app --name vcu --cc "$(ARM_CC) $(TGT_ARCH)" \
	    --nm $(ARM_PREFIX)nm --out $@
a2l: $(BUILD)/host/brake_ecu.a2l $(TGT)/vcu.a2l
test-build: a2l
# ---- end Cortex-M4 target

# ---- links: CAN database, LCM link, host ECU process
# dbc/brake.dbc is the bus; firmware/can_msgs.c is checked against it by
# tests/tools/test_can_dbc.py through build/host/can_msgs_tool. The LCM types
# (lcm/*.lcm) are generated by lcm-gen into $(LCM_GEN) at build time and
# compiled with relaxed sign-conversion warnings (lcm-gen's C does not pass
# them); firmware/ keeps the full set.
LINK_APT_PKGS := liblcm-dev liblcm-bin
LCM_GEN       := $(BUILD)/lcm/gen
LCM_SRCS_IDL  := $(sort $(wildcard lcm/*.lcm))
LCM_TYPES     := brakelink_can_frame_t brakelink_can_bundle_t
LCM_GEN_C     := $(patsubst %,$(LCM_GEN)/%.c,$(LCM_TYPES))
LCM_GEN_OBJS  := $(patsubst %,$(BUILD)/host/obj/lcm/%.o,$(LCM_TYPES))
LCM_WARN      := $(filter-out -Wsign-conversion -Wconversion -Wshadow,$(WARN)) -Wno-unused-parameter
# The host side's public headers are in hal/ (hal_host.h: the ECU process's
# board set-up; host_link.h: the links' wire protocol; can_raw.h: the raw CAN
# socket driver); hal/linux/ and its private hal_linux.h are its own: the plant
# side and brake_ecu's start-up never get -Ihal/linux, and hal/linux/ sees
# neither firmware/ nor host_sim/.
LINK_INC      := $(HOST_INC) -Ihost_sim/lcm -Ihost_sim/vcan -I$(LCM_GEN)
HAL_LINUX_INC := -Ihal -Ihal/linux -I$(LCM_GEN)
SIL_LDLIBS    := -llcm
SIL_LINK_OBJS := $(BUILD)/host/obj/host_sim/lcm/link_lcm.o $(LCM_GEN_OBJS) \
                 $(BUILD)/host/obj/host_sim/vcan/link_vcan.o $(BUILD)/host/obj/hal/linux/can_raw.o \
                 $(BUILD)/host/obj/hal/linux/rt_sched.o
ECU_OBJS      := $(BUILD)/host/obj/host_sim/ecu/brake_ecu_main.o $(BUILD)/host/obj/host_sim/ecu/ecu_trace.o \
                 $(call obj,host,$(APP_SRCS)) \
                 $(BUILD)/host/obj/hal/linux/hal_linux.o \
                 $(BUILD)/host/obj/hal/linux/hal_lcm.o $(BUILD)/host/obj/hal/linux/hal_socketcan.o \
                 $(BUILD)/host/obj/hal/linux/can_raw.o $(BUILD)/host/obj/hal/linux/rt_sched.o \
                 $(BUILD)/host/obj/hal/linux/hal_xcp_udp.o \
                 $(LCM_GEN_OBJS) $(HOST_OBJS)
.PHONY: link-apt

$(BUILD)/.link-apt-stamp: tools/setup/install_debs.sh
	@mkdir -p $(BUILD)
	@sh tools/setup/install_debs.sh $(LINK_APT_PKGS)
	@touch $@
link-apt: $(BUILD)/.link-apt-stamp

$(LCM_GEN)/.stamp: $(LCM_SRCS_IDL) | $(BUILD)/.link-apt-stamp
	@rm -rf $(LCM_GEN) && mkdir -p $(LCM_GEN)
	$(call step,LCMGEN,$@)lcm-gen -c --c-cpath $(LCM_GEN) --c-hpath $(LCM_GEN) $(LCM_SRCS_IDL)
	@touch $@
$(LCM_GEN_C): $(LCM_GEN)/.stamp

# Objects that see LCM, hal/linux or the link headers (the host build and the
# instrumented one the profile is trained with).
define link_obj_rules
$(BUILD)/$(1)/obj/lcm/%.o: $(LCM_GEN)/%.c $$(PGO_DEP_$(1))
	@mkdir -p $$(@D)
	$$(call step,CC,$$@)$$(CC) $$(CSTD) $$(LCM_WARN) $$(OPT_$(1)) -I$$(LCM_GEN) -c $$< -o $$@
$(BUILD)/$(1)/obj/hal/linux/%.o: hal/linux/%.c $(LCM_GEN)/.stamp $$(PGO_DEP_$(1))
	@mkdir -p $$(@D)
	$$(call step,CC,$$@)$$(CC) $$(CSTD) $$(WARN) $$(OPT_$(1)) $$(HAL_LINUX_INC) -MMD -MP -c $$< -o $$@
$(BUILD)/$(1)/obj/host_sim/lcm/%.o: host_sim/lcm/%.c $(LCM_GEN)/.stamp $$(PGO_DEP_$(1))
	@mkdir -p $$(@D)
	$$(call step,CC,$$@)$$(CC) $$(CSTD) $$(WARN) $$(OPT_$(1)) $$(LINK_INC) -MMD -MP -c $$< -o $$@
$(BUILD)/$(1)/obj/host_sim/vcan/%.o: host_sim/vcan/%.c $(LCM_GEN)/.stamp $$(PGO_DEP_$(1))
	@mkdir -p $$(@D)
	$$(call step,CC,$$@)$$(CC) $$(CSTD) $$(WARN) $$(OPT_$(1)) $$(LINK_INC) -MMD -MP -c $$< -o $$@
$(BUILD)/$(1)/obj/host_sim/sil_main.o: host_sim/sil_main.c $(LCM_GEN)/.stamp $$(PGO_DEP_$(1))
	@mkdir -p $$(@D)
	$$(call step,CC,$$@)$$(CC) $$(CSTD) $$(WARN) $$(OPT_$(1)) $$(LINK_INC) -MMD -MP -c $$< -o $$@
endef
$(eval $(call link_obj_rules,host))
$(eval $(call link_obj_rules,pgogen))
$(BUILD)/host/obj/host_sim/ecu/%.o: host_sim/ecu/%.c $(LCM_GEN)/.stamp $(PGO_DEP_host)
	@mkdir -p $(@D)
	$(call step,CC,$@)$(CC) $(CSTD) $(WARN) $(OPT_host) $(LINK_INC) -Ifirmware/app -MMD -MP -c $< -o $@

$(BUILD)/host/sil: $(SIL_LINK_OBJS)

# The profile: the instrumented SIL on PGO_TRAIN (both vehicles; NYCC and
# HWFET, a z 0.35 stop and a full-pedal ABS stop on mu 0.3).
# One run per word, its options joined by ':'.
PGO_TRAIN := --cycle:tables/cycles/nycc.csv --cycle:tables/cycles/hwfet.csv --brake-z:0.35 --brake-z:1.0:--mu:0.3
PGOGEN_SIL_OBJS := $(patsubst $(BUILD)/host/%,$(BUILD)/pgogen/%,$(BUILD)/host/obj/host_sim/sil_main.o $(HOST_OBJS) \
                   $(SIL_LINK_OBJS))
$(BUILD)/pgogen/sil: $(PGOGEN_SIL_OBJS)
	$(call step,LD,$@)$(CC) -fprofile-generate $^ -lm $(SIL_LDLIBS) -o $@
$(PGO_STAMP): $(BUILD)/pgogen/sil
	@mkdir -p $(@D) $(BUILD)/host/obj && find $(BUILD)/host/obj -name '*.gcda' -delete
	$(call step,PGO,$(BUILD)/host/obj/*.gcda)$(foreach run,$(PGO_TRAIN),$(foreach v,ma2020 yang2020,\
	    $(BUILD)/pgogen/sil --vehicle $(v) $(subst :, ,$(run)) --quiet --summary-json $(BUILD)/pgo/train.json \
	    >/dev/null &&)) true
	@touch $@
.PHONY: pgo-profile
pgo-profile: $(PGO_STAMP)

$(BUILD)/host/brake_ecu: $(ECU_OBJS)
	$(call step,LD,$@)$(CC) $^ -lm -llcm -pthread -o $@

$(BUILD)/host/can_msgs_tool: $(BUILD)/host/obj/host_sim/can_msgs_tool_main.o $(call obj,host,$(FW_SRCS))
	$(call step,LD,$@)$(CC) $^ -o $@

# The firmware's AES-128 CMAC on stdin/stdout, for tests/tools/test_cmac_cross.py.
$(BUILD)/host/cmac_tool: $(BUILD)/host/obj/host_sim/cmac_tool_main.o $(BUILD)/host/obj/host_sim/cli.o \
                         $(call obj,host,$(FW_SRCS))
	$(call step,LD,$@)$(CC) $^ -o $@

# The firmware's calib_check on the bytes of one calibration, for the generator.
# Built from its own objects (-O2, no profile): the generator runs it to make
# the tables the profiled host objects are compiled from.
$(CALIB_CHECK_TOOL): $(BUILD)/tool/obj/host_sim/calib_check_tool_main.o $(call obj,tool,$(FW_SRCS))
	@mkdir -p $(@D)
	$(call step,LD,$@)$(CC) $^ -o $@
# The VCU's start-up check (app_init) on a calibration sector's bytes, on the fake board.
$(BUILD)/host/obj/tests/target/calib_boot_main.o: TEST_INC += -Ifirmware/app
$(BUILD)/host/calib_boot: $(BUILD)/host/obj/tests/target/calib_boot_main.o $(call obj,host,$(APP_SRCS) $(FW_SRCS)) \
                          $(BUILD)/host/obj/tests/fakes/fake_hal.o
	$(call step,LD,$@)$(CC) $^ -o $@

all: $(BUILD)/host/brake_ecu $(CALIB_CHECK_TOOL)
test-build: $(BUILD)/host/brake_ecu $(BUILD)/host/can_msgs_tool $(BUILD)/host/cmac_tool $(BUILD)/host/calib_boot

# SocketCAN link: this machine's kernel has no AF_CAN, so tools/vcan_vm.py boots
# Debian's kernel under virtme-ng (PyPI, in requirements.txt) / qemu without KVM,
# creates vcan0 and runs the equivalence and outside-client checks inside
# (results in $(BUILD)/vcan). make test runs it too (tools/run_tests.py).
VCAN_APT_PKGS := linux-image-amd64 qemu-system-x86 busybox-static can-utils
.PHONY: vcan-apt test-vcan
$(BUILD)/.vcan-apt-stamp: tools/setup/install_debs.sh
	@mkdir -p $(BUILD)
	@sh tools/setup/install_debs.sh $(VCAN_APT_PKGS)
	@touch $@
vcan-apt: $(BUILD)/.vcan-apt-stamp
test-build: $(BUILD)/.vcan-apt-stamp
test-vcan: $(VENV)/.stamp $(BUILD)/.vcan-apt-stamp $(BUILD)/host/sil $(BUILD)/host/brake_ecu
	@$(PY) tools/vcan_vm.py --out $(BUILD)/vcan
# ---- end links

# ---- hardening: libFuzzer targets, MISRA C:2012 (cppcheck), coverage (lcov)
# Fuzz targets (tests/fuzz/) are built with clang and libFuzzer + ASan + UBSan
# into $(FUZZ); their seed corpora are generated here (fuzz_seeds from real
# packed frames, the .cal images of tables/*.toml), never committed.
# tools/fuzz_run.py runs them and counts libFuzzer's executions.
HARD_APT_PKGS   := clang-14 libclang-rt-14-dev llvm-14 cppcheck lcov
FUZZ_CC         ?= clang-14
FUZZ            := $(BUILD)/fuzz
FUZZ_SAN        := -fsanitize=address,undefined -fno-sanitize-recover=all
FUZZ_CFLAGS     := $(CSTD) $(WARN) -O1 -g -fno-omit-frame-pointer $(FUZZ_SAN) -fsanitize=fuzzer-no-link
FUZZ_TARGETS    := fuzz_can_rx fuzz_calib_image
FUZZ_BINS       := $(patsubst %,$(FUZZ)/%,$(FUZZ_TARGETS))
FUZZ_SEEDS      := $(patsubst %,$(FUZZ)/seeds/%/.stamp,$(FUZZ_TARGETS))
FUZZ_SMOKE_RUNS ?= 200000
FUZZ_LONG_RUNS  ?= 10000000
FUZZ_RUN        = $(PY) tools/fuzz_run.py --fuzz-dir $(FUZZ) $(FUZZ_TARGETS)
CALIB_TOMLS     := $(sort $(wildcard tables/*.toml))
.PHONY: hard-apt fuzz-build fuzz fuzz-smoke misra coverage coverage-build

$(BUILD)/.hard-apt-stamp: tools/setup/install_debs.sh
	@mkdir -p $(BUILD)
	@sh tools/setup/install_debs.sh $(HARD_APT_PKGS)
	@touch $@
hard-apt: $(BUILD)/.hard-apt-stamp

# Comparison tracing (trace-cmp) is left out of the firmware objects: it cost
# 2/3 of the time of fuzz_can_rx (CRC loops); coverage counters stay.
$(FUZZ)/obj/%.o: %.c | $(BUILD)/.hard-apt-stamp $(UNITY_SRC)
	@mkdir -p $(@D)
	$(call step,CC,$@)$(FUZZ_CC) $(FUZZ_CFLAGS) $(if $(call fw_like,$<),-fno-sanitize-coverage=trace-cmp) $(call inc_for,$<) \
	    -MMD -MP -c $< -o $@

$(FUZZ)/fuzz_can_rx: $(patsubst %.c,$(FUZZ)/obj/%.o,tests/fuzz/fuzz_can_rx.c $(FW_SRCS) $(GEN_CALIB_SRCS))
	$(call step,LD,$@)$(FUZZ_CC) -fsanitize=fuzzer $(FUZZ_SAN) $^ -o $@
$(FUZZ)/fuzz_calib_image: $(patsubst %.c,$(FUZZ)/obj/%.o,tests/fuzz/fuzz_calib_image.c $(FW_SRCS) $(GEN_CALIB_SRCS) \
                           $(GEN_HOST_SRCS) $(HOST_LIB_SRCS))
	$(call step,LD,$@)$(FUZZ_CC) -fsanitize=fuzzer $(FUZZ_SAN) $^ -lm -o $@

# The same CAN target with ticks of at least 1 us, to fuzz past the open dt = 0
# finding (docs/RESULTS.md, Hardening); not part of make test.
$(FUZZ)/obj/tests/fuzz/fuzz_can_rx_dt1.o: tests/fuzz/fuzz_can_rx.c | $(BUILD)/.hard-apt-stamp $(UNITY_SRC)
	@mkdir -p $(@D)
	$(call step,CC,$@)$(FUZZ_CC) $(FUZZ_CFLAGS) -DFUZZ_MIN_DT_us=1u $(FW_INC) -MMD -MP -c $< -o $@
$(FUZZ)/fuzz_can_rx_dt1: $(patsubst %.c,$(FUZZ)/obj/%.o,tests/fuzz/fuzz_can_rx_dt1.c $(FW_SRCS) $(GEN_CALIB_SRCS))
	$(call step,LD,$@)$(FUZZ_CC) -fsanitize=fuzzer $(FUZZ_SAN) $^ -o $@
fuzz-dt1: $(VENV)/.stamp $(FUZZ)/fuzz_can_rx_dt1 $(FUZZ_SEEDS)
	@$(PY) tools/fuzz_run.py --fuzz-dir $(FUZZ) --runs $(FUZZ_LONG_RUNS) --mode long fuzz_can_rx_dt1
.PHONY: fuzz-dt1

$(BUILD)/host/fuzz_seeds: $(BUILD)/host/obj/tests/fuzz/fuzz_seeds_main.o $(call obj,host,$(FW_SRCS))
	$(call step,LD,$@)$(CC) $^ -o $@
$(FUZZ)/seeds/fuzz_can_rx/.stamp: $(BUILD)/host/fuzz_seeds
	@rm -rf $(@D) && mkdir -p $(@D)
	@$(BUILD)/host/fuzz_seeds $(@D)
	@touch $@
# Seeds: the real images; dictionary: their keys, so mutations stay near the format.
$(FUZZ)/seeds/fuzz_calib_image/.stamp: $(CALIB_TOMLS) tools/gen_tables.py $(VENV)/.stamp $(CALIB_CHECK_TOOL)
	@rm -rf $(@D) && mkdir -p $(@D)
	@for t in $(CALIB_TOMLS); do $(PY) tools/gen_tables.py $(GEN_TABLES_ARGS) --image $(@D)/$$(basename $$t .toml).cal $$t || exit 1; done
	@sed -n 's/^\([a-z]*\.[a-z_0-9]*\) = .*/"\1 = "/p' $(@D)/*.cal | sort -u > $(FUZZ)/fuzz_calib_image.dict
	@touch $@

fuzz-build: $(FUZZ_BINS) $(FUZZ_SEEDS)
# Short run (make test runs the same through tools/run_tests.py).
fuzz-smoke: $(VENV)/.stamp fuzz-build
	@$(FUZZ_RUN) --runs $(FUZZ_SMOKE_RUNS) --mode smoke --jobs $(words $(FUZZ_TARGETS)) --max-total-time 300
# Long run: FUZZ_LONG_RUNS executions per target, one core each in turn.
fuzz: $(VENV)/.stamp fuzz-build
	@$(FUZZ_RUN) --runs $(FUZZ_LONG_RUNS) --mode long

# MISRA C:2012 with cppcheck's addon over firmware/ (with firmware/app/), hal/,
# the generated calibrations linked into the VCU image and the PIL harness
# tests/target/pil_main.c with pil_io.c; deviations in tools/misra_deviations.txt (documented
# in docs/MISRA.md). The file list is the tool's default.
misra: $(VENV)/.stamp $(BUILD)/.hard-apt-stamp $(LCM_GEN)/.stamp
	@$(PY) tools/misra_check.py --build $(BUILD) --deviations tools/misra_deviations.txt

# Coverage: the Unity firmware and SIL tests built with gcc --coverage into
# $(BUILD)/cov, run by tools/coverage.py, lcov/genhtml report in $(BUILD)/coverage.
OPT_cov     := -O0 -g --coverage
LDFLAGS_cov := --coverage
$(eval $(call variant_rules,cov))
COV_TEST_BINS := $(patsubst tests/firmware/%.c,$(BUILD)/cov/test/firmware/%,$(FW_TEST_SRCS)) \
                 $(patsubst tests/sim/%.c,$(BUILD)/cov/test/sim/%,$(SIM_TEST_SRCS))
COV_MIN_LINES    ?= 95
COV_MIN_BRANCHES ?= 90
coverage-build: $(COV_TEST_BINS) $(BUILD)/.hard-apt-stamp
coverage: setup coverage-build
	@$(PY) tools/coverage.py --build $(BUILD) --min-lines $(COV_MIN_LINES) --min-branches $(COV_MIN_BRANCHES)

test-build: fuzz-build coverage-build $(BUILD)/.hard-apt-stamp $(LCM_GEN)/.stamp

# Mutation check: each mutant of tests/mutants.toml (a diagnostic reaction
# removed, a heal or debounce time cut, a threshold doubled, an E2E check
# relaxed) applied to a scratch copy in $(BUILD)/mutation/src, built, and run
# against the host Unity programs and the SIL fault tests; fails if one
# survives, exit 2 on a snippet that does not match or a mutant that does not
# build. Not part of make test (its length is in README.md).
.PHONY: mutation
mutation: setup
	@$(PY) tools/mutation.py --build $(BUILD) --python $(PY)
clean: clean-hardening
clean-hardening:
	$(call step,RM,$(FUZZ)/obj $(FUZZ_BINS) $(BUILD)/cov $(BUILD)/coverage $(BUILD)/misra)rm -rf $(FUZZ)/obj $(FUZZ_BINS) $(BUILD)/cov $(BUILD)/coverage $(BUILD)/misra
.PHONY: clean-hardening
-include $(shell find $(FUZZ)/obj $(BUILD)/cov/obj -name '*.d' 2>/dev/null)
# ---- end hardening

-include $(shell find $(BUILD)/host/obj $(BUILD)/asan/obj $(BUILD)/pgogen/obj $(BUILD)/tool/obj -name '*.d' 2>/dev/null)

# ---- libbrakesim: the sil command line as a shared library (host_sim/lib/,
# host_sim/sil_cli.h) for tools/brakesim/sim.py and the sweeps (tools/sweep.py).
# The same sources as build/host/sil, compiled once more with -fPIC into their
# own object folder $(PIC) (the executables' objects are untouched).
PIC          := $(BUILD)/host/pic
LIB_SO       := $(BUILD)/host/libbrakesim.so
LIB_PIC_SRCS := $(FW_SRCS) $(GEN_CALIB_SRCS) $(GEN_HOST_SRCS) $(HOST_LIB_SRCS)
LIB_OBJS     := $(patsubst %.c,$(PIC)/%.o,$(LIB_PIC_SRCS)) $(PIC)/host_sim/sil_main.o $(PIC)/host_sim/lib/sil_lib.o \
                $(PIC)/host_sim/lcm/link_lcm.o $(PIC)/host_sim/vcan/link_vcan.o $(PIC)/hal/linux/can_raw.o \
                $(PIC)/hal/linux/rt_sched.o $(patsubst %,$(PIC)/lcm/%.o,$(LCM_TYPES))
PIC_FLAGS    := -fPIC -fno-semantic-interposition
LIB_VERSION_H := $(PIC)/brakesim_version.h
.PHONY: lib FORCE
lib: $(LIB_SO)
all: $(LIB_SO)

$(PIC)/%.o: %.c
	@mkdir -p $(@D)
	$(call step,CC,$@)$(CC) $(CSTD) $(WARN) $(OPT_host_base) $(PIC_FLAGS) $(call inc_for,$<) -MMD -MP -c $< -o $@
$(PIC)/host_sim/sil_main.o: host_sim/sil_main.c $(LCM_GEN)/.stamp
	@mkdir -p $(@D)
	$(call step,CC,$@)$(CC) $(CSTD) $(WARN) $(OPT_host_base) $(PIC_FLAGS) -DSIL_CLI_NO_MAIN $(LINK_INC) -MMD -MP -c $< -o $@
$(PIC)/host_sim/lcm/%.o: host_sim/lcm/%.c $(LCM_GEN)/.stamp
	@mkdir -p $(@D)
	$(call step,CC,$@)$(CC) $(CSTD) $(WARN) $(OPT_host_base) $(PIC_FLAGS) $(LINK_INC) -MMD -MP -c $< -o $@
$(PIC)/host_sim/vcan/%.o: host_sim/vcan/%.c $(LCM_GEN)/.stamp
	@mkdir -p $(@D)
	$(call step,CC,$@)$(CC) $(CSTD) $(WARN) $(OPT_host_base) $(PIC_FLAGS) $(LINK_INC) -MMD -MP -c $< -o $@
$(PIC)/hal/linux/%.o: hal/linux/%.c $(LCM_GEN)/.stamp
	@mkdir -p $(@D)
	$(call step,CC,$@)$(CC) $(CSTD) $(WARN) $(OPT_host_base) $(PIC_FLAGS) $(HAL_LINUX_INC) -MMD -MP -c $< -o $@
$(PIC)/lcm/%.o: $(LCM_GEN)/%.c
	@mkdir -p $(@D)
	$(call step,CC,$@)$(CC) $(CSTD) $(LCM_WARN) $(OPT_host_base) $(PIC_FLAGS) -I$(LCM_GEN) -c $< -o $@
# The version the library reports (git describe), rewritten only when it changes.
$(LIB_VERSION_H): FORCE
	@mkdir -p $(@D)
	@v=$$(git describe --always --dirty 2>/dev/null || echo unknown); \
	 printf '#define BRAKESIM_VERSION "%s"\n' "$$v" > $@.new; \
	 if cmp -s $@.new $@; then rm -f $@.new; else mv $@.new $@; fi
$(PIC)/host_sim/lib/sil_lib.o: host_sim/lib/sil_lib.c $(LIB_VERSION_H)
	@mkdir -p $(@D)
	$(call step,CC,$@)$(CC) $(CSTD) $(WARN) $(OPT_host_base) $(PIC_FLAGS) $(HOST_INC) -Ihost_sim/lib \
	    -include $(LIB_VERSION_H) -MMD -MP -c $< -o $@
$(LIB_SO): $(LIB_OBJS) host_sim/lib/brakesim.map
	$(call step,LD,$@)$(CC) -shared -Wl,--version-script=host_sim/lib/brakesim.map $(LIB_OBJS) -lm -llcm -o $@
-include $(shell find $(PIC) -name '*.d' 2>/dev/null)
# ---- end libbrakesim

# ---- sweeps: scenario grids and Monte Carlo studies on Dask (tools/sweep.py, brakesim.sweep)
SWEEP_SPEC ?= tools/sweeps/robustness.toml
SWEEP_OUT  ?= $(BUILD)/sweeps/$(basename $(notdir $(SWEEP_SPEC)))
SWEEP_ARGS ?=
.PHONY: sweep robustness
sweep: $(VENV)/.stamp $(LIB_SO) $(BUILD)/host/sil
	@$(PY) tools/sweep.py $(SWEEP_SPEC) --out $(SWEEP_OUT) $(SWEEP_ARGS)
# The robustness study, computed afresh (its time goes into the doc). The tool's
# exit status 1 (an invariant fails on some rows) is the study's finding, which
# the doc reports; 2 (bad spec), 3 (stopped early) and 130 (interrupted) fail.
ROBUSTNESS_ARGS ?= --fresh
robustness: $(VENV)/.stamp $(LIB_SO) $(BUILD)/host/sil
	@$(PY) tools/sweep.py tools/sweeps/robustness.toml --out $(BUILD)/sweeps/robustness --doc docs/ROBUSTNESS.md \
	    --figures docs/robustness --title "Robustness study" $(ROBUSTNESS_ARGS); rc=$$?; [ $$rc -le 1 ]
# ---- end sweeps
