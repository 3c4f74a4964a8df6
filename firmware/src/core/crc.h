// Checksums of the wire contract: CRC-16/MCRF4XX (frames) and CRC-32/IEEE (tables, uploads).
#ifndef UK_CRC_H
#define UK_CRC_H

#include <stdint.h>

#include "fixed.h"
#include "proto.h"

namespace uk {

// CRC-16/MCRF4XX: reflected poly 0x8408, init 0xFFFF, no final XOR (avr-libc _crc_ccitt_update).
static const uint16_t CRC16_INIT = 0xFFFF;
uint16_t crc16_update(uint16_t crc, uint8_t byte);
uint16_t crc16(const uint8_t* data, uint16_t len);

// CRC-32 (zlib): reflected poly 0xEDB88320, init 0xFFFFFFFF, final XOR 0xFFFFFFFF.
// crc32_update works on the running (not yet inverted) register; crc32_final inverts it.
static const uint32_t CRC32_INIT = 0xFFFFFFFFul;
uint32_t crc32_update(uint32_t reg, uint8_t byte);
// The same, inline (crc.cpp explains it): for loops that fold many bytes.
extern const uint32_t CRC32_NIBBLE[16];
extern const uint32_t CRC32_NIBBLE_SHR4[16];
UK_ALWAYS_INLINE uint32_t crc32_step(uint32_t reg, uint8_t byte) {
    const uint8_t x = static_cast<uint8_t>(static_cast<uint8_t>(reg) ^ byte);
    const uint8_t hi = static_cast<uint8_t>(x >> 4);
    const uint8_t b = static_cast<uint8_t>((hi ^ static_cast<uint8_t>(x << 2)) & 15u);
    return (reg >> 8) ^ static_cast<uint32_t>(UK_READ_I32(&CRC32_NIBBLE_SHR4[x & 15u])) ^
           static_cast<uint32_t>(UK_READ_I32(&CRC32_NIBBLE[b]));
}
inline uint32_t crc32_final(uint32_t reg) { return reg ^ 0xFFFFFFFFul; }
uint32_t crc32(const uint8_t* data, uint16_t len);

}  // namespace uk

#endif  // UK_CRC_H
