// Native (host) HAL: simulated serial, encoders, motors, tick, EEPROM with write latency and
// power-cut injection. Used by the unit tests and the fuzzers; not part of the AVR image.
#ifndef UK_HAL_NATIVE_H
#define UK_HAL_NATIVE_H

#if !defined(__AVR__)

#include <stddef.h>
#include <stdint.h>

namespace uk {
namespace native {

// One driver channel's pins as the native HAL records them (core/motor_pins.h computes them).
struct MotorPins {
    bool in1;
    bool in2;
    uint16_t pwm;
};

// Everything back to power-on defaults: EEPROM erased (0xFF), rings empty, counts 0.
void reset_all();
// Reset the volatile state only (serial, counts, motors, tick): EEPROM contents survive.
void reset_volatile();

// Serial: bytes the host sends; bytes the device sent (drains the TX ring).
void rx_push(const uint8_t* data, size_t len);
size_t rx_pending();
size_t tx_take(uint8_t* out, size_t max);
// TX ring capacity in bytes (default 128, as on the AVR).
void set_tx_capacity(size_t bytes);

// Control tick: mark one tick due (latching the current counts), or `n` missed ticks.
void tick(uint8_t n = 1);
// Encoders: set or advance a wheel's raw count.
void set_counts(uint8_t wheel, int32_t counts);
int32_t counts(uint8_t wheel);
// Motors: last duty written (timer counts, signed; wheel = the driver's channel), driver enable
// (the STBY pin), the driver selected by hal::motor_driver and the channel's pins it drives.
int16_t motor(uint8_t wheel);
bool driver_enabled();
uint8_t driver_kind();
MotorPins pins(uint8_t wheel);
// The rate hal::serial_begin() started the port at (0: not started since the reset).
uint32_t baud();
// Scope pin high-time bookkeeping: number of rising edges.
uint32_t scope_edges();

// EEPROM: raw access, polls of eeprom_ready() a write keeps it busy, write counting and a power
// cut after `writes` more byte writes from now (-1 = never); `torn` garbles the byte being cut.
uint8_t* eeprom();
size_t eeprom_size();
void set_eeprom_busy_polls(uint32_t polls);
uint32_t eeprom_writes();
void set_power_cut_after(int32_t writes, bool torn);
bool power_was_cut();

// Reset cause reported by hal::reset_cause().
void set_reset_cause(uint8_t cause);

}  // namespace native
}  // namespace uk

#endif  // !__AVR__
#endif  // UK_HAL_NATIVE_H
