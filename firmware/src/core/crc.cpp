// CRC implementations: CRC-16 bitwise (avr-libc's on AVR, hal/avr/arch.h), CRC-32 a byte at a
// time from two 16-entry nibble tables (flash is scarcer than cycles outside the tick).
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

// CRC-32 of each 4-bit value (reflected polynomial 0xEDB88320, four bit steps each), and the same
// shifted right by 4: folding a byte is then two table reads, no 32-bit shift but by whole bytes
// (128 bytes of flash, ~6x faster than eight bit steps on AVR).
extern const uint32_t CRC32_NIBBLE[16] UK_PROGMEM = {
    0x00000000ul, 0x1DB71064ul, 0x3B6E20C8ul, 0x26D930ACul, 0x76DC4190ul, 0x6B6B51F4ul,
    0x4DB26158ul, 0x5005713Cul, 0xEDB88320ul, 0xF00F9344ul, 0xD6D6A3E8ul, 0xCB61B38Cul,
    0x9B64C2B0ul, 0x86D3D2D4ul, 0xA00AE278ul, 0xBDBDF21Cul};
extern const uint32_t CRC32_NIBBLE_SHR4[16] UK_PROGMEM = {
    0x00000000ul, 0x01DB7106ul, 0x03B6E20Cul, 0x026D930Aul, 0x076DC419ul, 0x06B6B51Ful,
    0x04DB2615ul, 0x05005713ul, 0x0EDB8832ul, 0x0F00F934ul, 0x0D6D6A3Eul, 0x0CB61B38ul,
    0x09B64C2Bul, 0x086D3D2Dul, 0x0A00AE27ul, 0x0BDBDF21ul};

// Fold one byte into a CRC-32 register (reflected). Two nibble steps, r1 = (r >> 4) ^ T[r & 15]
// and r2 = (r1 >> 4) ^ T[r1 & 15], give r2 = (r >> 8) ^ (T[a] >> 4) ^ T[b] with a = r & 15 and
// b = ((r >> 4) ^ T[a]) & 15, where T[a] & 15 = (a & 3) << 2 (T is linear in a: T[1], T[2],
// T[4], T[8] end in 4, 8, 0, 0).
uint32_t crc32_update(uint32_t reg, uint8_t byte) { return crc32_step(reg, byte); }

// CRC-32 of a buffer.
uint32_t crc32(const uint8_t* data, uint16_t len) {
    uint32_t reg = CRC32_INIT;
    for (uint16_t i = 0; i < len; ++i) reg = crc32_update(reg, data[i]);
    return crc32_final(reg);
}

}  // namespace uk
