// Shared by the AVR check and bench programs run on simavr (tests/avr/*.cpp): printf on UART0,
// which simavr prints, and the compiled circle the benches replay.
#ifndef UK_TESTS_AVR_CHECK_H
#define UK_TESTS_AVR_CHECK_H

#include <avr/io.h>
#include <stdint.h>
#include <stdio.h>

namespace avr_check {

// A compiled circle (examples/circle.yaml's wheel speeds) in table format 3, wheel mode (the
// CRC-32 over the first 38 bytes): protocol/vectors/tables/circle_compiled.json before the
// compiler chose channel mode for it.
const uint8_t CIRCLE_TABLE[42] = {
    85, 75, 84, 66, 3,   20, 14, 0,  0,  144, 78, 160, 11,  0, 244, 253, 1, 192, 154, 12, 168,
    20, 4,  0,  84, 242, 19, 0,  32, 22, 50,  0,  40,  242, 0, 160, 200, 3, 66,  181, 37, 207};

// A compiled figure eight (protocol/vectors/tables/figure_eight_compiled.json of an earlier
// compiler: format 3, wheel mode, 52 segments over 800 ticks): the decode-cost figures replay it.
const uint8_t FIGURE_EIGHT_TABLE[180] = {
    85,  75,  84,  66,  3,   20,  14,  148, 10,  144, 78,  160, 11,  0,   244, 253, 1,   192,
    154, 12,  160, 6,   4,   128, 111, 211, 8,   0,   95,  7,   176, 230, 153, 225, 191, 238,
    147, 30,  230, 166, 158, 175, 171, 199, 61,  248, 109, 24,  153, 245, 85,  195, 102, 85,
    130, 239, 170, 104, 198, 110, 161, 215, 194, 249, 116, 132, 252, 73,  165, 147, 204, 46,
    191, 234, 220, 132, 2,   163, 197, 182, 25,  85,  184, 81,  84,  112, 188, 85,  90,  171,
    18,  3,   161, 141, 139, 168, 226, 161, 100, 77,  19,  97,  206, 147, 163, 23,  28,  86,
    31,  212, 0,   103, 19,  164, 59,  214, 164, 103, 85,  23,  78,  21,  241, 65,  129, 182,
    105, 171, 197, 201, 162, 146, 61,  173, 72,  166, 233, 180, 38,  243, 230, 24,  72,  173,
    146, 42,  164, 46,  243, 167, 64,  254, 169, 197, 137, 164, 150, 85,  175, 72,  215, 237,
    182, 81,  15,  54,  93,  196, 36,  247, 171, 237, 217, 94,  18,  37,  231, 194, 73,  209};

// protocol/vectors/tables/figure_eight_channels_compiled.json: the same figure eight in channel
// mode (67 segments over 800 ticks), for the decode and segment-entry figures.
const uint8_t FIGURE_EIGHT_CHANNELS_TABLE[215] = {
    85,  75,  84,  66,  3,   20,  14,  164, 27,  144, 78,  160, 11,  0,   244, 253, 1,   192,
    154, 12,  160, 6,   4,   192, 119, 81,  123, 219, 83,  124, 175, 80,  255, 245, 170, 246,
    11,  211, 202, 22,  116, 207, 165, 68,  173, 5,   154, 49,  216, 20,  124, 142, 71,  217,
    84,  175, 235, 40,  97,  82,  46,  249, 191, 11,  177, 65,  86,  28,  171, 46,  155, 164,
    230, 189, 201, 201, 127, 243, 1,   246, 238, 70,  192, 87,  180, 216, 234, 101, 41,  127,
    112, 248, 190, 195, 251, 159, 234, 117, 19,  229, 12,  187, 116, 83,  170, 240, 125, 246,
    57,  90,  145, 68,  73,  196, 170, 60,  110, 93,  229, 54,  41,  225, 35,  38,  234, 207,
    119, 229, 215, 172, 71,  84,  175, 32,  214, 228, 10,  190, 199, 163, 140, 105, 208, 197,
    148, 48,  153, 148, 16,  27,  148, 130, 71,  224, 81,  28,  158, 46,  155, 188, 230, 185,
    234, 201, 127, 235, 254, 247, 157, 74,  192, 86,  180, 214, 234, 101, 201, 4,   190, 63,
    242, 254, 159, 122, 93,  65,  57,  195, 22,  221, 148, 40,  248, 161, 125, 142, 65,  164,
    68,  172, 201, 84,  236, 176, 158, 50,  94,  47,  214, 68,  70,  72,  149, 103, 17};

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
// A 180-byte stand-still filler table (uktool.trajectory.standstill.table_of_size(180)): the
// left wheel one 400-tick SLOPE segment, the right one 400 one-tick KEEP segments of 3 bits, the
// byte-fed checks' worst case (~2.7 segments a byte).
const uint8_t FILLER_TABLE[180] = {
    85,  75,  84,  66,  3,   0,   0,   80,  0,   144, 78,  160, 11,  0,   244, 253, 1,   192,
    154, 12,  144, 3,   0,   76,  248, 218, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182,
    109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182,
    109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182,
    109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182,
    109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182,
    109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182,
    109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182,
    109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182,
    109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 219, 182, 109, 1,   25,  22,  122, 211};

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
