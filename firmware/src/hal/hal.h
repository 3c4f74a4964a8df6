// The hardware interface the portable core needs. Implemented by hal/avr (ATmega328P, ATmega2560)
// and hal/native (simulated time, EEPROM and serial for unit tests and fuzzers).
#ifndef UK_HAL_H
#define UK_HAL_H

#include <stdint.h>

namespace uk {
namespace hal {

// Wheel indices: 0 = left, 1 = right (docs/architecture.md).
static const uint8_t LEFT = 0;
static const uint8_t RIGHT = 1;

// Configure pins, timers, encoders and the watchdog; motors are off on return. The serial port
// waits for serial_begin().
void init();

// True once per control tick (set by the tick interrupt, cleared by the call). `missed` gets the
// number of ticks that elapsed unserved since the previous call (0 normally).
bool take_tick(uint8_t* missed);

// True while a control tick waits for take_tick(), or when the next one is due within
// TICK_GUARD_US (nothing is cleared): the main loop starts no step that could delay the tick
// while this holds, so the tick starts within a short step of its time.
bool tick_near();

// When the next control tick is due within TICK_GUARD_US, wait for its interrupt in idle sleep
// (other interrupts wake the CPU, which sleeps again), so that take_tick() sees it a fixed number
// of cycles after the interrupt whatever the main loop was doing; returns at once otherwise.
void await_tick();

// Encoder counts latched at the instant of the latest control tick (32-bit, wrapping); returns
// the wheels whose decoder saw a step it cannot count since the previous call (bit w: wheel w's
// two channels changed between two samples, so edges came faster than it samples), and clears
// them.
uint8_t tick_counts(int32_t out_counts[2]);

// Drive one wheel: duty in [-PWM_TOP, PWM_TOP], sign = direction (positive = forward);
// 0 sets both direction pins low and the PWM output low.
void motor_write(uint8_t wheel, int16_t duty);

// Enable or disable the motor driver: STBY (D6) high while enabled, for every driver (a
// TB6612FNG's standby; unconnected on the others); disabling zeroes both outputs.
void driver_enable(bool on);

// Swap the encoder inputs between the wheels (parameter `polarity` bit 5): tick_counts() then
// gives the left wheel the right inputs' count and vice versa (its overrun bits stay by input).
void encoder_swap(bool swap);

// Select what the direction pins carry (parameter `driver`, proto::driver_value; core/
// motor_pins.h); the motors are disabled first.
void motor_driver(uint8_t driver);

// Start the serial port at `baud` bit/s, 8N1 (at boot, from the stored parameters).
void serial_begin(uint32_t baud);

// Serial: next received byte or -1; queue `n` bytes for sending, all of them or none (false:
// the TX ring has no room for all); free space in the TX ring; count of received bytes dropped
// because the RX ring was full.
int16_t serial_read();
// The received byte after the one the previous call returned, without taking it (-1: none
// yet); each serial_read() restarts it at the next unread byte.
int16_t serial_peek();
bool serial_write(const uint8_t* data, uint8_t n);
uint16_t serial_tx_free();
uint16_t serial_rx_overruns();
// Hold the serial interrupts (true) for the span of a control tick, and release them (false):
// bytes received meanwhile wait in the USART's two-byte buffer (a tick is shorter than two byte
// times), sending pauses, and both resume at once after the tick.
void serial_hold(bool hold);

// EEPROM: read a byte (only while eeprom_ready()); start writing a byte (returns at once, the
// write completes in ~3.3 ms on an ATmega328P; call only when eeprom_ready()).
bool eeprom_ready();
uint8_t eeprom_read(uint16_t addr);
void eeprom_write(uint16_t addr, uint8_t value);

// Watchdog: prove the main loop is alive.
void watchdog_kick();

// Scope pin (PC0 / A0 on the Uno): high for the duration of each control tick's work.
void scope_pin(bool high);

// Status LED (D13).
void led(bool on);

// Reset cause bits as the MCU reports them (MCUSR: 1 power-on, 2 external, 4 brown-out, 8
// watchdog).
uint8_t reset_cause();

}  // namespace hal
}  // namespace uk

#endif  // UK_HAL_H
