// AVR check of the hand-written multiplies against avr-gcc's own: run with
// `simavr -m atmega328p -f 16000000 build/avr_check/mul_check.elf`; the exit code byte is written
// to GPIOR0 (0 = all equal) and "MUL OK"/"MUL FAIL" goes to the UART.
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/interrupt.h>

#include "core/fixed.h"

namespace {

uint32_t state = 12345;

// xorshift32 pseudo-random numbers.
uint32_t next() {
    state ^= state << 13;
    state ^= state >> 17;
    state ^= state << 5;
    return state;
}

// Blocking UART output of a string (simavr prints it).
void say(const char* s) {
    UCSR0B = static_cast<uint8_t>(1u << TXEN0);
    while (*s) {
        while (!(UCSR0A & (1u << UDRE0))) {
        }
        UDR0 = static_cast<uint8_t>(*s++);
    }
}

// mul_q16_q16 and mul_q16_short (through mul_q16_q8/q4) against the exact 64-bit floor.
bool q16_ok(int32_t g, int32_t x) {
    const int32_t x30 = uk::clamp_sym(x, uk::Q16_OPERAND_LIMIT);
    const int16_t x16 = static_cast<int16_t>(x);
    const int64_t p = static_cast<int64_t>(g) * x30;
    const int64_t p16 = static_cast<int64_t>(g) * x16;
    return uk::mul_q16_q16(g, x30) == static_cast<int32_t>(p >> 32) &&
           uk::mul_q16_q8(g, x16) == static_cast<int32_t>(p16 >> 24) &&
           uk::mul_q16_q4(g, x16) == static_cast<int32_t>(p16 >> 20);
}

}  // namespace

// Compare 30,000 random products (and the extremes) of each routine with the compiler's.
int main() {
    uint8_t bad = 0;
    const uint16_t edges[] = {0, 1, 0x7FFF, 0x8000, 0xFFFF, 0x00FF, 0xFF00};
    for (uint16_t a : edges) {
        for (uint16_t b : edges) {
            volatile uint16_t va = a, vb = b;
            if (uk::mul_us(va, static_cast<int16_t>(vb)) != static_cast<int32_t>(va) * static_cast<int16_t>(vb)) bad = 1;
            if (uk::mul_uu(va, vb) != static_cast<uint32_t>(va) * vb) bad = 1;
        }
    }
    for (uint16_t i = 0; i < 30000; ++i) {
        volatile uint16_t a = static_cast<uint16_t>(next());
        volatile uint16_t b = static_cast<uint16_t>(next() >> 7);
        if (uk::mul_us(a, static_cast<int16_t>(b)) != static_cast<int32_t>(a) * static_cast<int16_t>(b)) bad = 1;
        if (uk::mul_uu(a, b) != static_cast<uint32_t>(a) * b) bad = 1;
    }
    // The controller's products (one asm block each on AVR) against avr-gcc's 64-bit arithmetic.
    const int32_t gains[] = {0, 1, 0xFFFF, 0x10000, 0x1FFFF, 0x3FFFFFF, 0x4000000};
    const int32_t values[] = {0, 1, -1, 0xFFFF, 0x10000, -0x10000, -0x10001, 0x3FFFFFFF, -0x3FFFFFFF, 0x7F, -0x80};
    for (int32_t g : gains) {
        for (int32_t x : values) {
            volatile int32_t vg = g, vx = x;
            if (!q16_ok(vg, vx)) bad = 1;
        }
    }
    for (uint16_t i = 0; i < 20000; ++i) {
        volatile int32_t g = static_cast<int32_t>(next() & 0x7FFFFFFu);  // < 2^27
        volatile int32_t x = static_cast<int32_t>(next() >> (next() & 7u)) - 0x20000000;
        if (!q16_ok(g, x)) bad = 1;
    }
    say(bad ? "MUL FAIL\r\n" : "MUL OK\r\n");
    GPIOR0 = bad;
    cli();
    sleep_mode();
    return 0;
}
