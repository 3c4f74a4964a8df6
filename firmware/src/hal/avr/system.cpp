// AVR HAL, system: start-up order of the peripherals, the watchdog, the reset cause, the status
// LED and the scope pin.
#if defined(__AVR__)

#include <avr/interrupt.h>
#include <avr/wdt.h>

#include "avr.h"

namespace uk {
namespace hal {
namespace {

uint8_t mcusr_at_boot __attribute__((section(".noinit")));

// Clear the watchdog as early as possible after a reset (a watchdog reset leaves it running).
void early_wdt_off() __attribute__((naked, used, section(".init3")));
void early_wdt_off() {
    mcusr_at_boot = MCUSR;
    MCUSR = 0;
    wdt_disable();
}

}  // namespace

// See hal.h.
void init() {
    cli();
    motors_init();
    put_bit(UK_LED_DDR, UK_LED_BIT, true);
    put_bit(UK_LED_PORT, UK_LED_BIT, false);
    put_bit(UK_SCOPE_DDR, UK_SCOPE_BIT, true);
    put_bit(UK_SCOPE_PORT, UK_SCOPE_BIT, false);
    tick_timer_init();
    // Timer2 keeps the time here; the Arduino core's millis() interrupt (Timer0 overflow, every
    // 1.024 ms) would only add jitter to the tick and the encoder interrupt.
    TIMSK0 = static_cast<uint8_t>(TIMSK0 & ~(1u << TOIE0));
    encoders_init();  // the serial port starts in Device::boot, at the stored baud rate
    wdt_enable(WDTO_250MS);
    sei();
}

// See hal.h.
void watchdog_kick() { wdt_reset(); }

// See hal.h.
void scope_pin(bool high) { put_bit(UK_SCOPE_PORT, UK_SCOPE_BIT, high); }

// See hal.h.
void led(bool on) { put_bit(UK_LED_PORT, UK_LED_BIT, on); }

// See hal.h.
uint8_t reset_cause() { return mcusr_at_boot; }

}  // namespace hal
}  // namespace uk

#endif  // __AVR__
