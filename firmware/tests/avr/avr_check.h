// Shared by the AVR check and bench programs run on simavr (tests/avr/*.cpp): printf on UART0,
// which simavr prints, and the compiled circle the benches replay.
#ifndef UK_TESTS_AVR_CHECK_H
#define UK_TESTS_AVR_CHECK_H

#include <avr/io.h>
#include <stdint.h>
#include <stdio.h>

namespace avr_check {

// The compiled circle of protocol/vectors/tables/circle_compiled.json, in table format 3 (the
// CRC-32 over the first 38 bytes).
const uint8_t CIRCLE_TABLE[42] = {
    85, 75, 84, 66, 3,   20, 14, 0,  0,  144, 78, 160, 11,  0, 244, 253, 1, 192, 154, 12, 168,
    20, 4,  0,  84, 242, 19, 0,  32, 22, 50,  0,  40,  242, 0, 160, 200, 3, 66,  181, 37, 207};

// Blocking write of one character to UART0.
inline int uart_put(char c, FILE*) {
    while (!(UCSR0A & (1u << UDRE0))) {}
    UDR0 = static_cast<uint8_t>(c);
    return 0;
}

// Send stdout (printf) to UART0.
inline void stdout_to_uart() {
    static FILE out;
    UCSR0B = static_cast<uint8_t>(1u << TXEN0);
    fdev_setup_stream(&out, uart_put, nullptr, _FDEV_SETUP_WRITE);
    stdout = &out;
}

// Mean and max of timed spans, in cycles.
struct Span {
    uint32_t sum, n;
    uint16_t max;
    // Add one span of `d` cycles.
    void add(uint16_t d) {
        sum += d;
        ++n;
        if (d > max) max = d;
    }
    // Print "<what> cycles: mean M max X over N".
    void print(const char* what) const {
        printf("%s cycles: mean %lu max %u over %lu\r\n", what,
               static_cast<unsigned long>(n ? sum / n : 0), max, static_cast<unsigned long>(n));
    }
};

}  // namespace avr_check

#endif  // UK_TESTS_AVR_CHECK_H
