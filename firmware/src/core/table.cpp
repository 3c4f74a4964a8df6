// Trajectory table v1: header fields, varints and the full validation of trajectory.md section 8.
#include "table.h"

#include "crc.h"

namespace uk {
namespace {

// ByteSource read function for RAM buffers.
uint8_t ram_read(const void* ctx, uint16_t offset) {
    return static_cast<const uint8_t*>(ctx)[offset];
}

// Header range checks (step 4).
bool header_in_range(const TableHeader& h) {
    if (h.slope_shift > TABLE_MAX_SHIFT || h.curve_shift > TABLE_MAX_SHIFT) return false;
    if (h.period_us < 100 || h.period_us > 1000000ul) return false;
    if (h.counts_per_rev == 0 || h.reserved != 0) return false;
    if (h.wheel_radius_um == 0 || h.track_width_um == 0 || h.total_ticks == 0) return false;
    for (uint8_t w = 0; w < 2; ++w) {
        if (h.segments[w] == 0 || h.stream_bytes[w] == 0) return false;
    }
    return true;
}

// Walk one wheel's stream: varints, durations, stream length, duration sum (step 6).
TableCheck check_stream(const ByteSource& src, const TableHeader& h, uint8_t wheel) {
    uint16_t pos = h.stream_offset(wheel);
    const uint16_t end = static_cast<uint16_t>(pos + h.stream_bytes[wheel]);
    U64 total = {0, 0};
    for (uint16_t i = 0; i < h.segments[wheel]; ++i) {
        U64 head;
        if (!read_uvarint(src, &pos, end, &head)) return TABLE_VARINT;
        // n = head >> 2 must be 1 .. 2^32 - 1, i.e. fit 32 bits.
        if ((head.hi >> 2) != 0) return TABLE_DURATION;
        const U64 n = {(head.lo >> 2) | (head.hi << 30), 0};
        if (n.lo == 0) return TABLE_DURATION;
        const uint8_t kind = static_cast<uint8_t>(head.lo & 3u);
        const uint8_t payloads = kind == SEG_KEEP ? 0 : (kind == SEG_SLOPE_CURVE ? 2 : 1);
        for (uint8_t p = 0; p < payloads; ++p) {
            U64 ignored;
            if (!read_uvarint(src, &pos, end, &ignored)) return TABLE_VARINT;
        }
        add64(total, n);  // at most 65535 * (2^32 - 1): no overflow
    }
    if (pos != end) return TABLE_STREAM_LENGTH;
    if (total.hi != 0 || total.lo != h.total_ticks) return TABLE_DURATION;
    return TABLE_OK;
}

}  // namespace

// See table.h.
ByteSource ram_source(const uint8_t* data, uint16_t size) {
    ByteSource s;
    s.read = ram_read;
    s.ctx = data;
    s.size = size;
    return s;
}

// See table.h.
uint16_t read_u16(const ByteSource& src, uint16_t offset) {
    return static_cast<uint16_t>(src.at(offset) | (static_cast<uint16_t>(src.at(offset + 1)) << 8));
}

// See table.h.
uint32_t read_u32(const ByteSource& src, uint16_t offset) {
    return static_cast<uint32_t>(read_u16(src, offset)) |
           (static_cast<uint32_t>(read_u16(src, static_cast<uint16_t>(offset + 2))) << 16);
}

// See table.h.
void parse_header(const ByteSource& src, TableHeader* h) {
    h->format_version = src.at(4);
    h->header_bytes = src.at(5);
    h->slope_shift = src.at(6);
    h->curve_shift = src.at(7);
    h->period_us = read_u32(src, 8);
    h->counts_per_rev = read_u16(src, 12);
    h->reserved = read_u16(src, 14);
    h->wheel_radius_um = read_u32(src, 16);
    h->track_width_um = read_u32(src, 20);
    h->total_ticks = read_u32(src, 24);
    h->segments[0] = read_u16(src, 28);
    h->segments[1] = read_u16(src, 30);
    h->stream_bytes[0] = read_u16(src, 32);
    h->stream_bytes[1] = read_u16(src, 34);
}

// See table.h.
bool read_uvarint(const ByteSource& src, uint16_t* pos, uint16_t end, U64* out) {
    U64 value = {0, 0};
    uint16_t p = *pos;
    uint8_t shift = 0;  // 7 * i
    for (uint8_t i = 0; i < 10; ++i, shift = static_cast<uint8_t>(shift + 7u)) {
        if (p >= end) return false;
        const uint8_t byte = src.at(p++);
        if (i == 9 && byte > 1) return false;  // would exceed 2^64 - 1 (or run past 10 bytes)
        const uint32_t bits = byte & 0x7Fu;
        if (shift < 32) {
            value.lo |= bits << shift;
            if (shift > 25) value.hi |= bits >> (32u - shift);
        } else {
            value.hi |= bits << (shift - 32u);
        }
        if ((byte & 0x80u) == 0) {
            *pos = p;
            *out = value;
            return true;
        }
    }
    return false;
}

// See table.h.
TableCheck validate_table(const ByteSource& src, TableHeader* h, bool check_crc) {
    if (src.size < TABLE_OVERHEAD_BYTES) return TABLE_SIZE;
    if (src.at(0) != 'U' || src.at(1) != 'K' || src.at(2) != 'T' || src.at(3) != 'B') {
        return TABLE_MAGIC;
    }
    parse_header(src, h);
    if (h->format_version != TABLE_FORMAT_VERSION || h->header_bytes != TABLE_HEADER_BYTES) {
        return TABLE_VERSION;
    }
    if (!header_in_range(*h)) return TABLE_HEADER;
    const uint32_t expected = static_cast<uint32_t>(TABLE_OVERHEAD_BYTES) + h->stream_bytes[0] +
                              h->stream_bytes[1];
    if (expected != src.size) return TABLE_SIZE;
    if (check_crc) {
        uint32_t reg = CRC32_INIT;
        const uint16_t body = static_cast<uint16_t>(src.size - 4u);
        for (uint16_t i = 0; i < body; ++i) reg = crc32_update(reg, src.at(i));
        if (crc32_final(reg) != read_u32(src, body)) return TABLE_CRC;
    }
    for (uint8_t w = 0; w < 2; ++w) {
        const TableCheck c = check_stream(src, *h, w);
        if (c != TABLE_OK) return c;
    }
    return TABLE_OK;
}

}  // namespace uk
