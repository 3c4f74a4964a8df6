// Fixed-point multiply used by the controller (see fixed.h for the contract).
#include "fixed.h"

namespace uk {

#if defined(__AVR__)
// Column-wise ("product scanning") 8 x 8 multiplies: every byte product a_i b_j of column i + j
// is added into a three-byte window at that column (its sum, carries included, stays below 2^24),
// so no carry runs further than two bytes. A signed v is read as unsigned (vu = v + 2^32 or
// v + 2^16 when negative), and g is then taken off the bytes at 2^32 or 2^16:
// g v = g vu - [v < 0] g 2^32 (or 2^16).
#define UK_COL(a, b, c0, c1, c2) \
    "mul " a ", " b "\n\t" "add " c0 ", r0\n\t" "adc " c1 ", r1\n\t" "adc " c2 ", %[z]\n\t"

// See fixed.h. Bytes 4..7 of the 64-bit product are floor(g v / 2^32) (|g v| < 2^57):
// sixteen MULs, about 95 cycles.
int32_t mul_q16_q16(int32_t gain, int32_t value) {
    uint32_t hi;  // bytes 4..7
    uint8_t b1, b2, b3, z;
    asm("clr %[z]\n\t"
        "mul %A[g], %A[v]\n\t" "mov %[b1], r1\n\t" "clr %[b2]\n\t" "clr %[b3]\n\t"
        UK_COL("%B[g]", "%A[v]", "%[b1]", "%[b2]", "%[b3]")
        UK_COL("%A[g]", "%B[v]", "%[b1]", "%[b2]", "%[b3]")
        "clr %A[h]\n\t"
        UK_COL("%C[g]", "%A[v]", "%[b2]", "%[b3]", "%A[h]")
        UK_COL("%B[g]", "%B[v]", "%[b2]", "%[b3]", "%A[h]")
        UK_COL("%A[g]", "%C[v]", "%[b2]", "%[b3]", "%A[h]")
        "clr %B[h]\n\t"
        UK_COL("%D[g]", "%A[v]", "%[b3]", "%A[h]", "%B[h]")
        UK_COL("%C[g]", "%B[v]", "%[b3]", "%A[h]", "%B[h]")
        UK_COL("%B[g]", "%C[v]", "%[b3]", "%A[h]", "%B[h]")
        UK_COL("%A[g]", "%D[v]", "%[b3]", "%A[h]", "%B[h]")
        "clr %C[h]\n\t"
        UK_COL("%D[g]", "%B[v]", "%A[h]", "%B[h]", "%C[h]")
        UK_COL("%C[g]", "%C[v]", "%A[h]", "%B[h]", "%C[h]")
        UK_COL("%B[g]", "%D[v]", "%A[h]", "%B[h]", "%C[h]")
        "clr %D[h]\n\t"
        UK_COL("%D[g]", "%C[v]", "%B[h]", "%C[h]", "%D[h]")
        UK_COL("%C[g]", "%D[v]", "%B[h]", "%C[h]", "%D[h]")
        "mul %D[g], %D[v]\n\t" "add %C[h], r0\n\t" "adc %D[h], r1\n\t"
        "sbrs %D[v], 7\n\t"
        "rjmp 1f\n\t"
        "sub %A[h], %A[g]\n\t" "sbc %B[h], %B[g]\n\t" "sbc %C[h], %C[g]\n\t" "sbc %D[h], %D[g]\n"
        "1:\n\t"
        "clr r1"
        : [h] "=&r"(hi), [b1] "=&r"(b1), [b2] "=&r"(b2), [b3] "=&r"(b3), [z] "=&r"(z)
        : [g] "r"(gain), [v] "r"(value));
    return static_cast<int32_t>(hi);
}

// See fixed.h. Bytes 2..5 of the 48-bit product are floor(g v / 2^16) (|g v| < 2^42): eight
// MULs, about 45 cycles.
int32_t mul_q16_short(int32_t gain, int16_t v) {
    uint32_t out;  // bytes 2..5
    uint8_t b1, z;
    asm("clr %[z]\n\t"
        "mul %A[g], %A[v]\n\t" "mov %[b1], r1\n\t" "clr %A[o]\n\t" "clr %B[o]\n\t"
        UK_COL("%B[g]", "%A[v]", "%[b1]", "%A[o]", "%B[o]")
        UK_COL("%A[g]", "%B[v]", "%[b1]", "%A[o]", "%B[o]")
        "clr %C[o]\n\t"
        UK_COL("%C[g]", "%A[v]", "%A[o]", "%B[o]", "%C[o]")
        UK_COL("%B[g]", "%B[v]", "%A[o]", "%B[o]", "%C[o]")
        "clr %D[o]\n\t"
        UK_COL("%D[g]", "%A[v]", "%B[o]", "%C[o]", "%D[o]")
        UK_COL("%C[g]", "%B[v]", "%B[o]", "%C[o]", "%D[o]")
        "mul %D[g], %B[v]\n\t" "add %C[o], r0\n\t" "adc %D[o], r1\n\t"
        "sbrs %B[v], 7\n\t"
        "rjmp 1f\n\t"
        "sub %A[o], %A[g]\n\t" "sbc %B[o], %B[g]\n\t" "sbc %C[o], %C[g]\n\t" "sbc %D[o], %D[g]\n"
        "1:\n\t"
        "clr r1"
        : [o] "=&r"(out), [b1] "=&r"(b1), [z] "=&r"(z)
        : [g] "r"(gain), [v] "r"(v));
    return static_cast<int32_t>(out);
}
#undef UK_COL
#else
// See fixed.h. With g = gh 2^16 + gl and v = vh 2^16 + vl (gl, vl unsigned), g v = gh vh 2^32 +
// (gh vl + gl vh) 2^16 + gl vl, and floor((m 2^16 + l) / 2^32) = floor((m + floor(l / 2^16)) / 2^16).
int32_t mul_q16_q16(int32_t gain, int32_t value) {
    const uint16_t gh = static_cast<uint16_t>(static_cast<uint32_t>(gain) >> 16);  // gain >= 0
    const uint16_t gl = static_cast<uint16_t>(gain);
    const int16_t vh = static_cast<int16_t>(value >> 16);  // arithmetic shift: floor
    const uint16_t vl = static_cast<uint16_t>(value);
    const int32_t high = mul_us(gh, vh);
    const int32_t mid = static_cast<int32_t>(mul_uu(gh, vl)) + mul_us(gl, vh);
    const uint32_t low = mul_uu(gl, vl);
    return high + ((mid + static_cast<int32_t>(low >> 16)) >> 16);
}

// See fixed.h. g v = gh v 2^16 + gl v and, for n <= 16,
// floor((a 2^16 + b) / 2^(16 + n)) = floor((a + floor(b / 2^16)) / 2^n).
int32_t mul_q16_short(int32_t gain, int16_t v) {
    const uint16_t gh = static_cast<uint16_t>(static_cast<uint32_t>(gain) >> 16);
    const uint16_t gl = static_cast<uint16_t>(gain);
    return mul_us(gh, v) + (mul_us(gl, v) >> 16);
}
#endif

// See fixed.h.
U64 shl64(U64 v, uint8_t s) {
    U64 r;
    if (s == 0) return v;
    if (s >= 32) {
        r.hi = v.lo << (s - 32u);
        r.lo = 0;
    } else {
        r.hi = (v.hi << s) | (v.lo >> (32u - s));
        r.lo = v.lo << s;
    }
    return r;
}

// See fixed.h.
void store_u16(uint8_t* p, uint16_t v) {
    p[0] = static_cast<uint8_t>(v);
    p[1] = static_cast<uint8_t>(v >> 8);
}

// See fixed.h.
void store_u32(uint8_t* p, uint32_t v) {
    store_u16(p, static_cast<uint16_t>(v));
    store_u16(p + 2, static_cast<uint16_t>(v >> 16));
}

}  // namespace uk
