// Fixed-point helpers shared by the controller and safety code: no division, no 64-bit multiply.
#ifndef UK_FIXED_H
#define UK_FIXED_H

#include <stdint.h>

#if defined(__AVR__)
#include "../hal/avr/arch.h"
#endif

// Keep a function out of line (flash is the scarce resource on the ATmega328P).
#if defined(__GNUC__)
#define UK_NOINLINE __attribute__((noinline))
#else
#define UK_NOINLINE
#endif

// Force inlining where a call would cost more than the work (the control tick's 64-bit adds).
#if defined(__GNUC__)
#define UK_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define UK_ALWAYS_INLINE inline
#endif

namespace uk {

// A 64-bit two's complement quantity held as two 32-bit halves: the executor's accumulators.
// avr-gcc turns uint64_t shifts into slow bit-at-a-time library loops; these helpers keep every
// operation of the control tick in 32-bit pieces (an add with carry, byte-aligned extraction).
struct U64 {
    uint32_t lo;
    uint32_t hi;
};

// a += b (mod 2^64). On AVR one add-with-carry chain over the eight bytes (hal/avr/arch.h; the
// portable form below costs a 32-bit compare for the carry).
#if defined(__AVR__)
UK_ALWAYS_INLINE void add64(U64& a, const U64& b) { arch::add64(a.lo, a.hi, b.lo, b.hi); }
#else
UK_ALWAYS_INLINE void add64(U64& a, const U64& b) {
    const uint32_t lo = a.lo + b.lo;
    a.hi = a.hi + b.hi + (lo < a.lo ? 1u : 0u);
    a.lo = lo;
}
#endif

// Bits 16..47: the low 32 bits of the value shifted right by 16 (Q32 -> Q16).
inline uint32_t mid32(const U64& a) { return (a.lo >> 16) | (a.hi << 16); }

// Bits 24..55 of a 64-bit value: a 2^-32 count position as Q8 counts (low 32 bits).
inline uint32_t low32_q8(const U64& a) { return (a.lo >> 24) | (a.hi << 8); }

// A sign-extended 32-bit value shifted left by 16 (Q16 -> Q32).
inline U64 from_q16(int32_t v) {
    U64 r;
    r.lo = static_cast<uint32_t>(v) << 16;
    r.hi = static_cast<uint32_t>(v < 0 ? (static_cast<uint32_t>(v) >> 16) | 0xFFFF0000u
                                       : static_cast<uint32_t>(v) >> 16);
    return r;
}

// Shift left by s bits (mod 2^64: 0 from s = 64 on).
U64 shl64(U64 v, uint8_t s);

// Zigzag decode (trajectory.md svarint): (u >> 1) XOR -(u & 1).
inline U64 zigzag64(U64 u) {
    const uint32_t neg = 0u - (u.lo & 1u);
    U64 r;
    r.lo = ((u.lo >> 1) | (u.hi << 31)) ^ neg;
    r.hi = (u.hi >> 1) ^ neg;
    return r;
}

// Limit of |reference rate| the controller accepts: 2^30 - 1 (16,383.99 counts or counts per tick
// in Q16).
static const int32_t Q16_OPERAND_LIMIT = 0x3FFFFFFF;

// Clamp a value to [-limit, limit].
UK_ALWAYS_INLINE int32_t clamp_sym(int32_t v, int32_t limit) {
    return v > limit ? limit : (v < -limit ? -limit : v);
}

// Q16 -> Q8 with saturation to int16: floor(v / 2^8) clamped to [-32768, 32767].
UK_ALWAYS_INLINE int16_t q8_sat(int32_t v) {
    const int32_t q = v >> 8;  // arithmetic shift (floor), as gcc and Python do
    return static_cast<int16_t>(q > 32767 ? 32767 : (q < -32768 ? -32768 : q));
}

// Little-endian stores kept out of line (each inline copy costs flash on AVR).
UK_NOINLINE void store_u16(uint8_t* p, uint16_t v);
UK_NOINLINE void store_u32(uint8_t* p, uint32_t v);

}  // namespace uk

#endif  // UK_FIXED_H
