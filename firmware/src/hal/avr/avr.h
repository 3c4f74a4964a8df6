// Shared by the AVR HAL's peripheral files (not part of the core's interface, hal/hal.h): the
// pin helper, the state two peripherals share and each peripheral's set-up, called by init().
#ifndef UK_HAL_AVR_H
#define UK_HAL_AVR_H

#if defined(__AVR__)

#include <avr/io.h>
#include <stdint.h>

#include "../hal.h"
#include "board_config.h"

namespace uk {
namespace hal {

// Set (high = true) or clear one output bit of a port.
inline void put_bit(volatile uint8_t& port, uint8_t bit, bool high) {
    if (high) {
        port |= static_cast<uint8_t>(1u << bit);
    } else {
        port &= static_cast<uint8_t>(~(1u << bit));
    }
}

// Encoder counts since the last Timer2 interrupt (encoder.cpp adds, timer.cpp folds them in):
// 16 bits, exact up to 32,767 counts per 2 ms (16 M counts/s, beyond any rate the protocol takes:
// 16,384 counts/tick at 100 Hz is 1.64 M counts/s; the decoder's own sampling is the limit).
// (Symbol names without C++ mangling: encoder_avr.S adds to them.)
extern volatile int16_t enc_steps[2] asm("uk_enc_steps");
// Bit w: wheel w's two channels changed between two samples of the decoder (encoder.cpp).
extern volatile uint8_t enc_overrun asm("uk_enc_overrun");
// The decoder's last sample of the encoder pins (encoder.cpp).
extern volatile uint8_t enc_prev_state asm("uk_enc_prev");
// Sign of each wheel's last command (motor.cpp), for the single-channel encoder fallback.
extern volatile int8_t commanded_sign[2];

// Motor pins as outputs driven low and Timer1 in fast PWM, outputs disconnected (motor.cpp).
void motors_init();
// Timer2: the control tick's time base (timer.cpp).
void tick_timer_init();
// Encoder pins and their pin-change interrupt (encoder.cpp).
void encoders_init();

}  // namespace hal
}  // namespace uk

#endif  // __AVR__

#endif  // UK_HAL_AVR_H
