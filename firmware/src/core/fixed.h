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

// a += b (mod 2^64). On AVR one add-with-carry chain over the eight bytes (the portable form
// below costs a 32-bit compare for the carry).
#if defined(__AVR__)
UK_ALWAYS_INLINE void add64(U64& a, const U64& b) {
    asm("add %A[al], %A[bl]\n\t"
        "adc %B[al], %B[bl]\n\t"
        "adc %C[al], %C[bl]\n\t"
        "adc %D[al], %D[bl]\n\t"
        "adc %A[ah], %A[bh]\n\t"
        "adc %B[ah], %B[bh]\n\t"
        "adc %C[ah], %C[bh]\n\t"
        "adc %D[ah], %D[bh]"
        : [al] "+r"(a.lo), [ah] "+r"(a.hi)
        : [bl] "r"(b.lo), [bh] "r"(b.hi));
}
#else
UK_ALWAYS_INLINE void add64(U64& a, const U64& b) {
    const uint32_t lo = a.lo + b.lo;
    a.hi = a.hi + b.hi + (lo < a.lo ? 1u : 0u);
    a.lo = lo;
}
#endif

// Bits 16..47: the low 32 bits of the value shifted right by 16 (Q32 -> Q16).
inline uint32_t mid32(const U64& a) { return (a.lo >> 16) | (a.hi << 16); }

// A sign-extended 32-bit value shifted left by 16 (Q16 -> Q32).
inline U64 from_q16(int32_t v) {
    U64 r;
    r.lo = static_cast<uint32_t>(v) << 16;
    r.hi = static_cast<uint32_t>(v < 0 ? (static_cast<uint32_t>(v) >> 16) | 0xFFFF0000u
                                       : static_cast<uint32_t>(v) >> 16);
    return r;
}

// Shift left by 0..63 bits.
U64 shl64(U64 v, uint8_t s);

// Zigzag decode (trajectory.md svarint): (u >> 1) XOR -(u & 1).
inline U64 zigzag64(U64 u) {
    const uint32_t neg = 0u - (u.lo & 1u);
    U64 r;
    r.lo = ((u.lo >> 1) | (u.hi << 31)) ^ neg;
    r.hi = (u.hi >> 1) ^ neg;
    return r;
}

// Limit of |value| accepted by mul_q16_q16: 2^30 - 1 (16,383.99 counts or counts per tick in Q16).
static const int32_t Q16_OPERAND_LIMIT = 0x3FFFFFFF;

// Clamp a value to [-limit, limit].
UK_ALWAYS_INLINE int32_t clamp_sym(int32_t v, int32_t limit) {
    return v > limit ? limit : (v < -limit ? -limit : v);
}

// 16 x 16 -> 32 bit products. On AVR they are four hardware MULs each, written out because
// avr-gcc, once these are inlined, folds the 16-bit operands back into their 32-bit sources and
// calls the 32 x 32 __mulsi3 (three times slower); elsewhere plain C.
#if defined(__AVR__)
// unsigned a x signed b (the partial products of a signed b need MULSU, operands in r16..r23).
UK_ALWAYS_INLINE int32_t mul_us(uint16_t a, int16_t b) {
    int32_t out;
    uint8_t zero;
    asm("clr %[z]\n\t"
        "mul %A[a], %A[b]\n\t"
        "movw %A[o], r0\n\t"
        "mulsu %B[b], %B[a]\n\t"
        "movw %C[o], r0\n\t"
        "mul %B[a], %A[b]\n\t"
        "add %B[o], r0\n\t"
        "adc %C[o], r1\n\t"
        "adc %D[o], %[z]\n\t"
        "mulsu %B[b], %A[a]\n\t"
        "sbc %D[o], %[z]\n\t"
        "add %B[o], r0\n\t"
        "adc %C[o], r1\n\t"
        "adc %D[o], %[z]\n\t"
        "clr r1"
        : [o] "=&r"(out), [z] "=&r"(zero)
        : [a] "a"(a), [b] "a"(b));
    return out;
}
// unsigned a x unsigned b.
UK_ALWAYS_INLINE uint32_t mul_uu(uint16_t a, uint16_t b) {
    uint32_t out;
    uint8_t zero;
    asm("clr %[z]\n\t"
        "mul %A[a], %A[b]\n\t"
        "movw %A[o], r0\n\t"
        "mul %B[a], %B[b]\n\t"
        "movw %C[o], r0\n\t"
        "mul %B[a], %A[b]\n\t"
        "add %B[o], r0\n\t"
        "adc %C[o], r1\n\t"
        "adc %D[o], %[z]\n\t"
        "mul %A[a], %B[b]\n\t"
        "add %B[o], r0\n\t"
        "adc %C[o], r1\n\t"
        "adc %D[o], %[z]\n\t"
        "clr r1"
        : [o] "=&r"(out), [z] "=&r"(zero)
        : [a] "r"(a), [b] "r"(b));
    return out;
}
#else
// unsigned a x signed b.
UK_ALWAYS_INLINE int32_t mul_us(uint16_t a, int16_t b) {
    return static_cast<int32_t>(a) * static_cast<int32_t>(b);
}
// unsigned a x unsigned b.
UK_ALWAYS_INLINE uint32_t mul_uu(uint16_t a, uint16_t b) { return static_cast<uint32_t>(a) * b; }
#endif

// Q16 -> Q8 or Q4 with saturation to int16: floor(v / 2^drop) clamped to [-32768, 32767].
UK_ALWAYS_INLINE int16_t sat16_shift(int32_t v, uint8_t drop) {
    const int32_t q = v >> drop;  // arithmetic shift (floor), as gcc and Python do
    return static_cast<int16_t>(q > 32767 ? 32767 : (q < -32768 ? -32768 : q));
}
UK_ALWAYS_INLINE int16_t q8_sat(int32_t v) { return sat16_shift(v, 8); }
// As sat16_shift(v, 12), with byte moves and one 16-bit shift (avr-gcc -Os otherwise loops
// twelve times over all four bytes).
UK_ALWAYS_INLINE int16_t q4_sat(int32_t v) {
    if (v >= (32768L << 12)) return 32767;
    if (v < -(32768L << 12)) return -32768;
    // In range, the result is bits 12..27: bytes 1..2 shifted right by 4, then byte 3's low nibble.
    const uint16_t mid = static_cast<uint16_t>(static_cast<uint32_t>(v) >> 8);
    const uint8_t top = static_cast<uint8_t>(static_cast<uint32_t>(v) >> 24);
    return static_cast<int16_t>((mid >> 4) | (static_cast<uint16_t>(top) << 12));
}

// floor(gain * value / 2^32) for 0 <= gain < 2^27 (a Q16.16 gain) and |value| <= 2^30 - 1 (a Q16.16
// quantity): the exact result of the 64-bit product shifted right by 32 (Python: (g * v) >> 32),
// computed from four 16 x 16 -> 32 bit products.
#if !defined(__AVR__)
int32_t mul_q16_q16(int32_t gain, int32_t value);
#endif

// floor(gain * v / 2^(16 + frac_bits)) for 0 <= gain < 2^27 (a Q16.16 gain) and an int16 operand
// with frac_bits fraction bits (8: Q8, 4: Q4): the exact product shifted right (Python:
// (g * v) >> (16 + frac_bits)), from two 16 x 16 products.
// Both return the unshifted sum gh v + floor(gl v / 2^16); the callers shift by a constant.
#if defined(__AVR__)
// Column-wise ("product scanning") 8 x 8 multiplies: every byte product a_i b_j of column i + j
// is added into a three-byte window at that column (its sum, carries included, stays below 2^24),
// so no carry runs further than two bytes. A signed v is read as unsigned (vu = v + 2^32 or
// v + 2^16 when negative), and g is then taken off the bytes at 2^32 or 2^16:
// g v = g vu - [v < 0] g 2^32 (or 2^16).
// One byte product a x b added into the three-byte column window c0 c1 c2 (z holds zero).
#define UK_ASM_COL(a, b, c0, c1, c2, z) \
    "mul " a ", " b "\n\t" "add " c0 ", r0\n\t" "adc " c1 ", r1\n\t" "adc " c2 ", " z "\n\t"

// h0..h3 = bytes 4..7 of g x v (g unsigned, v signed, 32 bits each): floor(g v / 2^32) for
// |g v| < 2^57. Sixteen MULs; b1..b3 scratch, z zero; clears r1. Shared by mul_q16_q16() and
// the assembly controller step (controller_avr.h), each with its own registers.
#define UK_ASM_MUL_Q16_Q16(g0, g1, g2, g3, v0, v1, v2, v3, b1, b2, b3, h0, h1, h2, h3, z) \
    "mul " g0 ", " v0 "\n\t" "mov " b1 ", r1\n\t" "clr " b2 "\n\t" "clr " b3 "\n\t" \
    UK_ASM_COL(g1, v0, b1, b2, b3, z) UK_ASM_COL(g0, v1, b1, b2, b3, z) \
    "clr " h0 "\n\t" \
    UK_ASM_COL(g2, v0, b2, b3, h0, z) UK_ASM_COL(g1, v1, b2, b3, h0, z) \
    UK_ASM_COL(g0, v2, b2, b3, h0, z) \
    "clr " h1 "\n\t" \
    UK_ASM_COL(g3, v0, b3, h0, h1, z) UK_ASM_COL(g2, v1, b3, h0, h1, z) \
    UK_ASM_COL(g1, v2, b3, h0, h1, z) UK_ASM_COL(g0, v3, b3, h0, h1, z) \
    "clr " h2 "\n\t" \
    UK_ASM_COL(g3, v1, h0, h1, h2, z) UK_ASM_COL(g2, v2, h0, h1, h2, z) \
    UK_ASM_COL(g1, v3, h0, h1, h2, z) \
    "clr " h3 "\n\t" \
    UK_ASM_COL(g3, v2, h1, h2, h3, z) UK_ASM_COL(g2, v3, h1, h2, h3, z) \
    "mul " g3 ", " v3 "\n\t" "add " h2 ", r0\n\t" "adc " h3 ", r1\n\t" \
    "clr r1\n\t" \
    "sbrs " v3 ", 7\n\t" "rjmp 1f\n\t" \
    "sub " h0 ", " g0 "\n\t" "sbc " h1 ", " g1 "\n\t" "sbc " h2 ", " g2 "\n\t" "sbc " h3 ", " g3 "\n" \
    "1:\n\t"

// p0..p3 = bytes 2..5 of g x v (g unsigned 32 bits, v signed 16): floor(g v / 2^16) for
// |g v| < 2^42. Eight MULs; b1 scratch, z zero; clears r1.
#define UK_ASM_MUL_Q16_SHORT(g0, g1, g2, g3, v0, v1, b1, p0, p1, p2, p3, z) \
    "mul " g0 ", " v0 "\n\t" "mov " b1 ", r1\n\t" "clr " p0 "\n\t" "clr " p1 "\n\t" \
    UK_ASM_COL(g1, v0, b1, p0, p1, z) UK_ASM_COL(g0, v1, b1, p0, p1, z) \
    "clr " p2 "\n\t" \
    UK_ASM_COL(g2, v0, p0, p1, p2, z) UK_ASM_COL(g1, v1, p0, p1, p2, z) \
    "clr " p3 "\n\t" \
    UK_ASM_COL(g3, v0, p1, p2, p3, z) UK_ASM_COL(g2, v1, p1, p2, p3, z) \
    "mul " g3 ", " v1 "\n\t" "add " p2 ", r0\n\t" "adc " p3 ", r1\n\t" \
    "clr r1\n\t" \
    "sbrs " v1 ", 7\n\t" "rjmp 1f\n\t" \
    "sub " p0 ", " g0 "\n\t" "sbc " p1 ", " g1 "\n\t" "sbc " p2 ", " g2 "\n\t" "sbc " p3 ", " g3 "\n" \
    "1:\n\t"

// See above: floor(g v / 2^32), about 95 cycles.
UK_ALWAYS_INLINE int32_t mul_q16_q16(int32_t gain, int32_t value) {
    uint32_t hi;  // bytes 4..7
    uint8_t b1, b2, b3, z;
    asm("clr %[z]\n\t"
        UK_ASM_MUL_Q16_Q16("%A[g]", "%B[g]", "%C[g]", "%D[g]", "%A[v]", "%B[v]", "%C[v]", "%D[v]",
                           "%[b1]", "%[b2]", "%[b3]", "%A[h]", "%B[h]", "%C[h]", "%D[h]", "%[z]")
        : [h] "=&r"(hi), [b1] "=&r"(b1), [b2] "=&r"(b2), [b3] "=&r"(b3), [z] "=&r"(z)
        : [g] "r"(gain), [v] "r"(value));
    return static_cast<int32_t>(hi);
}

// See above: floor(g v / 2^16), about 45 cycles.
UK_ALWAYS_INLINE int32_t mul_q16_short(int32_t gain, int16_t v) {
    uint32_t out;  // bytes 2..5
    uint8_t b1, z;
    asm("clr %[z]\n\t"
        UK_ASM_MUL_Q16_SHORT("%A[g]", "%B[g]", "%C[g]", "%D[g]", "%A[v]", "%B[v]", "%[b1]",
                             "%A[o]", "%B[o]", "%C[o]", "%D[o]", "%[z]")
        : [o] "=&r"(out), [b1] "=&r"(b1), [z] "=&r"(z)
        : [g] "r"(gain), [v] "r"(v));
    return static_cast<int32_t>(out);
}
#else
int32_t mul_q16_short(int32_t gain, int16_t v);
#endif
UK_ALWAYS_INLINE int32_t mul_q16_q8(int32_t gain, int16_t v8) { return mul_q16_short(gain, v8) >> 8; }

// v >> 4 (arithmetic): unrolled on AVR, where -Os would loop four times over the four bytes.
#if defined(__AVR__)
UK_ALWAYS_INLINE int32_t sar4(int32_t v) {
    asm("asr %D0\n\t" "ror %C0\n\t" "ror %B0\n\t" "ror %A0\n\t"
        "asr %D0\n\t" "ror %C0\n\t" "ror %B0\n\t" "ror %A0\n\t"
        "asr %D0\n\t" "ror %C0\n\t" "ror %B0\n\t" "ror %A0\n\t"
        "asr %D0\n\t" "ror %C0\n\t" "ror %B0\n\t" "ror %A0"
        : "+r"(v));
    return v;
}
#else
UK_ALWAYS_INLINE int32_t sar4(int32_t v) { return v >> 4; }
#endif
UK_ALWAYS_INLINE int32_t mul_q16_q4(int32_t gain, int16_t v4) { return sar4(mul_q16_short(gain, v4)); }

// Little-endian stores kept out of line (each inline copy costs flash on AVR).
UK_NOINLINE void store_u16(uint8_t* p, uint16_t v);
UK_NOINLINE void store_u32(uint8_t* p, uint32_t v);

}  // namespace uk

#endif  // UK_FIXED_H
