// Fixed-point multiply used by the controller (see fixed.h for the contract).
#include "fixed.h"

namespace uk {

#if defined(__AVR__)
// See fixed.h. With v read as unsigned (vu = v + 2^32 when v < 0), g v = g vu - [v < 0] g 2^32:
// the unsigned product from sixteen 8 x 8 MULs, each added at its byte position with the carry
// carried up to byte 7 (bytes 0..3 only feed carries), then g taken off bytes 4..7 for a negative
// v. |g v| < 2^57, so bytes 4..7 are exactly floor(g v / 2^32). One asm block: ~110 cycles.
int32_t mul_q16_q16(int32_t gain, int32_t value) {
    uint32_t hi;  // bytes 4..7
    uint32_t lo;  // bytes 0..3 (byte 0 unused)
    uint8_t z;
    asm("clr %[z]\n\t"
        // Products that do not overlap: positions 0, 2, 4, 6.
        "mul %A[g], %A[v]\n\t"  "movw %A[l], r0\n\t"
        "mul %B[g], %B[v]\n\t"  "movw %C[l], r0\n\t"
        "mul %C[g], %C[v]\n\t"  "movw %A[h], r0\n\t"
        "mul %D[g], %D[v]\n\t"  "movw %C[h], r0\n\t"
        // Position 1.
        "mul %B[g], %A[v]\n\t"
        "add %B[l], r0\n\t" "adc %C[l], r1\n\t" "adc %D[l], %[z]\n\t"
        "adc %A[h], %[z]\n\t" "adc %B[h], %[z]\n\t" "adc %C[h], %[z]\n\t" "adc %D[h], %[z]\n\t"
        "mul %A[g], %B[v]\n\t"
        "add %B[l], r0\n\t" "adc %C[l], r1\n\t" "adc %D[l], %[z]\n\t"
        "adc %A[h], %[z]\n\t" "adc %B[h], %[z]\n\t" "adc %C[h], %[z]\n\t" "adc %D[h], %[z]\n\t"
        // Position 2.
        "mul %C[g], %A[v]\n\t"
        "add %C[l], r0\n\t" "adc %D[l], r1\n\t"
        "adc %A[h], %[z]\n\t" "adc %B[h], %[z]\n\t" "adc %C[h], %[z]\n\t" "adc %D[h], %[z]\n\t"
        "mul %A[g], %C[v]\n\t"
        "add %C[l], r0\n\t" "adc %D[l], r1\n\t"
        "adc %A[h], %[z]\n\t" "adc %B[h], %[z]\n\t" "adc %C[h], %[z]\n\t" "adc %D[h], %[z]\n\t"
        // Position 3.
        "mul %D[g], %A[v]\n\t"
        "add %D[l], r0\n\t" "adc %A[h], r1\n\t"
        "adc %B[h], %[z]\n\t" "adc %C[h], %[z]\n\t" "adc %D[h], %[z]\n\t"
        "mul %C[g], %B[v]\n\t"
        "add %D[l], r0\n\t" "adc %A[h], r1\n\t"
        "adc %B[h], %[z]\n\t" "adc %C[h], %[z]\n\t" "adc %D[h], %[z]\n\t"
        "mul %B[g], %C[v]\n\t"
        "add %D[l], r0\n\t" "adc %A[h], r1\n\t"
        "adc %B[h], %[z]\n\t" "adc %C[h], %[z]\n\t" "adc %D[h], %[z]\n\t"
        "mul %A[g], %D[v]\n\t"
        "add %D[l], r0\n\t" "adc %A[h], r1\n\t"
        "adc %B[h], %[z]\n\t" "adc %C[h], %[z]\n\t" "adc %D[h], %[z]\n\t"
        // Position 4.
        "mul %D[g], %B[v]\n\t"
        "add %A[h], r0\n\t" "adc %B[h], r1\n\t" "adc %C[h], %[z]\n\t" "adc %D[h], %[z]\n\t"
        "mul %B[g], %D[v]\n\t"
        "add %A[h], r0\n\t" "adc %B[h], r1\n\t" "adc %C[h], %[z]\n\t" "adc %D[h], %[z]\n\t"
        // Position 5.
        "mul %D[g], %C[v]\n\t"
        "add %B[h], r0\n\t" "adc %C[h], r1\n\t" "adc %D[h], %[z]\n\t"
        "mul %C[g], %D[v]\n\t"
        "add %B[h], r0\n\t" "adc %C[h], r1\n\t" "adc %D[h], %[z]\n\t"
        // A negative v: take g off bytes 4..7.
        "sbrs %D[v], 7\n\t"
        "rjmp 1f\n\t"
        "sub %A[h], %A[g]\n\t" "sbc %B[h], %B[g]\n\t" "sbc %C[h], %C[g]\n\t" "sbc %D[h], %D[g]\n"
        "1:\n\t"
        "clr r1"
        : [h] "=&r"(hi), [l] "=&r"(lo), [z] "=&r"(z)
        : [g] "r"(gain), [v] "r"(value));
    (void)lo;
    return static_cast<int32_t>(hi);
}

// See fixed.h. As mul_q16_q16 with a 16-bit v: g v = g vu - [v < 0] g 2^16, eight MULs; bytes
// 2..5 of the 48-bit product are floor(g v / 2^16) (|g v| < 2^42). ~60 cycles.
int32_t mul_q16_short(int32_t gain, int16_t v) {
    uint32_t out;  // bytes 2..5
    uint8_t b1;    // byte 1 (carries only)
    uint8_t z;
    asm("clr %[z]\n\t"
        "mul %A[g], %A[v]\n\t"  "mov %[t], r1\n\t"
        "mul %C[g], %A[v]\n\t"  "movw %A[o], r0\n\t"
        "mul %D[g], %B[v]\n\t"  "movw %C[o], r0\n\t"
        // Position 1.
        "mul %B[g], %A[v]\n\t"
        "add %[t], r0\n\t" "adc %A[o], r1\n\t" "adc %B[o], %[z]\n\t" "adc %C[o], %[z]\n\t" "adc %D[o], %[z]\n\t"
        "mul %A[g], %B[v]\n\t"
        "add %[t], r0\n\t" "adc %A[o], r1\n\t" "adc %B[o], %[z]\n\t" "adc %C[o], %[z]\n\t" "adc %D[o], %[z]\n\t"
        // Position 2.
        "mul %B[g], %B[v]\n\t"
        "add %A[o], r0\n\t" "adc %B[o], r1\n\t" "adc %C[o], %[z]\n\t" "adc %D[o], %[z]\n\t"
        // Position 3.
        "mul %D[g], %A[v]\n\t"
        "add %B[o], r0\n\t" "adc %C[o], r1\n\t" "adc %D[o], %[z]\n\t"
        "mul %C[g], %B[v]\n\t"
        "add %B[o], r0\n\t" "adc %C[o], r1\n\t" "adc %D[o], %[z]\n\t"
        // A negative v: take g off bytes 2..5.
        "sbrs %B[v], 7\n\t"
        "rjmp 1f\n\t"
        "sub %A[o], %A[g]\n\t" "sbc %B[o], %B[g]\n\t" "sbc %C[o], %C[g]\n\t" "sbc %D[o], %D[g]\n"
        "1:\n\t"
        "clr r1"
        : [o] "=&r"(out), [t] "=&r"(b1), [z] "=&r"(z)
        : [g] "r"(gain), [v] "r"(v));
    (void)b1;
    return static_cast<int32_t>(out);
}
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
