// Fixed-point helpers shared by the controller and safety code: no division, no 64-bit multiply.
#ifndef UK_FIXED_H
#define UK_FIXED_H

#include <stdint.h>

// Keep a function out of line (flash is the scarce resource on the ATmega328P).
#if defined(__GNUC__)
#define UK_NOINLINE __attribute__((noinline))
#else
#define UK_NOINLINE
#endif

namespace uk {

// Limit of |value| accepted by mul_q16_q16: 2^30 - 1 (16,383.99 counts or counts per tick in Q16).
static const int32_t Q16_OPERAND_LIMIT = 0x3FFFFFFF;

// Clamp a value to [-limit, limit].
inline int32_t clamp_sym(int32_t v, int32_t limit) {
    return v > limit ? limit : (v < -limit ? -limit : v);
}

// floor(gain * value / 2^32) for 0 <= gain < 2^27 (a Q16.16 gain) and |value| <= 2^30 - 1 (a Q16.16
// quantity): the exact result of the 64-bit product shifted right by 32 (Python: (g * v) >> 32),
// computed from four 16 x 16 -> 32 bit products.
int32_t mul_q16_q16(int32_t gain, int32_t value);

// Little-endian stores kept out of line (each inline copy costs flash on AVR).
UK_NOINLINE void store_u16(uint8_t* p, uint16_t v);
UK_NOINLINE void store_u32(uint8_t* p, uint32_t v);

}  // namespace uk

#endif  // UK_FIXED_H
