// Build configuration the portable core depends on: the control rate, the motor command's timer
// scale and the EEPROM size. The pin map and the peripherals' settings are the HAL's
// (hal/avr/board_config.h).
#ifndef UK_CONFIG_H
#define UK_CONFIG_H

#include <stdint.h>

// EEPROM bytes: 4 KB on the ATmega2560, 1 KB on the ATmega328P and in native builds. Override
// only for tests (tests/avr/device_bench.cpp keeps its EEPROM in RAM).
#ifndef UK_EEPROM_BYTES
#if defined(__AVR_ATmega2560__)
#define UK_EEPROM_BYTES 4096
#else
#define UK_EEPROM_BYTES 1024
#endif
#endif

namespace uk {

// Control tick rate and period.
static const uint16_t CONTROL_RATE_HZ = 100;
static const uint32_t CONTROL_PERIOD_US = 10000;
// Before each control tick the main loop starts no long step (receiving a frame, an EVENT) for
// this long: its longest step, a request and its reply, takes ~150 us on a 16 MHz AVR.
static const uint16_t TICK_GUARD_US = 200;
// Milliseconds a control tick adds to the uptime, stall and link-timeout counts.
static const uint16_t TICK_MS = static_cast<uint16_t>(CONTROL_PERIOD_US / 1000u);

// Motor duty in timer counts for a full-scale command (PWM_FULL_SCALE = 1024 -> 800: the
// control tick scales by 25 / 32). The AVR HAL sets Timer1's TOP from it (20 kHz at 16 MHz).
static const uint16_t PWM_TOP = 800;

// Free bytes of an empty serial TX ring, in every HAL (the telemetry room rule relies on it).
static const uint16_t SERIAL_TX_FREE_MIN = 127;

}  // namespace uk

#endif  // UK_CONFIG_H
