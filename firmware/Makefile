# firmware/Makefile - the trajectory evaluator of firmware/core with the generated headers:
# native builds, the library of the Python tests, cmocka tests, sanitizers, Cortex-M7 cross build.
#
#   make lib [PREC=double|float] [GEN=dir] [LIB=file]   shared library for ctypes
#                     (core/emtraj_traj.c + tests/emtraj_traj_ctypes.c; default build/traj/PREC/)
#   make test         build and run the cmocka tests, double and float (the evaluator, and
#                     the on-target move command core/emtraj_move.c with the planner of plan/)
#   make test-asan    the same under -fsanitize=address,undefined
#   make arm          cross-compile for the Teensy 4.1's Cortex-M7 (float and double) and
#                     print arm-none-eabi-size: the evaluator's object, the generated
#                     table, and a minimal linked program with and without them
#   make all          lib (both precisions), test, test-asan, arm
#   make clean
#
# GEN is the folder of emtraj_params.h and emtraj_trajectory.h (default ../gen, the
# committed output for examples/lab_flywheel.toml; `emtraj gen AXIS --out DIR`).
# The controller, the energy meter and the simulated plant have their own build in
# sim/Makefile.
ifeq ($(origin CC),default)
  CC = gcc
endif
ARM_CC ?= arm-none-eabi-gcc
ARM_SIZE ?= arm-none-eabi-size
GEN ?= ../gen
BUILD ?= build/traj
PREC ?= double
CORE = core
TESTS = tests

ifeq ($(PREC),float)
  PRECFLAGS = -DEMTRAJ_FLOAT
else ifneq ($(PREC),double)
  $(error PREC must be double or float)
endif

WARN = -std=c99 -pedantic -Wall -Wextra -Werror -Wdouble-promotion
OPT ?= -O2
INC = -I$(CORE) -I$(GEN)
SAN = -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g
ARM_FLAGS = -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -O2 -Wall -Wextra -Werror \
            -Wdouble-promotion -std=c99
ARM_LINK = --specs=nano.specs --specs=nosys.specs -ffunction-sections -fdata-sections \
           -Wl,--gc-sections

TRAJ_SRC = $(CORE)/emtraj_traj.c
# the move command: the planner (its own flag: no fused multiply-add, as in plan/Makefile),
# the controller and the evaluator
PLAN = plan
MOVE_SRC = $(CORE)/emtraj_move.c $(CORE)/emtraj_ctrl.c $(TRAJ_SRC) $(wildcard $(PLAN)/*.c)
MOVE_HDRS = $(CORE)/emtraj_move.h $(CORE)/emtraj_ctrl.h $(CORE)/emtraj_traj.h $(CORE)/emtraj_types.h \
            $(wildcard $(PLAN)/*.h)
MOVE_FLAGS = -I$(CORE) -I$(PLAN) -ffp-contract=off
HDRS = $(CORE)/emtraj_traj.h $(CORE)/emtraj_types.h $(GEN)/emtraj_trajectory.h $(GEN)/emtraj_params.h
LIB ?= $(BUILD)/$(PREC)/libemtraj_traj.so
TESTBINS = $(BUILD)/test_traj_double $(BUILD)/test_traj_float $(BUILD)/test_move_double $(BUILD)/test_move_float
ASANBINS = $(BUILD)/test_traj_double_asan $(BUILD)/test_traj_float_asan $(BUILD)/test_move_double_asan \
           $(BUILD)/test_move_float_asan
ARMB = $(BUILD)/arm

.PHONY: all lib libs test test-asan arm clean
all: libs test test-asan arm

lib: $(LIB)
libs:
	$(MAKE) lib PREC=double
	$(MAKE) lib PREC=float

$(LIB): $(TRAJ_SRC) $(TESTS)/emtraj_traj_ctypes.c $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(OPT) $(PRECFLAGS) -fPIC -shared $(INC) -o $@ $(TRAJ_SRC) $(TESTS)/emtraj_traj_ctypes.c -lm

$(BUILD)/test_traj_double: $(TESTS)/test_traj.c $(TRAJ_SRC) $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(OPT) $(INC) -o $@ $(TESTS)/test_traj.c $(TRAJ_SRC) -lcmocka -lm
$(BUILD)/test_traj_float: $(TESTS)/test_traj.c $(TRAJ_SRC) $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(OPT) -DEMTRAJ_FLOAT $(INC) -o $@ $(TESTS)/test_traj.c $(TRAJ_SRC) -lcmocka -lm
$(BUILD)/test_traj_double_asan: $(TESTS)/test_traj.c $(TRAJ_SRC) $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) -O1 $(SAN) $(INC) -o $@ $(TESTS)/test_traj.c $(TRAJ_SRC) -lcmocka -lm
$(BUILD)/test_traj_float_asan: $(TESTS)/test_traj.c $(TRAJ_SRC) $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) -O1 $(SAN) -DEMTRAJ_FLOAT $(INC) -o $@ $(TESTS)/test_traj.c $(TRAJ_SRC) -lcmocka -lm

$(BUILD)/test_move_double: $(TESTS)/test_move.c $(MOVE_SRC) $(MOVE_HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(OPT) $(MOVE_FLAGS) -o $@ $(TESTS)/test_move.c $(MOVE_SRC) -lcmocka -lm
$(BUILD)/test_move_float: $(TESTS)/test_move.c $(MOVE_SRC) $(MOVE_HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(OPT) -DEMTRAJ_FLOAT $(MOVE_FLAGS) -o $@ $(TESTS)/test_move.c $(MOVE_SRC) -lcmocka -lm
$(BUILD)/test_move_double_asan: $(TESTS)/test_move.c $(MOVE_SRC) $(MOVE_HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) -O1 $(SAN) $(MOVE_FLAGS) -o $@ $(TESTS)/test_move.c $(MOVE_SRC) -lcmocka -lm
$(BUILD)/test_move_float_asan: $(TESTS)/test_move.c $(MOVE_SRC) $(MOVE_HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) -O1 $(SAN) -DEMTRAJ_FLOAT $(MOVE_FLAGS) -o $@ $(TESTS)/test_move.c $(MOVE_SRC) -lcmocka -lm

test: $(TESTBINS)
	@set -e; for t in $(TESTBINS); do echo "== $$t"; $$t; done

test-asan: $(ASANBINS)
	@set -e; for t in $(ASANBINS); do echo "== $$t"; ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 $$t; done

# Cortex-M7: objects (float = the Teensy build, double for comparison) and linked images
$(ARMB)/emtraj_traj_float.o: $(TRAJ_SRC) $(HDRS)
	@mkdir -p $(dir $@)
	$(ARM_CC) $(ARM_FLAGS) -DEMTRAJ_FLOAT $(INC) -c $< -o $@
$(ARMB)/emtraj_traj_double.o: $(TRAJ_SRC) $(HDRS)
	@mkdir -p $(dir $@)
	$(ARM_CC) $(ARM_FLAGS) $(INC) -c $< -o $@
$(ARMB)/traj_float.elf: $(TESTS)/arm_traj_main.c $(TRAJ_SRC) $(HDRS)
	@mkdir -p $(dir $@)
	$(ARM_CC) $(ARM_FLAGS) -DEMTRAJ_FLOAT $(INC) $(ARM_LINK) -o $@ $(TESTS)/arm_traj_main.c $(TRAJ_SRC) -lm
$(ARMB)/baseline_float.elf: $(TESTS)/arm_traj_main.c $(HDRS)
	@mkdir -p $(dir $@)
	$(ARM_CC) $(ARM_FLAGS) -DEMTRAJ_FLOAT -DEMTRAJ_ARM_BASELINE $(INC) $(ARM_LINK) -o $@ $(TESTS)/arm_traj_main.c -lm
$(ARMB)/traj_double.elf: $(TESTS)/arm_traj_main.c $(TRAJ_SRC) $(HDRS)
	@mkdir -p $(dir $@)
	$(ARM_CC) $(ARM_FLAGS) $(INC) $(ARM_LINK) -o $@ $(TESTS)/arm_traj_main.c $(TRAJ_SRC) -lm
$(ARMB)/baseline_double.elf: $(TESTS)/arm_traj_main.c $(HDRS)
	@mkdir -p $(dir $@)
	$(ARM_CC) $(ARM_FLAGS) -DEMTRAJ_ARM_BASELINE $(INC) $(ARM_LINK) -o $@ $(TESTS)/arm_traj_main.c -lm

ARM_OUT = $(ARMB)/emtraj_traj_float.o $(ARMB)/emtraj_traj_double.o $(ARMB)/traj_float.elf \
          $(ARMB)/baseline_float.elf $(ARMB)/traj_double.elf $(ARMB)/baseline_double.elf
arm: $(ARM_OUT)
	$(ARM_SIZE) $(ARM_OUT)

clean:
	rm -rf $(BUILD)
