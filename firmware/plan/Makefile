# firmware/plan/Makefile - the C planner engine: the shared library for ctypes, the cmocka
# tests, the sanitizers and the Cortex-M7 cross build.
#
#   make lib         build/libemtraj_plan.so (-fPIC, -O2): every .c of this folder
#   make test        build and run the cmocka tests (firmware/tests/test_plan.c,
#                    test_plan_num.c and test_plan_hybr.c), -O2
#   make test-asan   the same under -fsanitize=address,undefined,float-cast-overflow
#   make arm         arm-none-eabi-gcc objects for the Teensy 4.1's Cortex-M7 (fpv5-d16, hard
#                    float, -O2 -Werror); prints arm-none-eabi-size, the largest frames from
#                    -fstack-usage and the worst-case stack of each public function along its
#                    call graph (-fcallgraph-info, stack_report.py)
#   make pieces-lib  build/libdissip_pieces_test.so: the dissipative planner's geometry and the
#                    blocks it uses, with the test-only ctypes wrappers of
#                    firmware/tests/dissip_pieces_ctypes.c (tests/firmware/test_cplan_dissip_pieces.py)
#   make hybr-lib    build/libhybr_test.so: ep_hybr and ep_powell (emtraj_plan_hybr.c and the
#                    Brent of emtraj_plan_num.c) with the test systems of
#                    firmware/tests/hybr_ctypes.c (tests/firmware/test_cplan_hybr.py)
#   make all         lib, test, test-asan, arm
#   make clean
#
# -ffp-contract=off: no fused multiply-add, so that the host, the Cortex-M7 (whose FPU has
# VFMA) and the Python reference round every operation alike.
ifeq ($(origin CC),default)
  CC = gcc
endif
ARM_CC ?= arm-none-eabi-gcc
ARM_SIZE ?= arm-none-eabi-size
PYTHON ?= python3
BUILD ?= build

SRC = $(wildcard *.c)
HDRS = $(wildcard *.h)
TEST_SRC = ../tests/test_plan.c
NUM_TEST_SRC = ../tests/test_plan_num.c
WARN = -std=c99 -pedantic -Wall -Wextra -Werror -Wdouble-promotion -Wshadow
FP = -ffp-contract=off
OPT ?= -O2
# float-cast-overflow is not in GCC's "undefined" group: a double out of an integer's range
SAN = -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all \
      -fno-omit-frame-pointer -g
ARM_FLAGS = -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb -O2 $(WARN) $(FP) \
            -ffunction-sections -fdata-sections
LIB ?= $(BUILD)/libemtraj_plan.so
# The geometry's test library leaves out the public entry points (emtraj_plan.c and the
# dissipative planner's emtraj_plan_dissip.c): everything below them links on its own.
PIECES_LIB = $(BUILD)/libdissip_pieces_test.so
PIECES_SRC = $(filter-out emtraj_plan.c emtraj_plan_dissip.c,$(SRC)) ../tests/dissip_pieces_ctypes.c
HYBR_LIB = $(BUILD)/libhybr_test.so
HYBR_SRC = emtraj_plan_hybr.c emtraj_plan_num.c
HYBR_TEST_SRC = ../tests/test_plan_hybr.c ../tests/hybr_ctypes.c
ARMB = $(BUILD)/arm
ARM_OBJ = $(addprefix $(ARMB)/,$(SRC:.c=.o))

.PHONY: all lib pieces-lib hybr-lib test test-asan arm clean
all: lib test test-asan arm

lib: $(LIB)
$(LIB): $(SRC) $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(FP) $(OPT) -fPIC -shared -o $@ $(SRC) -lm

pieces-lib: $(PIECES_LIB)
$(PIECES_LIB): $(PIECES_SRC) $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(FP) $(OPT) -I. -fPIC -shared -Wl,--no-undefined -o $@ $(PIECES_SRC) -lm

hybr-lib: $(HYBR_LIB)
$(HYBR_LIB): $(HYBR_SRC) ../tests/hybr_ctypes.c $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(FP) $(OPT) -I. -fPIC -shared -Wl,--no-undefined -o $@ $(HYBR_SRC) \
	    ../tests/hybr_ctypes.c -lm

$(BUILD)/test_plan: $(TEST_SRC) $(SRC) $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(FP) $(OPT) -I. -o $@ $(TEST_SRC) $(SRC) -lcmocka -lm
$(BUILD)/test_plan_asan: $(TEST_SRC) $(SRC) $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(FP) -O1 $(SAN) -I. -o $@ $(TEST_SRC) $(SRC) -lcmocka -lm

$(BUILD)/test_plan_num: $(NUM_TEST_SRC) emtraj_plan_num.c $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(FP) $(OPT) -I. -o $@ $(NUM_TEST_SRC) emtraj_plan_num.c -lcmocka -lm
$(BUILD)/test_plan_num_asan: $(NUM_TEST_SRC) emtraj_plan_num.c $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(FP) -O1 $(SAN) -I. -o $@ $(NUM_TEST_SRC) emtraj_plan_num.c -lcmocka -lm

$(BUILD)/test_plan_hybr: $(HYBR_TEST_SRC) $(HYBR_SRC) $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(FP) $(OPT) -I. -o $@ $(HYBR_TEST_SRC) $(HYBR_SRC) -lcmocka -lm
$(BUILD)/test_plan_hybr_asan: $(HYBR_TEST_SRC) $(HYBR_SRC) $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(FP) -O1 $(SAN) -I. -o $@ $(HYBR_TEST_SRC) $(HYBR_SRC) -lcmocka -lm

test: $(BUILD)/test_plan $(BUILD)/test_plan_num $(BUILD)/test_plan_hybr
	$(BUILD)/test_plan
	$(BUILD)/test_plan_num
	$(BUILD)/test_plan_hybr
test-asan: $(BUILD)/test_plan_asan $(BUILD)/test_plan_num_asan $(BUILD)/test_plan_hybr_asan
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 $(BUILD)/test_plan_asan
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 $(BUILD)/test_plan_num_asan
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 $(BUILD)/test_plan_hybr_asan

$(ARMB)/%.o: %.c $(HDRS)
	@mkdir -p $(ARMB)
	$(ARM_CC) $(ARM_FLAGS) -fstack-usage -fcallgraph-info=su -c $< -o $@
arm: $(ARM_OBJ)
	$(ARM_SIZE) -t $(ARM_OBJ)
	@echo "largest frames (-fstack-usage, bytes):"
	@cat $(ARM_OBJ:.o=.su) | sort -t'	' -k2 -n -r | head -8
	$(PYTHON) stack_report.py $(ARM_OBJ:.o=.ci)

clean:
	rm -rf $(BUILD)
