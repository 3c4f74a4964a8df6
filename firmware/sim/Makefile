# The simavr virtual robot: the harness (uk_sim), the plant driver used by the tests, and the
# harness test firmware. Outputs go to firmware/sim/build/.
BUILD ?= build
CC ?= gcc
CFLAGS ?= -O2 -g -std=gnu11 -Wall -Wextra
SIMAVR_CFLAGS := $(shell pkg-config --cflags simavr)
SIMAVR_LIBS := $(shell pkg-config --libs simavr) -lelf
AVR_CC ?= avr-gcc
AVR_CFLAGS ?= -mmcu=atmega328p -Os -std=gnu11 -Wall -Wextra -DF_CPU=16000000UL

HARNESS_SRC := harness.c board.c uart_bridge.c plant.c
HEADERS := board.h uart_bridge.h plant.h

all: $(BUILD)/uk_sim $(BUILD)/plant_driver $(BUILD)/testfw.elf

$(BUILD)/uk_sim: $(HARNESS_SRC) $(HEADERS) | $(BUILD)
	$(CC) $(CFLAGS) -I/usr/include $(SIMAVR_CFLAGS) -o $@ $(HARNESS_SRC) $(SIMAVR_LIBS) -lutil -lm

$(BUILD)/plant_driver: plant_driver.c plant.c plant.h | $(BUILD)
	$(CC) $(CFLAGS) -o $@ plant_driver.c plant.c -lm

$(BUILD)/testfw.elf: testfw/testfw.c | $(BUILD)
	$(AVR_CC) $(AVR_CFLAGS) -o $@ $<

$(BUILD):
	mkdir -p $@

clean:
	rm -rf $(BUILD)

.PHONY: all clean
