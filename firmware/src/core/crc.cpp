// CRC implementations: CRC-16 bitwise (avr-libc's on AVR, hal/avr/arch.h), CRC-32 a nibble at a
// time from a 16-entry table (flash is scarcer than cycles outside the tick).
#include "crc.h"

#include "proto.h"

namespace uk {

// Fold one byte into a CRC-16/MCRF4XX register.
uint16_t crc16_update(uint16_t crc, uint8_t byte) {
#if defined(__AVR__)
    return arch::crc16_update(crc, byte);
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

// CRC-32 of each 4-bit value (reflected polynomial 0xEDB88320, four bit steps each): folding a
// byte is then two lookups instead of eight bit steps (64 bytes of flash, ~4x faster on AVR).
const uint32_t CRC32_NIBBLE[16] UK_PROGMEM = {
    0x00000000ul, 0x1DB71064ul, 0x3B6E20C8ul, 0x26D930ACul, 0x76DC4190ul, 0x6B6B51F4ul,
    0x4DB26158ul, 0x5005713Cul, 0xEDB88320ul, 0xF00F9344ul, 0xD6D6A3E8ul, 0xCB61B38Cul,
    0x9B64C2B0ul, 0x86D3D2D4ul, 0xA00AE278ul, 0xBDBDF21Cul};

// Fold one byte into a CRC-32 register (reflected, a nibble at a time).
uint32_t crc32_update(uint32_t reg, uint8_t byte) {
    reg ^= byte;
    reg = (reg >> 4) ^ static_cast<uint32_t>(UK_READ_I32(&CRC32_NIBBLE[reg & 15u]));
    reg = (reg >> 4) ^ static_cast<uint32_t>(UK_READ_I32(&CRC32_NIBBLE[reg & 15u]));
    return reg;
}

// CRC-32 of a buffer.
uint32_t crc32(const uint8_t* data, uint16_t len) {
    uint32_t reg = CRC32_INIT;
    for (uint16_t i = 0; i < len; ++i) reg = crc32_update(reg, data[i]);
    return crc32_final(reg);
}

}  // namespace uk
