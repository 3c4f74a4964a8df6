// Fixed-point multiply used by the controller (see fixed.h for the contract).
#include "fixed.h"

namespace uk {

// See fixed.h.
UK_NOINLINE int32_t mul_q16_q16(int32_t gain, int32_t value) {
    const int16_t gh = static_cast<int16_t>(gain >> 16);
    const uint16_t gl = static_cast<uint16_t>(gain & 0xFFFF);
    const int16_t vh = static_cast<int16_t>(value >> 16);  // arithmetic shift: floor
    const uint16_t vl = static_cast<uint16_t>(value & 0xFFFF);
    const int32_t high = static_cast<int32_t>(gh) * vh;
    const int32_t mid = static_cast<int32_t>(gh) * static_cast<int32_t>(vl) +
                        static_cast<int32_t>(gl) * static_cast<int32_t>(vh);
    const uint32_t low = static_cast<uint32_t>(gl) * vl;
    return high + ((mid + static_cast<int32_t>(low >> 16)) >> 16);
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
