// Fixed-point multiply used by the controller (see fixed.h for the contract).
#include "fixed.h"

namespace uk {

#if !defined(__AVR__)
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
