// AVR check of the assembly encoder interrupt (src/hal/avr/encoder_avr.S) on simavr:
// `simavr -m atmega328p -f 16000000 build/avr_check/encoder_check.elf` prints "ENCODER OK
// cycles MIN..MAX" or "ENCODER FAIL transition N" on the UART. The encoder pins are driven as
// outputs (a pin-change interrupt follows an output's level too) through all 256 transitions of
// the four pins; each must change the step counts and the missed-edge flags as x4 quadrature
// decoding (encoder.cpp's QUAD_DELTA) does. Timer1 at the CPU clock times each interrupt, its
// entry and return included.
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdio.h>

#include "avr_check.h"
#include "hal/avr/avr.h"

namespace {

// x4 decoding of one wheel: (previous A, B, current A, B from bit 3 down) -> count change.
const int8_t QUAD_DELTA[16] = {0, 1, -1, 0, -1, 0, 0, 1, 1, 0, 0, -1, 0, -1, 1, 0};

const uint8_t SHIFT = UK_ENC_LEFT_A;
const uint8_t MASK = static_cast<uint8_t>(15u << SHIFT);

// Bit `bit` of nibble `n` as 0 or 1.
uint8_t bit_of(uint8_t n, uint8_t bit) { return static_cast<uint8_t>((n >> bit) & 1u); }

// The expected change of wheel `w` (0 left: bits 0 and 2; 1 right: bits 1 and 3) from nibble
// `p` to nibble `c`, and whether both its channels changed.
int8_t expected_delta(uint8_t p, uint8_t c, uint8_t w, bool* missed) {
    const uint8_t a = w, b = static_cast<uint8_t>(w + 2u);
    const uint8_t index = static_cast<uint8_t>((bit_of(p, a) << 3) | (bit_of(p, b) << 2) |
                                               (bit_of(c, a) << 1) | bit_of(c, b));
    *missed = bit_of(static_cast<uint8_t>(p ^ c), a) && bit_of(static_cast<uint8_t>(p ^ c), b);
    return QUAD_DELTA[index];
}

// Put nibble `n` on the encoder pins.
void drive(uint8_t n) { UK_ENC_PORT = static_cast<uint8_t>((UK_ENC_PORT & ~MASK) | (n << SHIFT)); }

// Timer1 cycles of a write of nibble `n` to the pins, with the interrupt it raises.
uint16_t timed_drive(uint8_t n) {
    const uint8_t value = static_cast<uint8_t>((UK_ENC_PORT & ~MASK) | (n << SHIFT));
    const uint16_t t0 = TCNT1;
    UK_ENC_PORT = value;
    __asm__ __volatile__("nop\n\tnop\n\tnop" ::: "memory");  // the interrupt is taken here
    const uint16_t t1 = TCNT1;
    return static_cast<uint16_t>(t1 - t0);
}

// One transition p -> c from a known state: true when counts and flags are as expected.
bool check(uint8_t p, uint8_t c, uint16_t* cycles) {
    cli();
    drive(p);
    PCIFR = static_cast<uint8_t>(1u << UK_ENC_PCICR_BIT);  // the change to p is not counted
    uk::hal::enc_prev_state = static_cast<uint8_t>(p << 4);
    uk::hal::enc_steps[0] = 100;
    uk::hal::enc_steps[1] = -100;
    uk::hal::enc_overrun = 0;
    sei();
    *cycles = timed_drive(c);
    cli();
    bool ok = true;
    for (uint8_t w = 0; w < 2; ++w) {
        bool missed = false;
        const int8_t d = expected_delta(p, c, w, &missed);
        const int16_t base = w ? -100 : 100;
        if (uk::hal::enc_steps[w] != base + d) ok = false;
        if (((uk::hal::enc_overrun >> w) & 1u) != (missed ? 1u : 0u)) ok = false;
    }
    if (uk::hal::enc_prev_state != static_cast<uint8_t>(c << 4)) ok = false;
    return ok;
}

}  // namespace

int main() {
    avr_check::stdout_to_uart();
    uk::hal::encoders_init();
    UK_ENC_DDR |= MASK;  // outputs: the check drives the pins itself
    TCCR1A = 0;
    TCCR1B = static_cast<uint8_t>(1u << CS10);
    drive(0);
    const uint16_t idle = timed_drive(0);  // no change, no interrupt
    uint16_t lo = 0xFFFF, hi = 0;
    bool ok = true;
    for (uint16_t i = 0; i < 256; ++i) {
        const uint8_t p = static_cast<uint8_t>(i >> 4), c = static_cast<uint8_t>(i & 15u);
        uint16_t t = 0;
        if (!check(p, c, &t)) {
            printf("ENCODER FAIL transition %u\n", i);
            ok = false;
            break;
        }
        if (p == c) continue;  // no interrupt to time
        t = static_cast<uint16_t>(t - idle);
        if (t < lo) lo = t;
        if (t > hi) hi = t;
    }
    if (ok) printf("ENCODER OK cycles %u..%u\n", lo, hi);
    cli();
    sleep_cpu();
}
