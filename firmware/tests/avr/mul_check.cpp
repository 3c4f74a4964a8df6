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
    say(bad ? "MUL FAIL\r\n" : "MUL OK\r\n");
    GPIOR0 = bad;
    cli();
    sleep_mode();
    return 0;
}
