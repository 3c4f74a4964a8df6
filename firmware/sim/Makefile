# The simavr virtual robot: the harness (uk_sim), the plant driver used by the tests, and the
# harness test firmware. Outputs go to firmware/sim/build/.
BUILD ?= build
CC ?= gcc
CFLAGS ?= -O2 -g -std=gnu11 -Wall -Wextra
SIMAVR_CFLAGS := $(shell pkg-config --cflags simavr)
SIMAVR_LIBS := $(shell pkg-config --libs simavr) -lelf
AVR_CC ?= avr-gcc
AVR_CFLAGS ?= -mmcu=atmega328p -Os -std=gnu11 -Wall -Wextra -DF_CPU=16000000UL

HARNESS_SRC := harness.c board.c uart_bridge.c plant.c plant_mujoco.c
HEADERS := board.h uart_bridge.h plant.h plant_mujoco.h

# MuJoCo for --mjcf: the libmujoco.so.<version> and C headers of the mujoco Python package, found
# through PYTHON (the repo's .venv by default) without importing the package (that takes ~0.5 s,
# and every AvrRobot start runs this make). Without it uk_sim is built with an --mjcf that says
# how to install it.
VENV ?= $(or $(UKTOOL_VENV),../../.venv)
PYTHON ?= $(if $(wildcard $(VENV)/bin/python),$(VENV)/bin/python,python3)
MUJOCO_DIR := $(shell $(PYTHON) -c "import importlib.util as u; s = u.find_spec('mujoco'); \
    print(s.submodule_search_locations[0] if s else '')" 2>/dev/null)
MUJOCO_LIB := $(notdir $(firstword $(wildcard $(MUJOCO_DIR)/libmujoco.so.*)))
ifneq ($(and $(MUJOCO_LIB),$(wildcard $(MUJOCO_DIR)/include/mujoco/mujoco.h)),)
MUJOCO_CFLAGS := -DUK_HAVE_MUJOCO -I$(MUJOCO_DIR)/include
MUJOCO_LIBS := -L$(MUJOCO_DIR) -l:$(MUJOCO_LIB) -Wl,-rpath,$(MUJOCO_DIR)
endif

all: $(BUILD)/uk_sim $(BUILD)/plant_driver $(BUILD)/testfw.elf

# Rewritten only when the MuJoCo flags change, so that uk_sim is rebuilt when MuJoCo comes or goes.
.PHONY: $(BUILD)/mujoco.flags.check
$(BUILD)/mujoco.flags: $(BUILD)/mujoco.flags.check | $(BUILD)
	@echo '$(MUJOCO_CFLAGS) $(MUJOCO_LIBS)' > $@.tmp
	@if cmp -s $@.tmp $@; then rm $@.tmp; else mv $@.tmp $@; fi

$(BUILD)/uk_sim: $(HARNESS_SRC) $(HEADERS) $(BUILD)/mujoco.flags | $(BUILD)
	$(CC) $(CFLAGS) -I/usr/include $(SIMAVR_CFLAGS) $(MUJOCO_CFLAGS) -o $@ $(HARNESS_SRC) \
	    $(SIMAVR_LIBS) $(MUJOCO_LIBS) -lutil -lm

$(BUILD)/plant_driver: plant_driver.c plant.c plant.h | $(BUILD)
	$(CC) $(CFLAGS) -o $@ plant_driver.c plant.c -lm

$(BUILD)/testfw.elf: testfw/testfw.c | $(BUILD)
	$(AVR_CC) $(AVR_CFLAGS) -o $@ $<

$(BUILD):
	mkdir -p $@

clean:
	rm -rf $(BUILD)

.PHONY: all clean
