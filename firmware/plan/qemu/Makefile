# firmware/plan/qemu/Makefile - the planner on an emulated Cortex-M7 (QEMU mps2-an500).
#
#   make          build build/harness.elf (the engine of firmware/plan + harness.c)
#   make run      run it in qemu-system-arm; prints every plan, its instruction count and
#                 stack depth (the output tests/firmware/test_cplan_qemu.py parses)
#   make report   the same run as a table: instructions, time at 600 MHz, stack per plan
#   make size     arm-none-eabi-size of the image, the engine's share of it, and the
#                 largest per-function frames from -fstack-usage
#   make ontarget-run, ontarget-report, ontarget-size
#                 the same for the firmware's path: harness.c with HARNESS_ON_TARGET plans
#                 through firmware/core's emtraj_move_plan() (float, the Teensy's build) on the
#                 paper's two cases, the lab tests of Table 4 and the bench problems
#                 (build/ontarget/; qemu_harness.py ontarget-cases)
#   make clean
#
# Needs gcc-arm-none-eabi, libnewlib-arm-none-eabi and qemu-system-arm (Debian), and
# python3 to generate build/cases.h (qemu_harness.py; the emtraj package is found in ../../../host).
# ENGINE_SRC overrides the engine's sources (default: every .c of firmware/plan).
ARM_CC ?= arm-none-eabi-gcc
ARM_SIZE ?= arm-none-eabi-size
ARM_NM ?= arm-none-eabi-nm
QEMU ?= qemu-system-arm
PYTHON ?= python3
# QEMU's virtual clock runs 2^ICOUNT_SHIFT ns per instruction (harness.c: why 7 is exact)
ICOUNT_SHIFT ?= 7
QEMU_TIMEOUT ?= 120

PLAN = ..
BUILD = build
ENGINE_SRC ?= $(wildcard $(PLAN)/*.c)
ENGINE_OBJ = $(addprefix $(BUILD)/engine/,$(notdir $(ENGINE_SRC:.c=.o)))
vpath %.c $(sort $(dir $(ENGINE_SRC)))
HARNESS_OBJ = $(BUILD)/harness.o $(BUILD)/startup.o

ARCH = -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb
# the engine's own flags (firmware/plan/Makefile): -ffp-contract=off, so that no fused
# multiply-add (the M7's FPU has VFMA) rounds differently from the host
CFLAGS = $(ARCH) -O2 -std=c99 -pedantic -Wall -Wextra -Werror -Wdouble-promotion -Wshadow \
         -ffp-contract=off -ffunction-sections -fdata-sections -fstack-usage
HARNESS_CFLAGS = $(CFLAGS) -DICOUNT_SHIFT=$(ICOUNT_SHIFT) -I$(PLAN) -I$(BUILD)
# own startup (startup.S) instead of rdimon's crt0; rdimon.specs still links newlib and the
# semihosting syscalls (librdimon)
LDFLAGS = $(ARCH) --specs=rdimon.specs -nostartfiles -T mps2_an500.ld -Wl,--gc-sections \
          -Wl,-Map=$(BUILD)/harness.map
QEMU_FLAGS = -M mps2-an500 -display none -serial none -monitor none \
             -semihosting-config enable=on,target=native -icount shift=$(ICOUNT_SHIFT)

.PHONY: all run report size clean ontarget-run ontarget-report ontarget-size
all: $(BUILD)/harness.elf

$(BUILD)/cases.h: qemu_harness.py $(wildcard ../../../examples/*.toml ../../../host/emtraj/*.py)
	@mkdir -p $(BUILD)
	$(PYTHON) qemu_harness.py cases $@

$(BUILD)/engine/%.o: %.c $(wildcard $(PLAN)/*.h)
	@mkdir -p $(dir $@)
	$(ARM_CC) $(CFLAGS) -I$(PLAN) -c $< -o $@

$(BUILD)/harness.o: harness.c $(BUILD)/cases.h $(PLAN)/emtraj_plan.h
	@mkdir -p $(BUILD)
	$(ARM_CC) $(HARNESS_CFLAGS) -c $< -o $@

$(BUILD)/startup.o: startup.S
	@mkdir -p $(BUILD)
	$(ARM_CC) $(ARCH) -c $< -o $@

$(BUILD)/harness.elf: $(HARNESS_OBJ) $(ENGINE_OBJ) mps2_an500.ld
	$(ARM_CC) $(LDFLAGS) -o $@ $(HARNESS_OBJ) $(ENGINE_OBJ) -lm

run: $(BUILD)/harness.elf
	timeout $(QEMU_TIMEOUT) $(QEMU) $(QEMU_FLAGS) -kernel $<

# the run as a table: instructions and their time at 600 MHz, stack, per plan
report: $(BUILD)/harness.elf
	timeout $(QEMU_TIMEOUT) $(QEMU) $(QEMU_FLAGS) -kernel $< > $(BUILD)/run.log
	$(PYTHON) qemu_harness.py report $(BUILD)/run.log

# the harness with a stub instead of the engine (plan_stub.c), for `make size`
$(BUILD)/plan_stub.o: plan_stub.c $(PLAN)/emtraj_plan.h
	$(ARM_CC) $(CFLAGS) -I$(PLAN) -c $< -o $@
$(BUILD)/baseline.elf: $(HARNESS_OBJ) $(BUILD)/plan_stub.o mps2_an500.ld
	$(ARM_CC) $(LDFLAGS) -o $@ $(HARNESS_OBJ) $(BUILD)/plan_stub.o -lm

# The image and the same image without the engine (their difference: the engine and the libm
# it calls; flash = text + data, RAM = data + bss), the engine's objects alone, then the ten
# deepest frames of -fstack-usage (bytes, per function, callees not included).
size: $(BUILD)/harness.elf $(BUILD)/baseline.elf
	$(ARM_SIZE) $(BUILD)/harness.elf $(BUILD)/baseline.elf
	$(ARM_SIZE) -t $(ENGINE_OBJ)
	@echo "deepest frames (bytes, -fstack-usage):"
	@cat $(BUILD)/engine/*.su $(BUILD)/harness.su | sort -t'	' -k2 -n -r | head -10

# ---- the on-target path: emtraj_move_plan() of firmware/core in float, as on the Teensy -------
CORE = ../../core
OT = $(BUILD)/ontarget
OT_CORE_SRC = $(CORE)/emtraj_move.c $(CORE)/emtraj_ctrl.c $(CORE)/emtraj_traj.c
OT_CORE_OBJ = $(addprefix $(OT)/core/,$(notdir $(OT_CORE_SRC:.c=.o)))
OT_CFLAGS = $(CFLAGS) -DEMTRAJ_FLOAT -I$(CORE) -I$(PLAN)

$(OT)/cases.h: qemu_harness.py $(wildcard ../../../examples/*.toml ../../../host/emtraj/*.py)
	@mkdir -p $(OT)
	$(PYTHON) qemu_harness.py ontarget-cases $@

$(OT)/core/%.o: $(CORE)/%.c $(wildcard $(CORE)/*.h) $(wildcard $(PLAN)/*.h)
	@mkdir -p $(dir $@)
	$(ARM_CC) $(OT_CFLAGS) -c $< -o $@

$(OT)/harness.o: harness.c $(OT)/cases.h $(PLAN)/emtraj_plan.h $(CORE)/emtraj_move.h
	$(ARM_CC) $(OT_CFLAGS) -DHARNESS_ON_TARGET -DICOUNT_SHIFT=$(ICOUNT_SHIFT) -I$(OT) -c $< -o $@

# --wrap: the harness counts every heap allocation made while a plan runs
OT_WRAP = -Wl,--wrap=_malloc_r,--wrap=_calloc_r,--wrap=_realloc_r
$(OT)/harness.elf: $(OT)/harness.o $(BUILD)/startup.o $(OT_CORE_OBJ) $(ENGINE_OBJ) mps2_an500.ld
	$(ARM_CC) $(LDFLAGS) $(OT_WRAP) -o $@ $(OT)/harness.o $(BUILD)/startup.o $(OT_CORE_OBJ) $(ENGINE_OBJ) -lm

# the same image with the stub instead of the engine: what planning on the target adds
$(OT)/baseline.elf: $(OT)/harness.o $(BUILD)/startup.o $(OT_CORE_OBJ) $(BUILD)/plan_stub.o mps2_an500.ld
	$(ARM_CC) $(LDFLAGS) $(OT_WRAP) -o $@ $(OT)/harness.o $(BUILD)/startup.o $(OT_CORE_OBJ) $(BUILD)/plan_stub.o -lm

ontarget-run: $(OT)/harness.elf
	timeout $(QEMU_TIMEOUT) $(QEMU) $(QEMU_FLAGS) -kernel $<

ontarget-report: $(OT)/harness.elf
	timeout $(QEMU_TIMEOUT) $(QEMU) $(QEMU_FLAGS) -kernel $< > $(OT)/run.log
	$(PYTHON) qemu_harness.py report $(OT)/run.log

ontarget-size: $(OT)/harness.elf $(OT)/baseline.elf
	$(ARM_SIZE) $(OT)/harness.elf $(OT)/baseline.elf
	$(ARM_SIZE) -t $(OT_CORE_OBJ) $(ENGINE_OBJ)

clean:
	rm -rf $(BUILD)
