// Test helper: the format 3 validation written out plainly (the whole table in RAM, a bit reader
// that pulls, 64-bit arithmetic), the oracle that the firmware's byte-fed TableValidator is
// compared with; and a set of tables failing each check (and testing their order).
#ifndef UK_TEST_TABLE_REFERENCE_H
#define UK_TEST_TABLE_REFERENCE_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <string>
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

// A decoded table: header fields and the segments in stream order (wheel 0 left, 1 right).
struct RefTable {
    uint8_t slope_shift = 0, curve_shift = 0, k[3] = {0, 0, 0};
    uint64_t field[6] = {0, 0, 0, 0, 0, 0};  // period, counts, zigzag delta, radius, track, total
    size_t header_bytes = 0;
    std::vector<int> wheel;
    std::vector<Seg> segs;
};

// Bits [begin, end) of a table's bytes, pulled one at a time.
struct RefBits {
    const uint8_t* t;
    uint64_t pos, end;  // bit positions
    // The next bit, or -1 past the end.
    int next() {
        if (pos >= end) return -1;
        const int b = (t[pos >> 3] >> (pos & 7)) & 1;
        ++pos;
        return b;
    }
};

// One exp-Golomb code of order k; false on the `varint` error.
inline bool ref_eg(RefBits& r, int k, uint64_t* u) {
    int z = 0;
    for (;;) {
        const int b = r.next();
        if (b < 0) return false;
        if (b == 1) break;
        if (++z + k > 32) return false;
    }
    uint64_t m = 1;
    for (int i = 0; i < z + k; ++i) {
        const int b = r.next();
        if (b < 0) return false;
        m = (m << 1) | static_cast<uint64_t>(b);
    }
    *u = m - (1ull << k);
    return *u <= 0xFFFFFFFFull;
}

// The first failed check for a whole table (check_crc = false skips step 5); *out, when given,
// gets what was decoded.
inline TableCheck reference_check(const uint8_t* t, size_t size, bool check_crc = true,
                                  RefTable* out = nullptr) {
    RefTable tmp;
    RefTable& d = out ? *out : tmp;
    d = RefTable();
    if (size < 20) return TABLE_SIZE;
    if (memcmp(t, "UKTB", 4) != 0) return TABLE_MAGIC;
    if (t[4] != 3) return TABLE_VERSION;
    if (t[5] > 40 || t[6] > 40 || (t[8] & 0xE0) != 0) return TABLE_HEADER;
    d.slope_shift = t[5];
    d.curve_shift = t[6];
    d.k[0] = t[7] & 15;
    d.k[1] = t[7] >> 4;
    d.k[2] = t[8] & 15;  // bit 4: the channels flag
    size_t pos = 9;
    static const uint64_t lo[6] = {100, 1, 0, 1, 1, 1};
    static const uint64_t hi[6] = {1000000,       65535,         65535,
                                   0xFFFFFFFFull, 0xFFFFFFFFull, 0xFFFFFFFFull};
    for (int f = 0; f < 6; ++f) {
        uint64_t v = 0;
        for (int i = 0;; ++i) {
            if (pos >= size) return TABLE_SIZE;  // the header runs past the table's end
            const uint8_t b = t[pos++];
            v |= static_cast<uint64_t>(b & 0x7F) << (7 * i);
            if ((b & 0x80) == 0) break;
            if (i == 4) return TABLE_HEADER;
        }
        if (v < lo[f] || v > hi[f]) return TABLE_HEADER;
        d.field[f] = v;
    }
    d.header_bytes = pos;
    if (pos + 5 > size) return TABLE_SIZE;
    if (check_crc && uk::crc32(t, static_cast<uint16_t>(size - 4)) != ref_le(t, size - 4, 4)) {
        return TABLE_CRC;
    }
    const uint64_t total = d.field[5];
    uint64_t e[2] = {0, 0};
    RefBits r = {t, 8 * static_cast<uint64_t>(pos), 8 * static_cast<uint64_t>(size - 4)};
    while (e[0] != total || e[1] != total) {
        const int w = e[0] <= e[1] ? 0 : 1;
        const int hi_bit = r.next(), lo_bit = r.next();
        if (hi_bit < 0 || lo_bit < 0) return TABLE_VARINT;
        Seg s = {static_cast<uint8_t>(hi_bit * 2 + lo_bit), 0, 0, 0};
        uint64_t u;
        if (!ref_eg(r, d.k[0], &u)) return TABLE_VARINT;
        if (e[w] + u + 1 > total) return TABLE_DURATION;
        s.ticks = static_cast<uint32_t>(u + 1);
        e[w] += u + 1;
        if (has_slope(s.kind)) {
            if (!ref_eg(r, d.k[1], &u)) return TABLE_VARINT;
            s.slope = static_cast<int32_t>(static_cast<uint32_t>((u >> 1) ^ (0 - (u & 1))));
        }
        if (has_curve(s.kind)) {
            if (!ref_eg(r, d.k[2], &u)) return TABLE_VARINT;
            s.curve = static_cast<int32_t>(static_cast<uint32_t>((u >> 1) ^ (0 - (u & 1))));
        }
        d.wheel.push_back(w);
        d.segs.push_back(s);
    }
    if (r.end - r.pos >= 8) return TABLE_STREAM_LENGTH;
    while (r.pos < r.end) {
        if (r.next() != 0) return TABLE_STREAM_LENGTH;
    }
    return TABLE_OK;
}

// Feed a table to a TableValidator in calls of `chunk` bytes (1 to 255), as an upload's check
// takes them.
inline TableCheck chunked_check(const uint8_t* t, size_t size, size_t chunk,
                                bool check_crc = true) {
    uk::TableValidator v;
    v.begin(static_cast<uint16_t>(size));
    for (size_t off = 0; off < size; off += chunk) {
        const size_t n = size - off < chunk ? size - off : chunk;
        v.feed(t + off, static_cast<uint8_t>(n));
    }
    return v.finish(check_crc);
}

// Recompute a table's trailing CRC-32 (tables of at least 4 bytes).
inline std::vector<uint8_t> fix_crc(std::vector<uint8_t> t) {
    const uint32_t c = uk::crc32(t.data(), static_cast<uint16_t>(t.size() - 4));
    for (int i = 0; i < 4; ++i)
        t[t.size() - 4 + static_cast<size_t>(i)] = static_cast<uint8_t>(c >> (8 * i));
    return t;
}

// A copy of `t` with byte `offset` set to `value`, CRC recomputed when asked.
inline std::vector<uint8_t> poke(std::vector<uint8_t> t, size_t offset, uint8_t value,
                                 bool recrc = true) {
    t[offset] = value;
    return recrc ? fix_crc(t) : t;
}

// A table from header bytes and stream bits given as a string of '0'/'1' (CRC appended).
inline std::vector<uint8_t> from_bits(const std::vector<uint8_t>& header, const char* bits) {
    BitWriter w;
    for (const char* c = bits; *c; ++c) {
        if (*c == '0' || *c == '1') w.bit(static_cast<unsigned>(*c - '0'));
    }
    std::vector<uint8_t> t = header;
    t.insert(t.end(), w.bytes.begin(), w.bytes.end());
    return with_crc(t);
}

// Header bytes with the given fields (k's fixed: 0 unless given).
inline std::vector<uint8_t> header_of(uint32_t total_ticks, int k_ticks = 0, int k_slope = 0,
                                      int k_curve = 0) {
    Header h;
    h.total_ticks = total_ticks;
    h.k_ticks = k_ticks;
    h.k_slope = k_slope;
    h.k_curve = k_curve;
    return encode_header(h);
}

// A table with a given expected check.
struct Case {
    const char* what;
    std::vector<uint8_t> bytes;
    TableCheck expect;
};

// Tables for every check of the validation section, and for their order.
inline std::vector<Case> validation_cases() {
    const std::vector<uint8_t> good = build_table({{0, 10, 100, 0}}, {{2, 10, 0, 0}}, 10);
    const std::vector<uint8_t> h10 = header_of(10);  // k's 0, total_ticks 10
    const size_t H = h10.size();                     // 21: offsets below are for this header
    std::vector<Case> c;
    c.push_back({"good", good, TABLE_OK});
    c.push_back({"all kinds",
                 build_table({{0, 3, -5, 0}, {1, 4, 0, 77}, {3, 3, 1 << 20, -(1 << 30)}},
                             {{2, 7, 0, 0}, {0, 3, 123456789, 0}}, 10, 4, 8),
                 TABLE_OK});
    // KEEP 10 on both wheels, k_ticks 0: n - 1 = 9 is 0001010 (m = 10).
    const char* keep10 = "10 0001010";
    c.push_back({"two KEEPs by hand", from_bits(h10, "10 0001010 10 0001010"), TABLE_OK});
    c.push_back({"two KEEPs, padding 0", from_bits(h10, "10 0001010 10 0001010 00"), TABLE_OK});
    Header wide;
    wide.total_ticks = 0xFFFFFFFFu;
    wide.period_us = 1000000;
    wide.counts_per_rev = 65535;
    wide.right_radius_delta_um = -32768;
    wide.wheel_radius_um = wide.track_width_um = 0xFFFFFFFFu;
    wide.slope_shift = wide.curve_shift = 40;
    const std::vector<uint8_t> widest =
        build({{2, 0xFFFFFFFFu, 0, 0}}, {{2, 0xFFFFFFFFu, 0, 0}}, wide);
    c.push_back({"every field at its top, n = 2^32 - 1", widest, TABLE_OK});
    {
        // Every header varint in 5 bytes (non-minimal encodings are accepted): H = 39.
        std::vector<uint8_t> b(widest.begin(), widest.begin() + 9);
        const uint64_t f[6] = {10000, 1440, 0, 30000, 200000, 2};
        for (uint64_t v : f) {
            for (int i = 0; i < 5; ++i)
                b.push_back(static_cast<uint8_t>(((v >> (7 * i)) & 0x7F) | (i < 4 ? 0x80 : 0)));
        }
        b[7] = b[8] = 0;
        c.push_back({"39-byte header", from_bits(b, "10 010 10 010"), TABLE_OK});
    }
    Header low = wide;
    low.period_us = 100;
    low.counts_per_rev = 1;
    low.right_radius_delta_um = 32767;
    low.wheel_radius_um = low.track_width_um = 1;
    c.push_back({"fields at their bottom",
                 build({{2, 3, 0, 0}}, {{2, 3, 0, 0}},
                       [&] {
                           Header x = low;
                           x.total_ticks = 3;
                           return x;
                       }()),
                 TABLE_OK});
    Header k15;
    k15.total_ticks = 4;
    k15.k_ticks = 15;
    k15.k_slope = 15;
    k15.k_curve = 15;
    c.push_back(
        {"orders 15", build({{3, 4, -7, 7}}, {{1, 2, 0, -1}, {0, 2, 1, 0}}, k15), TABLE_OK});
    // The channels flag beside k_curve 15: the curve codes keep order 15.
    c.push_back({"orders 15, channels",
                 poke(build({{3, 4, -7, 7}}, {{1, 2, 0, -1}, {0, 2, 1, 0}}, k15), 8, 0x1F),
                 TABLE_OK});
    // u = 2^32 - 1 with k = 0: 32 zeros, then m = 2^32 (33 bits).
    std::string top = "00 ";
    top +=
        "1 " + std::string(32, '0') + "1" + std::string(32, '0');  // n - 1 = 0, slope u = 2^32 - 1
    c.push_back(
        {"slope u = 2^32 - 1", from_bits(header_of(1), (top + "00 1 1").c_str()), TABLE_OK});
    // size
    c.push_back({"19 bytes", std::vector<uint8_t>(good.begin(), good.begin() + 19), TABLE_SIZE});
    c.push_back({"3 bytes", std::vector<uint8_t>(good.begin(), good.begin() + 3), TABLE_SIZE});
    c.push_back({"short, bad magic",
                 poke(std::vector<uint8_t>(good.begin(), good.begin() + 19), 0, 'X', false),
                 TABLE_SIZE});
    std::vector<uint8_t> t(h10);
    t.resize(H + 4);
    c.push_back({"header and CRC, no stream byte", fix_crc(t), TABLE_SIZE});
    t = h10;
    t[H - 1] = 0x8A;  // total_ticks goes on to the table's end
    t.insert(t.end(), {0x80, 0x80, 0x80});
    c.push_back({"header runs past the end", t, TABLE_SIZE});
    // magic
    c.push_back({"magic byte 0", poke(good, 0, 'X'), TABLE_MAGIC});
    c.push_back({"magic byte 3", poke(good, 3, 'b'), TABLE_MAGIC});
    c.push_back({"bad magic and version", poke(poke(good, 1, 0), 4, 9), TABLE_MAGIC});
    // version
    c.push_back({"format_version 2", poke(good, 4, 2), TABLE_VERSION});
    c.push_back({"format_version 1", poke(good, 4, 1), TABLE_VERSION});
    c.push_back({"format_version 4", poke(good, 4, 4), TABLE_VERSION});
    c.push_back({"bad version and header", poke(poke(good, 4, 2), 5, 41), TABLE_VERSION});
    // header
    c.push_back({"slope_shift 41", poke(good, 5, 41), TABLE_HEADER});
    c.push_back({"curve_shift 255", poke(good, 6, 255), TABLE_HEADER});
    c.push_back({"codes2 channels flag", poke(good, 8, 0x10), TABLE_OK});
    c.push_back({"codes2 bit 5", poke(good, 8, 0x20), TABLE_HEADER});
    c.push_back({"codes2 bits 4 and 6", poke(good, 8, 0x50), TABLE_HEADER});
    c.push_back({"codes2 0x80", poke(good, 8, 0x80), TABLE_HEADER});
    auto with_field = [&](int field, uint64_t v) {
        Header x;
        x.total_ticks = 10;
        x.k_ticks = x.k_slope = x.k_curve = 0;
        uint64_t f[6] = {x.period_us, x.counts_per_rev, 0, x.wheel_radius_um, x.track_width_um, 10};
        f[field] = v;
        std::vector<uint8_t> b = {'U', 'K', 'T', 'B', 3, 0, 0, 0, 0};
        for (int i = 0; i < 6; ++i) put_uvarint(b, f[i]);
        const char* bits = "10 0001010 10 0001010";
        return from_bits(b, bits);
    };
    c.push_back({"period 99", with_field(0, 99), TABLE_HEADER});
    c.push_back({"period 100", with_field(0, 100), TABLE_OK});
    c.push_back({"period 1000001", with_field(0, 1000001), TABLE_HEADER});
    c.push_back({"period 2^32 + 10000", with_field(0, (1ull << 32) + 10000), TABLE_HEADER});
    c.push_back({"counts_per_rev 0", with_field(1, 0), TABLE_HEADER});
    c.push_back({"counts_per_rev 65536", with_field(1, 65536), TABLE_HEADER});
    c.push_back({"radius delta zigzag 65535 (-32768)", with_field(2, 65535), TABLE_OK});
    c.push_back({"radius delta zigzag 65536", with_field(2, 65536), TABLE_HEADER});
    c.push_back({"wheel radius 0", with_field(3, 0), TABLE_HEADER});
    c.push_back({"wheel radius 2^32", with_field(3, 1ull << 32), TABLE_HEADER});
    c.push_back({"track width 0", with_field(4, 0), TABLE_HEADER});
    c.push_back({"total_ticks 0", with_field(5, 0), TABLE_HEADER});
    c.push_back({"total_ticks 2^34", with_field(5, 1ull << 34), TABLE_HEADER});
    t = h10;
    t.insert(t.begin() + 9, {0x90, 0x80, 0x80, 0x80, 0x80});  // period: 6 bytes from here
    t[14] = 0x80;
    c.push_back({"6-byte varint", from_bits(std::vector<uint8_t>(t.begin(), t.begin() + 15), "0"),
                 TABLE_HEADER});
    {
        // period 10000 as a non-minimal 5-byte varint: accepted.
        std::vector<uint8_t> b(h10.begin(), h10.begin() + 9);
        b.insert(b.end(), {0x90, 0xCE, 0x80, 0x80, 0x00});
        b.insert(b.end(), h10.begin() + 11, h10.end());
        c.push_back({"non-minimal varint", from_bits(b, "10 0001010 10 0001010"), TABLE_OK});
    }
    t = poke(good, 5, 41);
    t.resize(t.size() - 6);
    c.push_back({"bad header and size", fix_crc(t), TABLE_HEADER});
    // crc
    c.push_back(
        {"last byte flipped", poke(good, good.size() - 1, good.back() ^ 1, false), TABLE_CRC});
    c.push_back({"stream byte flipped", poke(good, H, good[H] ^ 0x10, false), TABLE_CRC});
    t = from_bits(h10, "10 000");
    c.push_back({"bad crc and varint", poke(t, H + 1, t[H + 1] ^ 0xFF, false), TABLE_CRC});
    // varint
    c.push_back({"stream ends in a zero run", from_bits(h10, "10 000"), TABLE_VARINT});
    c.push_back({"stream ends in a code's bits", from_bits(h10, "10 0001"), TABLE_VARINT});
    c.push_back({"kind bits past the end", from_bits(header_of(2), "10 010 10 1"), TABLE_VARINT});
    c.push_back({"stream ends after a segment", from_bits(h10, keep10), TABLE_VARINT});
    c.push_back({"payload missing", from_bits(h10, "00 0001010"), TABLE_VARINT});
    c.push_back({"second payload cut", from_bits(h10, "11 0001010 1 0000"), TABLE_VARINT});
    c.push_back({"33 zeros, k 0",
                 from_bits(header_of(10), ("10 " + std::string(33, '0') + "1").c_str()),
                 TABLE_VARINT});
    c.push_back({"18 zeros, k 15",
                 from_bits(header_of(10, 15), ("10 " + std::string(18, '0') + "1").c_str()),
                 TABLE_VARINT});
    std::string over = "00 1 " + std::string(32, '0') + "1" + std::string(31, '0') + "1";
    c.push_back(
        {"slope u = 2^32", from_bits(header_of(1), (over + " 00 1 1").c_str()), TABLE_VARINT});
    // duration
    c.push_back({"n past total_ticks", from_bits(h10, "10 0001011 10 0001010"), TABLE_DURATION});
    c.push_back({"n = 2^32",
                 from_bits(header_of(10),
                           ("10 " + std::string(32, '0') + "1" + std::string(32, '0')).c_str()),
                 TABLE_DURATION});
    c.push_back(
        {"right n past total_ticks", from_bits(h10, "10 0001010 10 0001011"), TABLE_DURATION});
    c.push_back(
        {"duration before a cut payload", from_bits(h10, "00 0001011 000"), TABLE_DURATION});
    c.push_back({"duration before a bad payload",
                 from_bits(h10, ("00 0001011 " + std::string(40, '0')).c_str()), TABLE_DURATION});
    // L 4, R 10, L 8 (4 + 8 > 10)
    c.push_back({"third segment past total_ticks", from_bits(h10, "10 00100 10 0001010 10 0001000"),
                 TABLE_DURATION});
    // stream_length
    c.push_back(
        {"a padding bit set", from_bits(h10, "10 0001010 10 0001010 01"), TABLE_STREAM_LENGTH});
    c.push_back({"the last padding bit set", from_bits(h10, "10 0001010 10 0001010 00000 1"),
                 TABLE_STREAM_LENGTH});
    t = from_bits(h10, "10 0001010 10 0001010");
    t.insert(t.end() - 4, 0);
    c.push_back({"a zero byte to spare", fix_crc(t), TABLE_STREAM_LENGTH});
    c.push_back({"no bit to spare", from_bits(header_of(1), "00 1 1 00 1 1"), TABLE_OK});
    c.push_back({"8 bits to spare", from_bits(header_of(1), "00 1 1 00 1 1 00000000"),
                 TABLE_STREAM_LENGTH});
    c.push_back({"14 bits to spare", from_bits(header_of(2), "10 010 10 010 00000000"),
                 TABLE_STREAM_LENGTH});
    return c;
}

}  // namespace test

#endif  // UK_TEST_TABLE_REFERENCE_H
