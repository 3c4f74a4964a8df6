// Bitwise CRC implementations (no tables: flash is scarcer than cycles outside the tick).
#include "crc.h"

#if defined(__AVR__)
#include <util/crc16.h>
#endif

namespace uk {

// Fold one byte into a CRC-16/MCRF4XX register.
uint16_t crc16_update(uint16_t crc, uint8_t byte) {
#if defined(__AVR__)
    return _crc_ccitt_update(crc, byte);
#else
    uint8_t x = static_cast<uint8_t>(byte ^ (crc & 0xFFu));
    x = static_cast<uint8_t>(x ^ (x << 4));
    return static_cast<uint16_t>(((static_cast<uint16_t>(x) << 8) | (crc >> 8)) ^ (x >> 4) ^
                                 (static_cast<uint16_t>(x) << 3));
#endif
}

// CRC-16/MCRF4XX of a buffer.
uint16_t crc16(const uint8_t* data, uint16_t len) {
    uint16_t crc = CRC16_INIT;
    for (uint16_t i = 0; i < len; ++i) crc = crc16_update(crc, data[i]);
    return crc;
}

// Fold one byte into a CRC-32 register (reflected, bit at a time).
uint32_t crc32_update(uint32_t reg, uint8_t byte) {
    reg ^= byte;
    for (uint8_t bit = 0; bit < 8; ++bit) {
        const uint32_t mask = static_cast<uint32_t>(-static_cast<int32_t>(reg & 1u));
        reg = (reg >> 1) ^ (0xEDB88320ul & mask);
    }
    return reg;
}

// CRC-32 of a buffer.
uint32_t crc32(const uint8_t* data, uint16_t len) {
    uint32_t reg = CRC32_INIT;
    for (uint16_t i = 0; i < len; ++i) reg = crc32_update(reg, data[i]);
    return crc32_final(reg);
}

}  // namespace uk
