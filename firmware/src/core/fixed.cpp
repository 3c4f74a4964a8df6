// Out-of-line helpers of fixed.h: 64-bit shift and little-endian stores.
#include "fixed.h"

namespace uk {

// See fixed.h.
U64 shl64(U64 v, uint8_t s) {
    U64 r;
    if (s == 0) return v;
    if (s >= 64) {
        r.hi = r.lo = 0;
    } else if (s >= 32) {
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
