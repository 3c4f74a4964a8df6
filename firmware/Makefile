# uktool firmware: AVR images (uno, nano, mega), native unit tests, fuzzers, simulator harness.
#
#   make            build firmware/build/<board>/firmware.{elf,hex} for every board, check budgets
#   make test       native core + unit tests with g++ -Werror, ASan and UBSan
#   make fuzz FUZZ_SECONDS=N   libFuzzer targets (clang-14), N seconds in total
#   make sim        the simavr virtual robot (firmware/sim/, built against build/uno/firmware.elf)
#   make bench      control-tick cycles of the core on a simulated ATmega328P (simavr)
#   make format     clang-format-14 the C and C++ sources (.clang-format; include/ is generated)
#   make format-check   fail when a source is not formatted
#   make clean
#
# The AVR build compiles exactly what the Arduino IDE compiles for this sketch folder: firmware.ino,
# everything under src/ and the Arduino core from Debian's arduino-core-avr.

BOARDS        := uno nano mega
BUILD         := build
ARDUINO_AVR   ?= /usr/share/arduino/hardware/arduino/avr
CORE_DIR      := $(ARDUINO_AVR)/cores/arduino
PYTHON        ?= python3
FUZZ_SECONDS  ?= 30
VECTORS       ?= ../protocol/vectors

# Per-board settings: MCU, Arduino variant, board define, flash and static RAM budgets (bytes).
# tools/check_elf.py also checks static RAM + worst stack (tools/checkstack.py) + 64 B against
# the MCU's RAM (2,048 B on the ATmega328P, 8,192 B on the ATmega2560).
MCU_uno      := atmega328p
VARIANT_uno  := standard
BOARD_uno    := AVR_UNO
FLASH_uno    := 24576
RAM_uno      := 1228
MCU_nano     := atmega328p
VARIANT_nano := eightanaloginputs
BOARD_nano   := AVR_NANO
FLASH_nano   := 24576
RAM_nano     := 1228
MCU_mega     := atmega2560
VARIANT_mega := mega
BOARD_mega   := AVR_MEGA2560
FLASH_mega   := 32768
RAM_mega     := 4096

AVR_CC  := avr-gcc
AVR_CXX := avr-g++
AVR_AR  := avr-gcc-ar
OBJCOPY := avr-objcopy

# No absolute path of the checkout or of the build directory enters the image (reproducible builds).
PREFIX_MAP  := -fdebug-prefix-map=$(CURDIR)=. -fdebug-prefix-map=$(abspath $(BUILD))=build
AVR_COMMON  := $(PREFIX_MAP) -Os -g -flto -mcall-prologues -mrelax -ffunction-sections -fdata-sections -DF_CPU=16000000L \
               -DARDUINO=10807 -DARDUINO_ARCH_AVR -MMD -MP
AVR_CFLAGS  := -std=gnu11 $(AVR_COMMON)
AVR_CXXFLAGS:= -std=gnu++11 -fno-exceptions -fno-threadsafe-statics -fno-rtti $(AVR_COMMON)
AVR_WARN    := -Wall -Wextra -Werror
AVR_LDFLAGS := $(PREFIX_MAP) -Os -g -flto -mcall-prologues -mrelax -fuse-linker-plugin -Wl,--gc-sections
# 1: the control tick of both wheels is the assembly of src/hal/avr/wheel_avr.S; 0: the portable
# C++ of src/core/wheel.cpp (to measure what the assembly saves: make UK_WHEEL_ASM=0 BUILD=...).
UK_WHEEL_ASM ?= 1
# 1: the two-channel encoder interrupt is the assembly of src/hal/avr/encoder_avr.S; 0: the C++
# of src/hal/avr/encoder.cpp.
UK_ENCODER_ASM ?= 1
# Extra build options, e.g. UK_DEFINES=-DUK_ENCODER_CHANNELS=1 (single-channel encoders,
# docs/wiring.md). Each board's flags are recorded in $(BUILD)/<board>/flags: a build with other
# options rebuilds every object, without a `make clean`.
UK_DEFINES ?=

SRC_CPP := $(shell find src -name '*.cpp' | sort)
# Assembly (AVR only; the portable C++ beside it serves the other builds).
SRC_ASM := $(shell find src -name '*.S' | sort)
# INFO.build_id: the first 8 hex digits of the SHA-256 of the image's sources (firmware.ino, src/,
# include/ and this Makefile, each file's hash and path in sorted order), so a build from a
# release's sources without .git has the same id as one from the checkout.
ID_SRC   := firmware.ino Makefile $(sort $(shell find src include -type f))
BUILD_ID := $(shell sha256sum $(ID_SRC) | sha256sum | cut -c1-8)
BUILD_ID_H := $(BUILD)/gen/build_id.h
CORE_SRC := $(CORE_DIR)/main.cpp $(CORE_DIR)/wiring.c $(CORE_DIR)/hooks.c $(CORE_DIR)/abi.cpp

.PHONY: all test fuzz sim bench format format-check clean $(BOARDS)
all: $(BOARDS)

# ---------------------------------------------------------------------------------------------
# AVR images: one template instantiated per board.
define board_rules
$(1): $(BUILD)/$(1)/firmware.hex
	@$(PYTHON) tools/check_elf.py $(BUILD)/$(1)/firmware.elf --board $(1) \
	    --flash-max $(FLASH_$(1)) --ram-max $(RAM_$(1)) --mcu $(MCU_$(1))

$(1)_FLAGS := -mmcu=$(MCU_$(1)) -DARDUINO_$(BOARD_$(1)) -DUK_WHEEL_ASM=$(UK_WHEEL_ASM) -DUK_ENCODER_ASM=$(UK_ENCODER_ASM) $(UK_DEFINES) -I$(CORE_DIR) -I$(ARDUINO_AVR)/variants/$(VARIANT_$(1)) -Isrc -Iinclude -I$(BUILD)/gen
$(1)_OBJ   := $(patsubst src/%.cpp,$(BUILD)/$(1)/src/%.o,$(SRC_CPP)) $(patsubst src/%.S,$(BUILD)/$(1)/src/%.S.o,$(SRC_ASM)) \
             $(BUILD)/$(1)/firmware.ino.o
$(1)_CORE  := $(patsubst $(CORE_DIR)/%,$(BUILD)/$(1)/core/%.o,$(CORE_SRC))

# Rewritten only when the flags change, so that a build with other options rebuilds everything.
.PHONY: $(BUILD)/$(1)/flags.check
$(BUILD)/$(1)/flags: $(BUILD)/$(1)/flags.check
	@mkdir -p $$(@D)
	@echo '$(AVR_CXXFLAGS) $(AVR_CFLAGS) $$($(1)_FLAGS)' > $$@.tmp
	@if cmp -s $$@.tmp $$@; then rm $$@.tmp; else mv $$@.tmp $$@; fi

$(BUILD)/$(1)/src/%.o: src/%.cpp Makefile $(BUILD)/$(1)/flags
	@mkdir -p $$(@D)
	@$(AVR_CXX) $(AVR_CXXFLAGS) $(AVR_WARN) $$($(1)_FLAGS) -c $$< -o $$@

$(BUILD)/$(1)/src/%.S.o: src/%.S Makefile $(BUILD)/$(1)/flags
	@mkdir -p $$(@D)
	@$(AVR_CC) $$($(1)_FLAGS) -MMD -MP -c $$< -o $$@

# The IDE turns the .ino into C++ by prepending Arduino.h; do the same.
$(BUILD)/$(1)/firmware.ino.cpp: firmware.ino
	@mkdir -p $$(@D)
	@{ echo '#include <Arduino.h>'; echo '#line 1 "firmware.ino"'; cat $$<; } > $$@

$(BUILD)/$(1)/firmware.ino.o: $(BUILD)/$(1)/firmware.ino.cpp $(BUILD)/$(1)/flags
	@$(AVR_CXX) $(AVR_CXXFLAGS) $(AVR_WARN) -I. $$($(1)_FLAGS) -c $$< -o $$@

$(BUILD)/$(1)/core/%.cpp.o: $(CORE_DIR)/%.cpp $(BUILD)/$(1)/flags
	@mkdir -p $$(@D)
	@$(AVR_CXX) $(AVR_CXXFLAGS) -w $$($(1)_FLAGS) -c $$< -o $$@

$(BUILD)/$(1)/core/%.c.o: $(CORE_DIR)/%.c $(BUILD)/$(1)/flags
	@mkdir -p $$(@D)
	@$(AVR_CC) $(AVR_CFLAGS) -w $$($(1)_FLAGS) -c $$< -o $$@

$(BUILD)/$(1)/core.a: $$($(1)_CORE)
	@rm -f $$@
	@$(AVR_AR) rcs $$@ $$^

# Linked in its build directory with -save-temps: the LTO partitions are then named after the
# image (firmware.elf.ltrans0.o), not /tmp/ccXXXXXX.ltrans0.o, and the ELF's DWARF is the same
# on every build of the same sources.
$(BUILD)/$(1)/firmware.elf: $$($(1)_OBJ) $(BUILD)/$(1)/core.a
	@cd $(BUILD)/$(1) && $(AVR_CXX) -mmcu=$(MCU_$(1)) $(AVR_LDFLAGS) -save-temps -o firmware.elf \
	    $$(abspath $$($(1)_OBJ) $(BUILD)/$(1)/core.a) -lm

$(BUILD)/$(1)/firmware.hex: $(BUILD)/$(1)/firmware.elf
	@$(OBJCOPY) -O ihex -R .eeprom $$< $$@

$(BUILD)/$(1)/src/app.o: $(BUILD_ID_H)

-include $$($(1)_OBJ:.o=.d) $$($(1)_CORE:.o=.d)
endef
$(foreach b,$(BOARDS),$(eval $(call board_rules,$(b))))

# Rewritten only when the commit changes, so an unchanged tree does not rebuild.
.PHONY: $(BUILD_ID_H).check
$(BUILD_ID_H): $(BUILD_ID_H).check
	@mkdir -p $(@D)
	@echo '#define UK_BUILD_ID 0x$(BUILD_ID)u' > $@.tmp
	@if cmp -s $@.tmp $@; then rm $@.tmp; else mv $@.tmp $@; fi

# ---------------------------------------------------------------------------------------------
# Native unit tests: the portable core and the native HAL under ASan and UBSan.
NATIVE_CXX   ?= g++
NATIVE_FLAGS := -std=c++11 -Wall -Wextra -Werror -g -O1 -fsanitize=address,undefined \
                -fno-sanitize-recover=all -fno-omit-frame-pointer -Isrc -Iinclude -I$(BUILD)/gen -MMD -MP
NATIVE_SRC   := $(filter-out src/hal/avr/%,$(SRC_CPP))
TEST_SRC     := $(sort $(wildcard tests/*.cpp))
NATIVE_OBJ   := $(patsubst %.cpp,$(BUILD)/native/%.o,$(NATIVE_SRC) $(TEST_SRC))
GEN_VECTORS  := $(BUILD)/gen/golden_vectors.inc
VECTOR_FILES := $(shell find $(VECTORS) -name '*.json' 2>/dev/null | sort)

$(GEN_VECTORS): tools/gen_vectors.py $(VECTOR_FILES)
	@mkdir -p $(@D)
	@$(PYTHON) tools/gen_vectors.py $(VECTORS) $@

$(BUILD)/native/%.o: %.cpp | $(GEN_VECTORS)
	@mkdir -p $(@D)
	@$(NATIVE_CXX) $(NATIVE_FLAGS) -c $< -o $@

$(BUILD)/native/unit_tests: $(NATIVE_OBJ)
	@$(NATIVE_CXX) $(NATIVE_FLAGS) -o $@ $^

test: $(BUILD)/native/unit_tests $(BUILD)/avr_check/wheel_check.elf $(BUILD)/avr_check/encoder_check.elf
	@./$(BUILD)/native/unit_tests
	@if command -v simavr >/dev/null; then \
	    out=$$(timeout 120 simavr -m atmega328p -f 16000000 $(BUILD)/avr_check/wheel_check.elf 2>&1 \
	        | tr -d '\033' | grep -a -o "WHEEL [A-Z]* [a-z]* *[0-9]*"); \
	    case "$$out" in "WHEEL OK"*) echo "firmware AVR control-tick check: $$out (assembly = C++) on simavr";; \
	    *) echo "firmware AVR control-tick check: FAILED: $$out" >&2; exit 1;; esac; \
	    out=$$(timeout 60 simavr -m atmega328p -f 16000000 $(BUILD)/avr_check/encoder_check.elf 2>&1 \
	        | tr -d '\033' | grep -a -o "ENCODER [A-Z]* [a-z]* *[0-9]*[.0-9]*[0-9]"); \
	    case "$$out" in "ENCODER OK"*) echo "firmware AVR encoder check: $$out, all 256 transitions decoded on simavr";; \
	    *) echo "firmware AVR encoder check: FAILED: $$out" >&2; exit 1;; esac; fi

# The assembly control tick (src/hal/avr/wheel_avr.S) against the portable C++ one, on simavr.
WHEEL_ASM_SRC   := src/hal/avr/wheel_tick.cpp src/hal/avr/wheel_avr.S
WHEEL_CHECK_SRC := src/core/wheel.cpp src/core/controller.cpp src/core/fixed.cpp $(WHEEL_ASM_SRC)
$(BUILD)/avr_check/wheel_check.elf: tests/avr/wheel_check.cpp $(WHEEL_CHECK_SRC) tests/avr/avr_check.h \
        $(wildcard src/core/*.h src/hal/avr/*.h)
	@mkdir -p $(@D)
	@$(AVR_CXX) -std=gnu++11 -Os -mmcu=atmega328p -DF_CPU=16000000L -fno-exceptions -Isrc -Iinclude \
	    -o $@ tests/avr/wheel_check.cpp $(WHEEL_CHECK_SRC)

# The assembly encoder interrupt (src/hal/avr/encoder_avr.S) through every pin transition.
ENCODER_CHECK_SRC := src/hal/avr/encoder.cpp src/hal/avr/encoder_avr.S
$(BUILD)/avr_check/encoder_check.elf: tests/avr/encoder_check.cpp $(ENCODER_CHECK_SRC) \
        tests/avr/avr_check.h $(wildcard src/hal/*.h src/hal/avr/*.h src/core/config.h)
	@mkdir -p $(@D)
	@$(AVR_CXX) -std=gnu++11 -Os -mmcu=atmega328p -DF_CPU=16000000L -fno-exceptions -Isrc -Iinclude \
	    -o $@ tests/avr/encoder_check.cpp $(ENCODER_CHECK_SRC)

-include $(NATIVE_OBJ:.o=.d)

# ---------------------------------------------------------------------------------------------
# libFuzzer targets (frame parser + dispatcher, table loader), seeded from protocol/vectors.
FUZZ_CXX     ?= clang++-14
FUZZ_FLAGS   := -std=c++11 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
                -Isrc -Iinclude
FUZZ_TARGETS := frames table
FUZZ_CORE    := $(filter-out src/hal/avr/%,$(SRC_CPP))

$(BUILD)/fuzz/fuzz_%: fuzz/fuzz_%.cpp $(FUZZ_CORE) $(wildcard src/*/*.h src/*.h src/hal/*/*.h)
	@mkdir -p $(@D)
	@$(FUZZ_CXX) $(FUZZ_FLAGS) -o $@ $< $(FUZZ_CORE)

$(BUILD)/fuzz/seeds.stamp: tools/gen_seeds.py $(VECTOR_FILES)
	@mkdir -p $(@D)
	@$(PYTHON) tools/gen_seeds.py $(VECTORS) $(BUILD)/fuzz
	@touch $@

fuzz: $(addprefix $(BUILD)/fuzz/fuzz_,$(FUZZ_TARGETS)) $(BUILD)/fuzz/seeds.stamp
	@$(PYTHON) tools/run_fuzz.py --build $(BUILD)/fuzz --seconds $(FUZZ_SECONDS) $(FUZZ_TARGETS)

# ---------------------------------------------------------------------------------------------
# Control-tick cycles of the real core on the ATmega328P (simavr), RAM-only HAL: prints a figure.
BENCH_SRC := $(filter src/core/%,$(SRC_CPP)) $(WHEEL_ASM_SRC)
$(BUILD)/avr_check/device_bench.elf: tests/avr/device_bench.cpp $(BENCH_SRC) tests/avr/avr_check.h \
        $(wildcard src/core/*.h src/hal/avr/*.h include/*.h)
	@mkdir -p $(@D)
	@$(AVR_CXX) $(AVR_CXXFLAGS) -mmcu=atmega328p -DUK_EEPROM_BYTES=384 -Isrc -Iinclude \
	    -Wl,--gc-sections -o $@ tests/avr/device_bench.cpp $(BENCH_SRC)

# The executor's and one controller's share of the tick, timed alone.
$(BUILD)/avr_check/tick_parts.elf: tests/avr/tick_parts.cpp $(BENCH_SRC) tests/avr/avr_check.h \
        $(wildcard src/core/*.h src/hal/avr/*.h include/*.h)
	@mkdir -p $(@D)
	@$(AVR_CXX) $(AVR_CXXFLAGS) -mmcu=atmega328p -DUK_EEPROM_BYTES=384 -Isrc -Iinclude \
	    -Wl,--gc-sections -o $@ tests/avr/tick_parts.cpp $(BENCH_SRC)

bench: $(BUILD)/avr_check/device_bench.elf $(BUILD)/avr_check/tick_parts.elf
	@for elf in $^; do timeout 60 simavr -m atmega328p -f 16000000 $$elf 2>&1 | grep -a "cycles:" \
	    | tr -d '\033' | sed 's/\[[0-9;]*m//g; s/\.\.$$//'; done

# ---------------------------------------------------------------------------------------------
# Formatting: clang-format-14 with .clang-format (sim/.clang-format for the C harness). The
# generated include/uk_protocol.h and the assembly are left as they are.
CLANG_FORMAT ?= clang-format-14
FORMAT_SRC   := $(shell find src tests fuzz sim -path '*/build' -prune -o \
                  \( -name '*.cpp' -o -name '*.h' -o -name '*.c' \) -print | sort)

format:
	@$(CLANG_FORMAT) -i $(FORMAT_SRC)

format-check:
	@$(CLANG_FORMAT) --dry-run -Werror $(FORMAT_SRC) && echo "firmware format: $(words $(FORMAT_SRC)) files formatted"

# ---------------------------------------------------------------------------------------------
sim: uno
	@if [ -f sim/Makefile ]; then $(MAKE) -C sim; else echo "firmware: no sim/Makefile yet"; fi

clean:
	rm -rf $(BUILD)
