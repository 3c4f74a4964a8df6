// AVR HAL, encoders: the pin-change interrupt decodes both wheels' quadrature (x4, a table
// lookup) into a signed 16-bit step count per wheel, which the Timer2 interrupt folds into the
// counts, and flags a wheel whose two channels both changed between two samples (an edge it
// missed: ENCODER_OVERRUN). With two-channel encoders the handler is encoder_avr.S's assembly
// (UK_ENCODER_ASM=1, the default), which equals the C++ one below.
#if defined(__AVR__)

#include <avr/interrupt.h>

#include "avr.h"

namespace uk {
namespace hal {

volatile int16_t enc_steps[2];
volatile uint8_t enc_overrun;

#define UK_ENCODER_ASM_ISR (UK_ENCODER_CHANNELS == 2 && UK_ENCODER_ASM)

// The last sample of the encoder pins: the port's bits, or for the assembly handler the four
// encoder bits (from UK_ENC_LEFT_A up) as the high nibble.
volatile uint8_t enc_prev_state asm("uk_enc_prev");

#if UK_ENCODER_CHANNELS == 2 && !UK_ENCODER_ASM  // the C++ two-channel handler's decoding
namespace {

// Quadrature decoding: index (previous AB << 2 | current AB) -> count change.
const int8_t QUAD_DELTA[16] = {0, 1, -1, 0, -1, 0, 0, 1, 1, 0, 0, -1, 0, -1, 1, 0};

// QUAD_DELTA index of one wheel from two samples of the encoder port: previous A, previous B,
// current A, current B from bit 3 down (bit tests: avr-gcc shifts an int otherwise).
inline __attribute__((always_inline)) uint8_t quad_index(uint8_t prev, uint8_t pins, uint8_t a_bit,
                                                         uint8_t b_bit) {
    uint8_t index = 0;
    if (prev & (1u << a_bit)) index |= 8u;
    if (prev & (1u << b_bit)) index |= 4u;
    if (pins & (1u << a_bit)) index |= 2u;
    if (pins & (1u << b_bit)) index |= 1u;
    return index;
}

}  // namespace
#endif

// Encoder pins as inputs with pull-ups and their pin-change interrupts enabled.
void encoders_init() {
    const uint8_t mask = static_cast<uint8_t>((1u << UK_ENC_LEFT_A) | (1u << UK_ENC_RIGHT_A) |
                                              (1u << UK_ENC_LEFT_B) | (1u << UK_ENC_RIGHT_B));
    UK_ENC_DDR &= static_cast<uint8_t>(~mask);
    UK_ENC_PORT |= mask;
#if UK_ENCODER_ASM_ISR
    enc_prev_state = static_cast<uint8_t>(((UK_ENC_PIN >> UK_ENC_LEFT_A) & 15u) << 4);
#else
    enc_prev_state = UK_ENC_PIN;
#endif
#if UK_ENCODER_CHANNELS == 2
    UK_ENC_PCMSK |= mask;
#else
    UK_ENC_PCMSK |= static_cast<uint8_t>((1u << UK_ENC_LEFT_A) | (1u << UK_ENC_RIGHT_A));
#endif
    PCIFR = static_cast<uint8_t>(1u << UK_ENC_PCICR_BIT);
    PCICR |= static_cast<uint8_t>(1u << UK_ENC_PCICR_BIT);
}

}  // namespace hal
}  // namespace uk

using namespace uk::hal;

#if !UK_ENCODER_ASM_ISR
// Encoder edges: x4 quadrature decoding of both wheels from one port sample.
ISR(UK_ENC_VECT) {
    const uint8_t pins = UK_ENC_PIN;
    const uint8_t prev = enc_prev_state;
    enc_prev_state = pins;
    const uint8_t changed = static_cast<uint8_t>(prev ^ pins);
#if UK_ENCODER_CHANNELS == 2
    enc_steps[0] = static_cast<int16_t>(
        enc_steps[0] + QUAD_DELTA[quad_index(prev, pins, UK_ENC_LEFT_A, UK_ENC_LEFT_B)]);
    enc_steps[1] = static_cast<int16_t>(
        enc_steps[1] + QUAD_DELTA[quad_index(prev, pins, UK_ENC_RIGHT_A, UK_ENC_RIGHT_B)]);
    if ((changed & (1u << UK_ENC_LEFT_A)) && (changed & (1u << UK_ENC_LEFT_B))) enc_overrun |= 1u;
    if ((changed & (1u << UK_ENC_RIGHT_A)) && (changed & (1u << UK_ENC_RIGHT_B))) enc_overrun |= 2u;
#else
    if (changed & (1u << UK_ENC_LEFT_A))
        enc_steps[0] = static_cast<int16_t>(enc_steps[0] + commanded_sign[0]);
    if (changed & (1u << UK_ENC_RIGHT_A))
        enc_steps[1] = static_cast<int16_t>(enc_steps[1] + commanded_sign[1]);
#endif
}
#endif  // !UK_ENCODER_ASM_ISR

#endif  // __AVR__
