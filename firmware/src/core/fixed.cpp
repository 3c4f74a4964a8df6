// Out-of-line helpers of fixed.h: 64-bit shift and little-endian stores.
#include "fixed.h"

namespace uk {

// See fixed.h. Whole bytes first (register moves on AVR), then single bits: no variable-count
// 32-bit shifts, which avr-gcc turns into a loop per bit on each half.
U64 shl64(U64 v, uint8_t s) {
    if (s >= 64) {
        v.hi = v.lo = 0;
        return v;
    }
    for (; s >= 8; s = static_cast<uint8_t>(s - 8u)) {
        v.hi = (v.hi << 8) | (v.lo >> 24);
        v.lo <<= 8;
    }
    for (; s != 0; --s) {
        v.hi = (v.hi << 1) | (v.lo >> 31);
        v.lo <<= 1;
    }
    return v;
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
