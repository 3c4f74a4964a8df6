// Test helper: writes trajectory tables (trajectory.md) so tests can build their own cases.
#ifndef UK_TEST_TABLE_BUILDER_H
#define UK_TEST_TABLE_BUILDER_H

#include <stdint.h>

#include <vector>

#include "core/crc.h"

namespace test {

struct Seg {
    uint8_t kind;  // 0 SLOPE, 1 CURVE, 2 KEEP, 3 SLOPE_CURVE
    uint32_t ticks;
    int64_t slope;
    int64_t curve;
};

// Append a LEB128 uvarint.
inline void put_uvarint(std::vector<uint8_t>& out, uint64_t v) {
    while (v >= 0x80) {
        out.push_back(static_cast<uint8_t>(v | 0x80));
        v >>= 7;
    }
    out.push_back(static_cast<uint8_t>(v));
}

// Append a zigzag svarint.
inline void put_svarint(std::vector<uint8_t>& out, int64_t v) {
    const uint64_t u = (static_cast<uint64_t>(v) << 1) ^ static_cast<uint64_t>(v >> 63);
    put_uvarint(out, u);
}

// Encode one wheel's segment stream.
inline std::vector<uint8_t> encode_stream(const std::vector<Seg>& segs) {
    std::vector<uint8_t> out;
    for (const Seg& s : segs) {
        put_uvarint(out, (static_cast<uint64_t>(s.ticks) << 2) | s.kind);
        if (s.kind == 0 || s.kind == 3) put_svarint(out, s.slope);
        if (s.kind == 1 || s.kind == 3) put_svarint(out, s.curve);
    }
    return out;
}

inline void put_le(std::vector<uint8_t>& out, uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
}

// A whole table: header, both streams, CRC-32.
inline std::vector<uint8_t> build_table(const std::vector<Seg>& left, const std::vector<Seg>& right,
                                        uint32_t total_ticks, uint8_t slope_shift = 0,
                                        uint8_t curve_shift = 0, uint32_t period_us = 10000,
                                        uint16_t counts_per_rev = 1440) {
    const std::vector<uint8_t> l = encode_stream(left), r = encode_stream(right);
    std::vector<uint8_t> t = {'U', 'K', 'T', 'B', 2, 36, slope_shift, curve_shift};
    put_le(t, period_us, 4);
    put_le(t, counts_per_rev, 2);
    put_le(t, 0, 2);
    put_le(t, 30000, 4);
    put_le(t, 200000, 4);
    put_le(t, total_ticks, 4);
    put_le(t, left.size(), 2);
    put_le(t, right.size(), 2);
    put_le(t, l.size(), 2);
    put_le(t, r.size(), 2);
    t.insert(t.end(), l.begin(), l.end());
    t.insert(t.end(), r.begin(), r.end());
    put_le(t, uk::crc32(t.data(), static_cast<uint16_t>(t.size())), 4);
    return t;
}

}  // namespace test

#endif  // UK_TEST_TABLE_BUILDER_H
