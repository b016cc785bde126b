# firmware/sim/Makefile - native builds of firmware/core + the simulated plant, and their tests.
#
#   make                    the cmocka tests and the table harness (build/release/)
#   make test               build and run the cmocka tests
#   make MODE=float test    the same with -DEMTRAJ_FLOAT -Wdouble-promotion (the Teensy's precision)
#   make MODE=asan test     the same under -fsanitize=address,undefined
#   make sim                the native simulator emtraj_sim (needs GEN/emtraj_trajectory.h,
#                           GEN/emtraj_params.h and core/emtraj_traj.c from `emtraj gen`)
#   make sim-on-target      the same with the planner inside (emtraj_sim_on_target --on-target
#                           [--moves END:DURATION,...]: the simulated firmware plans each move)
#   make cross              compile firmware/core for the Teensy 4.1's Cortex-M7 and print sizes
#
# `emtraj sim` does not use this file: it compiles the same sources with the same flags
# itself (emtraj/sim.py), into a cache keyed by their content hash.
CC ?= gcc
ARM_CC ?= arm-none-eabi-gcc
ARM_SIZE ?= arm-none-eabi-size
MODE ?= release
BUILD ?= build/$(MODE)
GEN ?= ../../gen
CORE = ../core
TESTS = ../tests

WARN = -std=c99 -pedantic -Wall -Wextra -Werror
ifeq ($(MODE),float)
  MODEFLAGS = -DEMTRAJ_FLOAT -Wdouble-promotion
else ifeq ($(MODE),asan)
  MODEFLAGS = -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
  LDMODE = -fsanitize=address,undefined
else ifneq ($(MODE),release)
  $(error MODE must be release, float or asan)
endif
CFLAGS_ALL = $(WARN) -O2 -g $(MODEFLAGS) -I$(CORE) -I. $(CFLAGS)
LDLIBS_ALL = $(LDMODE) -lm

CTRL_SRC = $(CORE)/emtraj_ctrl.c $(CORE)/emtraj_energy.c $(CORE)/emtraj_safety.c
SIM_SRC = emtraj_plant.c emtraj_sim.c
CLI_SRC = emtraj_sim_cli.c
HDRS = $(wildcard $(CORE)/*.h) $(wildcard *.h) $(TESTS)/test_support.h
TEST_BINS = $(BUILD)/test_ctrl $(BUILD)/test_energy $(BUILD)/test_plant $(BUILD)/test_safety

PLAN = ../plan
ARM_FLAGS = -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb -O2 -Wall -Wextra -Werror \
            -Wdouble-promotion -DEMTRAJ_FLOAT -std=c99 -I$(CORE) -I$(GEN) -I$(PLAN)
ARM_SRC = $(wildcard $(CORE)/*.c)
# the simulator of a generated move: core without the on-target move command (which needs the
# planner: the on-target build is emtraj sim --on-target, emtraj/sim.py)
SIM_CORE_SRC = $(filter-out $(CORE)/emtraj_move.c,$(ARM_SRC))

.PHONY: all test sim sim-on-target cross clean
all: $(TEST_BINS) $(BUILD)/sim_table

$(BUILD):
	mkdir -p $@

$(BUILD)/test_ctrl: $(TESTS)/test_ctrl.c $(CTRL_SRC) $(SIM_SRC) $(HDRS) | $(BUILD)
	$(CC) $(CFLAGS_ALL) -o $@ $(TESTS)/test_ctrl.c $(CTRL_SRC) $(SIM_SRC) -lcmocka $(LDLIBS_ALL)

$(BUILD)/test_energy: $(TESTS)/test_energy.c $(CORE)/emtraj_energy.c $(HDRS) | $(BUILD)
	$(CC) $(CFLAGS_ALL) -o $@ $(TESTS)/test_energy.c $(CORE)/emtraj_energy.c -lcmocka $(LDLIBS_ALL)

$(BUILD)/test_safety: $(TESTS)/test_safety.c $(CTRL_SRC) $(HDRS) | $(BUILD)
	$(CC) $(CFLAGS_ALL) -o $@ $(TESTS)/test_safety.c $(CTRL_SRC) -lcmocka $(LDLIBS_ALL)

$(BUILD)/test_plant: $(TESTS)/test_plant.c $(CTRL_SRC) $(SIM_SRC) $(HDRS) | $(BUILD)
	$(CC) $(CFLAGS_ALL) -o $@ $(TESTS)/test_plant.c $(CTRL_SRC) $(SIM_SRC) -lcmocka $(LDLIBS_ALL)

$(BUILD)/sim_table: $(TESTS)/sim_table.c $(CTRL_SRC) $(SIM_SRC) $(CLI_SRC) $(HDRS) | $(BUILD)
	$(CC) $(CFLAGS_ALL) -o $@ $(TESTS)/sim_table.c $(CTRL_SRC) $(SIM_SRC) $(CLI_SRC) $(LDLIBS_ALL)

test: $(TEST_BINS)
	@set -e; for t in $(TEST_BINS); do echo "== $$t"; $$t; done

# the native simulator: core (controller, meter, trajectory evaluator) + plant + generated headers
sim: $(BUILD)/emtraj_sim
$(BUILD)/emtraj_sim: sim_main.c $(SIM_CORE_SRC) $(SIM_SRC) $(CLI_SRC) $(HDRS) $(wildcard $(GEN)/*.h) | $(BUILD)
	$(CC) $(CFLAGS_ALL) -I$(GEN) -o $@ sim_main.c $(SIM_CORE_SRC) $(SIM_SRC) $(CLI_SRC) $(LDLIBS_ALL)

# the simulator that plans on the target: + the planner, the move command, the sequence runner
sim-on-target: $(BUILD)/emtraj_sim_on_target
$(BUILD)/emtraj_sim_on_target: sim_main.c emtraj_sim_moves.c $(ARM_SRC) $(SIM_SRC) $(CLI_SRC) $(HDRS) \
                               $(wildcard $(GEN)/*.h) $(wildcard $(PLAN)/*.c $(PLAN)/*.h) | $(BUILD)
	$(CC) $(CFLAGS_ALL) -DEMTRAJ_SIM_ON_TARGET -ffp-contract=off -I$(GEN) -I$(PLAN) -o $@ sim_main.c \
	    emtraj_sim_moves.c $(ARM_SRC) $(SIM_SRC) $(CLI_SRC) $(wildcard $(PLAN)/*.c) $(LDLIBS_ALL)

cross: | $(BUILD)
	@set -e; objs=""; for f in $(ARM_SRC); do o=$(BUILD)/arm_$$(basename $$f .c).o; \
	  $(ARM_CC) $(ARM_FLAGS) -c $$f -o $$o; objs="$$objs $$o"; done; $(ARM_SIZE) $$objs

clean:
	rm -rf build
