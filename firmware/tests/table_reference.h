// Test helper: trajectory.md section 8 written out plainly (the whole table in RAM, 64-bit
// arithmetic), the oracle that the firmware's incremental TableValidator is compared with, and a
// set of tables failing each check of section 8 (and testing their order).
#ifndef UK_TEST_TABLE_REFERENCE_H
#define UK_TEST_TABLE_REFERENCE_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <vector>

#include "core/crc.h"
#include "core/table.h"
#include "table_builder.h"

namespace test {

using uk::TABLE_CRC;
using uk::TABLE_DURATION;
using uk::TABLE_HEADER;
using uk::TABLE_MAGIC;
using uk::TABLE_OK;
using uk::TABLE_SIZE;
using uk::TABLE_STREAM_LENGTH;
using uk::TABLE_VARINT;
using uk::TABLE_VERSION;
using uk::TableCheck;

// Little-endian reads from a RAM table.
inline uint32_t ref_le(const uint8_t* t, size_t offset, int bytes) {
    uint32_t v = 0;
    for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | t[offset + static_cast<size_t>(i)];
    return v;
}

// One uvarint at *pos, never past `end`; false on the `varint` error.
inline bool ref_uvarint(const uint8_t* t, size_t* pos, size_t end, uint64_t* out) {
    uint64_t v = 0;
    for (int i = 0; i < 10; ++i) {
        if (*pos >= end) return false;
        const uint8_t b = t[(*pos)++];
        if (i == 9 && b > 1) return false;
        v |= static_cast<uint64_t>(b & 0x7F) << (7 * i);
        if ((b & 0x80) == 0) {
            *out = v;
            return true;
        }
    }
    return false;
}

// Step 4: a header field outside its range.
inline bool ref_header_bad(const uint8_t* t) {
    const uint32_t period = ref_le(t, 8, 4);
    if (t[6] > 40 || t[7] > 40 || period < 100 || period > 1000000) return true;
    if (ref_le(t, 12, 2) == 0) return true;  // offset 14: right_radius_delta_um, any i16
    for (size_t o = 16; o < 28; o += 4) {
        if (ref_le(t, o, 4) == 0) return true;
    }
    for (size_t o = 28; o < 36; o += 2) {
        if (ref_le(t, o, 2) == 0) return true;
    }
    return false;
}

// Step 6 for one wheel.
inline TableCheck ref_stream(const uint8_t* t, int wheel) {
    const size_t left_bytes = ref_le(t, 32, 2);
    size_t pos = 36 + (wheel ? left_bytes : 0);
    const size_t end = pos + ref_le(t, 32 + 2 * static_cast<size_t>(wheel), 2);
    const uint32_t segments = ref_le(t, 28 + 2 * static_cast<size_t>(wheel), 2);
    uint64_t total = 0;
    for (uint32_t i = 0; i < segments; ++i) {
        uint64_t head, payload;
        if (!ref_uvarint(t, &pos, end, &head)) return TABLE_VARINT;
        const uint64_t n = head >> 2;
        if (n == 0 || n >= (1ull << 32)) return TABLE_DURATION;
        const int kind = static_cast<int>(head & 3);
        const int payloads = kind == 2 ? 0 : (kind == 3 ? 2 : 1);
        for (int p = 0; p < payloads; ++p) {
            if (!ref_uvarint(t, &pos, end, &payload)) return TABLE_VARINT;
        }
        total += n;
    }
    if (pos != end) return TABLE_STREAM_LENGTH;
    if (total != ref_le(t, 24, 4)) return TABLE_DURATION;
    return TABLE_OK;
}

// The first failed check of section 8 for a whole table (check_crc = false skips step 5).
inline TableCheck reference_check(const uint8_t* t, size_t size, bool check_crc = true) {
    if (size < 40) return TABLE_SIZE;
    if (memcmp(t, "UKTB", 4) != 0) return TABLE_MAGIC;
    if (t[4] != 2 || t[5] != 36) return TABLE_VERSION;
    if (ref_header_bad(t)) return TABLE_HEADER;
    if (40u + ref_le(t, 32, 2) + ref_le(t, 34, 2) != size) return TABLE_SIZE;
    if (check_crc && uk::crc32(t, static_cast<uint16_t>(size - 4)) != ref_le(t, size - 4, 4)) {
        return TABLE_CRC;
    }
    for (int w = 0; w < 2; ++w) {
        const TableCheck c = ref_stream(t, w);
        if (c != TABLE_OK) return c;
    }
    return TABLE_OK;
}

// Feed a table to a TableValidator in chunks of `chunk` bytes, as an upload arrives.
inline TableCheck chunked_check(const uint8_t* t, size_t size, size_t chunk,
                                bool check_crc = true) {
    uk::TableValidator v;
    v.begin(static_cast<uint16_t>(size));
    for (size_t off = 0; off < size; off += chunk) {
        const size_t n = size - off < chunk ? size - off : chunk;
        for (size_t i = 0; i < n; ++i) v.feed(t[off + i]);
    }
    return v.finish(check_crc);
}

// Set a little-endian field of a table.
inline void set_le(std::vector<uint8_t>& t, size_t offset, uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i)
        t[offset + static_cast<size_t>(i)] = static_cast<uint8_t>(v >> (8 * i));
}

// Recompute a table's trailing CRC-32 (tables of at least 4 bytes).
inline std::vector<uint8_t> fix_crc(std::vector<uint8_t> t) {
    set_le(t, t.size() - 4, uk::crc32(t.data(), static_cast<uint16_t>(t.size() - 4)), 4);
    return t;
}

// The header of `base` with other streams, segment counts and total_ticks (CRC recomputed).
inline std::vector<uint8_t> with_streams(const std::vector<uint8_t>& base,
                                         const std::vector<uint8_t>& left, uint16_t left_segments,
                                         const std::vector<uint8_t>& right, uint16_t right_segments,
                                         uint32_t total_ticks) {
    std::vector<uint8_t> t(base.begin(), base.begin() + 36);
    set_le(t, 24, total_ticks, 4);
    set_le(t, 28, left_segments, 2);
    set_le(t, 30, right_segments, 2);
    set_le(t, 32, left.size(), 2);
    set_le(t, 34, right.size(), 2);
    t.insert(t.end(), left.begin(), left.end());
    t.insert(t.end(), right.begin(), right.end());
    t.resize(t.size() + 4);
    return fix_crc(t);
}

// A copy of `t` with byte `offset` set to `value`, CRC recomputed when asked.
inline std::vector<uint8_t> poke(std::vector<uint8_t> t, size_t offset, uint8_t value,
                                 bool recrc = true) {
    t[offset] = value;
    return recrc ? fix_crc(t) : t;
}

// A table with a given expected check.
struct Case {
    const char* what;
    std::vector<uint8_t> bytes;
    TableCheck expect;
};

// Tables for every check of trajectory.md section 8, and for their order.
inline std::vector<Case> section8_cases() {
    const std::vector<uint8_t> good = build_table({{0, 10, 100, 0}}, {{2, 10, 0, 0}}, 10);
    const std::vector<uint8_t> keep10 = {10 << 2 | 2};  // one KEEP segment of 10 ticks
    std::vector<Case> c;
    c.push_back({"good", good, TABLE_OK});
    c.push_back({"all kinds",
                 build_table({{0, 3, -5, 0}, {1, 4, 0, 77}, {3, 3, 1 << 20, -(1 << 30)}},
                             {{2, 7, 0, 0}, {0, 3, 123456789, 0}}, 10, 4, 8),
                 TABLE_OK});
    c.push_back({"shifts 40, period limits",
                 poke(poke(poke(poke(good, 6, 40), 7, 40), 8, 100), 9, 0), TABLE_OK});
    std::vector<uint8_t> t = good;
    set_le(t, 8, 1000000, 4);
    c.push_back({"period 1000000", fix_crc(t), TABLE_OK});
    const std::vector<uint8_t> widest = {0xFE, 0xFF, 0xFF, 0xFF, 0x3F};  // KEEP, n = 2^32 - 1
    c.push_back({"n = 2^32 - 1", with_streams(good, widest, 1, widest, 1, 0xFFFFFFFFu), TABLE_OK});
    // size
    c.push_back({"39 bytes", std::vector<uint8_t>(good.begin(), good.begin() + 39), TABLE_SIZE});
    c.push_back({"3 bytes", std::vector<uint8_t>(good.begin(), good.begin() + 3), TABLE_SIZE});
    c.push_back({"short, bad magic",
                 poke(std::vector<uint8_t>(good.begin(), good.begin() + 39), 0, 'X', false),
                 TABLE_SIZE});
    t = good;
    t.push_back(0);
    c.push_back({"one byte more", fix_crc(t), TABLE_SIZE});
    c.push_back(
        {"one byte less", fix_crc(std::vector<uint8_t>(good.begin(), good.end() - 1)), TABLE_SIZE});
    // magic
    c.push_back({"magic byte 0", poke(good, 0, 'X'), TABLE_MAGIC});
    c.push_back({"magic byte 3", poke(good, 3, 'b'), TABLE_MAGIC});
    c.push_back({"bad magic and version", poke(poke(good, 1, 0), 4, 9), TABLE_MAGIC});
    // version
    c.push_back({"format_version 1", poke(good, 4, 1), TABLE_VERSION});
    c.push_back({"format_version 3", poke(good, 4, 3), TABLE_VERSION});
    c.push_back({"header_bytes 35", poke(good, 5, 35), TABLE_VERSION});
    c.push_back({"bad version and header", poke(poke(good, 5, 37), 6, 41), TABLE_VERSION});
    // header: every field
    c.push_back({"slope_shift 41", poke(good, 6, 41), TABLE_HEADER});
    c.push_back({"curve_shift 255", poke(good, 7, 255), TABLE_HEADER});
    t = good;
    set_le(t, 8, 99, 4);
    c.push_back({"period 99", fix_crc(t), TABLE_HEADER});
    set_le(t, 8, 1000001, 4);
    c.push_back({"period 1000001", fix_crc(t), TABLE_HEADER});
    set_le(t, 8, 0x80000000u, 4);
    c.push_back({"period 2^31", fix_crc(t), TABLE_HEADER});
    const size_t zero_fields[][2] = {{12, 2}, {16, 4}, {20, 4}, {24, 4},
                                     {28, 2}, {30, 2}, {32, 2}, {34, 2}};
    for (const auto& f : zero_fields) {
        t = good;
        set_le(t, f[0], 0, static_cast<int>(f[1]));
        c.push_back({"a field that must not be 0", fix_crc(t), TABLE_HEADER});
    }
    c.push_back({"right radius 1 um larger", poke(good, 14, 1), TABLE_OK});
    c.push_back({"right radius 32.768 mm smaller", poke(poke(good, 14, 0), 15, 0x80), TABLE_OK});
    t = poke(good, 6, 41);
    t.push_back(0);
    c.push_back({"bad header and size", fix_crc(t), TABLE_HEADER});
    // crc
    c.push_back(
        {"last byte flipped", poke(good, good.size() - 1, good.back() ^ 1, false), TABLE_CRC});
    c.push_back({"stream byte flipped", poke(good, 40, good[40] ^ 0x10, false), TABLE_CRC});
    // varint
    std::vector<uint8_t> long_varint(11, 0x80);
    long_varint.push_back(0x01);
    c.push_back(
        {"11-byte varint", with_streams(good, long_varint, 1, keep10, 1, 10), TABLE_VARINT});
    std::vector<uint8_t> big_payload = {10 << 2 | 0};
    for (int i = 0; i < 9; ++i) big_payload.push_back(0xFF);
    big_payload.push_back(0x02);
    c.push_back({"payload above 2^64 - 1", with_streams(good, big_payload, 1, keep10, 1, 10),
                 TABLE_VARINT});
    big_payload.back() = 0x01;
    c.push_back({"payload 2^64 - 1", with_streams(good, big_payload, 1, keep10, 1, 10), TABLE_OK});
    c.push_back({"head runs past the left stream", with_streams(good, {0x80}, 1, keep10, 1, 10),
                 TABLE_VARINT});
    c.push_back(
        {"payload missing", with_streams(good, {10 << 2 | 0}, 1, keep10, 1, 10), TABLE_VARINT});
    c.push_back({"second payload cut",
                 with_streams(good, {10 << 2 | 3, 0x05, 0x81}, 1, keep10, 1, 10), TABLE_VARINT});
    c.push_back(
        {"more segments declared", with_streams(good, keep10, 2, keep10, 1, 10), TABLE_VARINT});
    c.push_back(
        {"right stream varint", with_streams(good, keep10, 1, {0xA8, 0x80}, 1, 10), TABLE_VARINT});
    c.push_back({"bad crc and varint",
                 poke(with_streams(good, {0x80}, 1, keep10, 1, 10), 41, 0x55, false), TABLE_CRC});
    // duration
    c.push_back(
        {"n = 0", with_streams(good, {0 << 2 | 2, 10 << 2 | 2}, 2, keep10, 1, 10), TABLE_DURATION});
    c.push_back({"n = 0 in 2 bytes",
                 with_streams(good, {0x82, 0x00, 10 << 2 | 2}, 2, keep10, 1, 10), TABLE_DURATION});
    c.push_back({"n = 2^32", with_streams(good, {0x82, 0x80, 0x80, 0x80, 0x40}, 1, keep10, 1, 10),
                 TABLE_DURATION});
    const std::vector<uint8_t> ten_bytes = {0x82, 0x80, 0x80, 0x80, 0x80,
                                            0x80, 0x80, 0x80, 0x80, 0x01};
    c.push_back(
        {"n = 2^32 in 10 bytes", with_streams(good, ten_bytes, 1, keep10, 1, 10), TABLE_DURATION});
    c.push_back({"n = 2^32 then cut",
                 with_streams(good, {0x82, 0x80, 0x80, 0x80, 0x40}, 2, keep10, 1, 10),
                 TABLE_DURATION});
    std::vector<uint8_t> wide_head;  // n = 2^32 + 10: 10 in its low 32 bits
    put_uvarint(wide_head, ((1ull << 32) + 10) << 2 | 2);
    c.push_back({"n = 2^32 + 10", with_streams(good, wide_head, 1, keep10, 1, 10), TABLE_DURATION});
    c.push_back({"sum passes total_ticks, then a segment fits",
                 with_streams(good, {2 << 2 | 2, 1 << 2 | 2}, 2, {1 << 2 | 2}, 1, 1),
                 TABLE_DURATION});
    c.push_back({"sum short", with_streams(good, {9 << 2 | 2}, 1, keep10, 1, 10), TABLE_DURATION});
    c.push_back({"sum long", with_streams(good, {11 << 2 | 2}, 1, keep10, 1, 10), TABLE_DURATION});
    c.push_back(
        {"sum wraps to total_ticks mod 2^32",
         with_streams(good, {0xFE, 0xFF, 0xFF, 0xFF, 0x3F, 2 << 2 | 2}, 2, {1 << 2 | 2}, 1, 1),
         TABLE_DURATION});
    c.push_back({"right sum", with_streams(good, keep10, 1, {9 << 2 | 2}, 1, 10), TABLE_DURATION});
    c.push_back({"left sum before right varint", with_streams(good, {9 << 2 | 2}, 1, {0x80}, 1, 10),
                 TABLE_DURATION});
    // stream_length
    c.push_back({"left byte to spare", with_streams(good, {10 << 2 | 2, 0}, 1, keep10, 1, 10),
                 TABLE_STREAM_LENGTH});
    c.push_back({"right bytes to spare",
                 with_streams(good, keep10, 1, {10 << 2 | 2, 5 << 2 | 2}, 1, 10),
                 TABLE_STREAM_LENGTH});
    c.push_back({"spare byte before the sum", with_streams(good, {9 << 2 | 2, 0}, 1, keep10, 1, 10),
                 TABLE_STREAM_LENGTH});
    return c;
}

}  // namespace test

#endif  // UK_TEST_TABLE_REFERENCE_H
