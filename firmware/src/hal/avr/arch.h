// What the portable core takes from the AVR: flash tables (PROGMEM and their readers), avr-libc's
// CRC-16 byte step, and the 64-bit add, subtract and halving as carry chains. The core includes
// this header only when __AVR__ is defined; every item has a portable twin beside its use in
// src/core/.
#ifndef UK_HAL_AVR_ARCH_H
#define UK_HAL_AVR_ARCH_H

#if defined(__AVR__)

#include <avr/pgmspace.h>
#include <stdint.h>
#include <util/crc16.h>

// Tables in flash, read a byte or a 32-bit word at a time (core/proto.h).
#define UK_PROGMEM PROGMEM
#define UK_READ_U8(p) pgm_read_byte(p)
#define UK_READ_I32(p) static_cast<int32_t>(pgm_read_dword(p))

// The ATmega2560's port G input register macro PING would rewrite MsgType::PING; the portable
// core never touches port G, so drop the macro in every file that includes this header.
#ifdef PING
#undef PING
#endif

namespace uk {
namespace arch {

// Fold one byte into a CRC-16/MCRF4XX register (core/crc.cpp: crc16_update's portable form).
inline uint16_t crc16_update(uint16_t crc, uint8_t byte) { return _crc_ccitt_update(crc, byte); }

// (hi:lo) += (bhi:blo) mod 2^64. Equals core/fixed.h's portable add64 (lo + blo, then hi + bhi +
// the carry); it exists because avr-gcc computes that carry with a 32-bit compare and branch,
// where the chip adds eight bytes with one add-with-carry chain (8 cycles).
inline __attribute__((always_inline)) void add64(uint32_t& lo, uint32_t& hi, uint32_t blo,
                                                 uint32_t bhi) {
    asm("add %A[al], %A[bl]\n\t"
        "adc %B[al], %B[bl]\n\t"
        "adc %C[al], %C[bl]\n\t"
        "adc %D[al], %D[bl]\n\t"
        "adc %A[ah], %A[bh]\n\t"
        "adc %B[ah], %B[bh]\n\t"
        "adc %C[ah], %C[bh]\n\t"
        "adc %D[ah], %D[bh]"
        : [al] "+r"(lo), [ah] "+r"(hi)
        : [bl] "r"(blo), [bh] "r"(bhi));
}

// (hi:lo) -= (bhi:blo) mod 2^64: one subtract-with-carry chain (core/executor.cpp's channel-mode
// entries; its portable twin is beside them).
inline __attribute__((always_inline)) void sub64(uint32_t& lo, uint32_t& hi, uint32_t blo,
                                                 uint32_t bhi) {
    asm("sub %A[al], %A[bl]\n\t"
        "sbc %B[al], %B[bl]\n\t"
        "sbc %C[al], %C[bl]\n\t"
        "sbc %D[al], %D[bl]\n\t"
        "sbc %A[ah], %A[bh]\n\t"
        "sbc %B[ah], %B[bh]\n\t"
        "sbc %C[ah], %C[bh]\n\t"
        "sbc %D[ah], %D[bh]"
        : [al] "+r"(lo), [ah] "+r"(hi)
        : [bl] "r"(blo), [bh] "r"(bhi));
}

// (hi:lo) >>= 1, arithmetic (the sign bit kept): one shift-and-rotate chain (core/executor.cpp,
// as sub64).
inline __attribute__((always_inline)) void halve64(uint32_t& lo, uint32_t& hi) {
    asm("asr %D[h]\n\t"
        "ror %C[h]\n\t"
        "ror %B[h]\n\t"
        "ror %A[h]\n\t"
        "ror %D[l]\n\t"
        "ror %C[l]\n\t"
        "ror %B[l]\n\t"
        "ror %A[l]"
        : [l] "+r"(lo), [h] "+r"(hi));
}

}  // namespace arch
}  // namespace uk

#endif  // __AVR__
#endif  // UK_HAL_AVR_ARCH_H
