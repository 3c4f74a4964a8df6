// Checksums of the wire contract: CRC-16/MCRF4XX (frames) and CRC-32/IEEE (tables, uploads).
#ifndef UK_CRC_H
#define UK_CRC_H

#include <stdint.h>

namespace uk {

// CRC-16/MCRF4XX: reflected poly 0x8408, init 0xFFFF, no final XOR (avr-libc _crc_ccitt_update).
static const uint16_t CRC16_INIT = 0xFFFF;
uint16_t crc16_update(uint16_t crc, uint8_t byte);
uint16_t crc16(const uint8_t* data, uint16_t len);

// CRC-32 (zlib): reflected poly 0xEDB88320, init 0xFFFFFFFF, final XOR 0xFFFFFFFF.
// crc32_update works on the running (not yet inverted) register; crc32_final inverts it.
static const uint32_t CRC32_INIT = 0xFFFFFFFFul;
uint32_t crc32_update(uint32_t reg, uint8_t byte);
inline uint32_t crc32_final(uint32_t reg) { return reg ^ 0xFFFFFFFFul; }
uint32_t crc32(const uint8_t* data, uint16_t len);

}  // namespace uk

#endif  // UK_CRC_H
