// Test helper: writes trajectory tables in format 3 (protocol/trajectory.md) as the host's writer
// rules say (exp-Golomb orders chosen per table, segments interleaved in time order, minimal
// varints, zero padding), so tests can build their own cases.
#ifndef UK_TEST_TABLE_BUILDER_H
#define UK_TEST_TABLE_BUILDER_H

#include <stddef.h>
#include <stdint.h>

#include <vector>

#include "core/crc.h"

namespace test {

struct Seg {
    uint8_t kind;  // 0 SLOPE, 1 CURVE, 2 KEEP, 3 SLOPE_CURVE
    uint32_t ticks;
    int64_t slope;  // stored payloads (int32 in a valid table)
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

// Zigzag on 32 bits: 0 -> 0, -1 -> 1, 1 -> 2, -2 -> 3 ...
inline uint32_t zigzag32(int64_t v) {
    const uint32_t x = static_cast<uint32_t>(v);
    return (x << 1) ^ (0u - (x >> 31));
}

inline void put_le(std::vector<uint8_t>& out, uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
}

// A bit stream: bit i is (bytes[i >> 3] >> (i & 7)) & 1.
struct BitWriter {
    std::vector<uint8_t> bytes;
    size_t bits = 0;
    // Append one bit.
    void bit(unsigned b) {
        if ((bits & 7) == 0) bytes.push_back(0);
        if (b & 1) bytes.back() = static_cast<uint8_t>(bytes.back() | (1u << (bits & 7)));
        ++bits;
    }
    // Append the low `n` bits of v, most significant first.
    void field(uint64_t v, int n) {
        for (int i = n - 1; i >= 0; --i) bit(static_cast<unsigned>(v >> i) & 1u);
    }
};

// Bit length of m (m > 0).
inline int bit_length(uint64_t m) {
    int n = 0;
    while (m) {
        ++n;
        m >>= 1;
    }
    return n;
}

// Bits of the order-k exp-Golomb code of u.
inline int eg_bits(uint64_t u, int k) {
    const int len = bit_length(u + (1ull << k));
    return 2 * len - 1 - k;
}

// Append the order-k exp-Golomb code of u (0 <= u <= 2^32 - 1).
inline void put_eg(BitWriter& w, uint64_t u, int k) {
    const uint64_t m = u + (1ull << k);
    const int len = bit_length(m);
    for (int i = 0; i < len - 1 - k; ++i) w.bit(0);
    w.field(m, len);
}

// Has the segment a slope or a curve payload.
inline bool has_slope(uint8_t kind) { return kind == 0 || kind == 3; }
inline bool has_curve(uint8_t kind) { return kind == 1 || kind == 3; }

// The order 0..15 that minimises the total bits of `values` (ties: the smallest).
inline int best_k(const std::vector<uint64_t>& values) {
    int best = 0;
    uint64_t best_bits = ~0ull;
    for (int k = 0; k < 16; ++k) {
        uint64_t bits = 0;
        for (uint64_t u : values) bits += static_cast<uint64_t>(eg_bits(u, k));
        if (bits < best_bits) {
            best_bits = bits;
            best = k;
        }
    }
    return best;
}

// Header fields of a table, with the defaults most tests use.
struct Header {
    uint8_t slope_shift = 0;
    uint8_t curve_shift = 0;
    uint32_t period_us = 10000;
    uint32_t counts_per_rev = 1440;
    int32_t right_radius_delta_um = 0;
    uint32_t wheel_radius_um = 30000;
    uint32_t track_width_um = 200000;
    uint32_t total_ticks = 0;
    int k_ticks = -1;  // -1: chosen by the writer rules
    int k_slope = -1;
    int k_curve = -1;
};

// The interleaved order of the segments: 0 left, 1 right (left while E_L <= E_R; a wheel with
// no segments left yields to the other, so that invalid tables can be written too).
inline std::vector<int> stream_order(const std::vector<Seg>& left, const std::vector<Seg>& right) {
    std::vector<int> order;
    uint64_t e[2] = {0, 0};
    size_t i[2] = {0, 0};
    const std::vector<Seg>* segs[2] = {&left, &right};
    while (i[0] < left.size() || i[1] < right.size()) {
        int w = e[0] <= e[1] ? 0 : 1;
        if (i[w] == segs[w]->size()) w = 1 - w;
        order.push_back(w);
        e[w] += (*segs[w])[i[w]++].ticks;
    }
    return order;
}

// The segment stream of both wheels (the orders in h resolved by the writer rules).
inline std::vector<uint8_t> encode_stream(const std::vector<Seg>& left,
                                          const std::vector<Seg>& right, Header* h) {
    std::vector<uint64_t> ticks, slopes, curves;
    for (const std::vector<Seg>* segs : {&left, &right}) {
        for (const Seg& s : *segs) {
            ticks.push_back(static_cast<uint64_t>(s.ticks) - 1u);
            if (has_slope(s.kind)) slopes.push_back(zigzag32(s.slope));
            if (has_curve(s.kind)) curves.push_back(zigzag32(s.curve));
        }
    }
    if (h->k_ticks < 0) h->k_ticks = best_k(ticks);
    if (h->k_slope < 0) h->k_slope = best_k(slopes);
    if (h->k_curve < 0) h->k_curve = best_k(curves);
    BitWriter w;
    size_t i[2] = {0, 0};
    const std::vector<Seg>* segs[2] = {&left, &right};
    for (int wheel : stream_order(left, right)) {
        const Seg& s = (*segs[wheel])[i[wheel]++];
        w.field(s.kind, 2);
        put_eg(w, static_cast<uint64_t>(s.ticks) - 1u, h->k_ticks);
        if (has_slope(s.kind)) put_eg(w, zigzag32(s.slope), h->k_slope);
        if (has_curve(s.kind)) put_eg(w, zigzag32(s.curve), h->k_curve);
    }
    return w.bytes;
}

// The header's bytes (k's already resolved).
inline std::vector<uint8_t> encode_header(const Header& h) {
    std::vector<uint8_t> t = {'U', 'K', 'T', 'B', 3, h.slope_shift, h.curve_shift};
    t.push_back(static_cast<uint8_t>(h.k_ticks | (h.k_slope << 4)));
    t.push_back(static_cast<uint8_t>(h.k_curve));
    put_uvarint(t, h.period_us);
    put_uvarint(t, h.counts_per_rev);
    put_uvarint(t, zigzag32(h.right_radius_delta_um));
    put_uvarint(t, h.wheel_radius_um);
    put_uvarint(t, h.track_width_um);
    put_uvarint(t, h.total_ticks);
    return t;
}

// Append a table's CRC-32 to its body.
inline std::vector<uint8_t> with_crc(std::vector<uint8_t> t) {
    put_le(t, uk::crc32(t.data(), static_cast<uint16_t>(t.size())), 4);
    return t;
}

// A whole table from header fields: header, stream, CRC-32.
inline std::vector<uint8_t> build(const std::vector<Seg>& left, const std::vector<Seg>& right,
                                  Header h) {
    const std::vector<uint8_t> stream = encode_stream(left, right, &h);
    std::vector<uint8_t> t = encode_header(h);
    t.insert(t.end(), stream.begin(), stream.end());
    return with_crc(t);
}

// A whole table: header, stream, CRC-32.
inline std::vector<uint8_t> build_table(const std::vector<Seg>& left, const std::vector<Seg>& right,
                                        uint32_t total_ticks, uint8_t slope_shift = 0,
                                        uint8_t curve_shift = 0, uint32_t period_us = 10000,
                                        uint16_t counts_per_rev = 1440) {
    Header h;
    h.total_ticks = total_ticks;
    h.slope_shift = slope_shift;
    h.curve_shift = curve_shift;
    h.period_us = period_us;
    h.counts_per_rev = counts_per_rev;
    return build(left, right, h);
}

}  // namespace test

#endif  // UK_TEST_TABLE_BUILDER_H
