// Trajectory table v2: header fields, varints and the full validation of trajectory.md section 8.
#include "table.h"

#include <stddef.h>

#include "crc.h"
#include "proto.h"

namespace uk {
namespace {

// ByteSource read function for RAM buffers.
uint8_t ram_read(const void* ctx, uint16_t offset) {
    return static_cast<const uint8_t*>(ctx)[offset];
}

// The header fields as the bytes of table offsets [4, 36): TableHeader lists them in table order
// with no padding, and both targets are little-endian.
uint8_t* header_image(TableHeader* h) { return reinterpret_cast<uint8_t*>(h); }

static_assert(sizeof(TableHeader) == TABLE_HEADER_BYTES - 4u, "TableHeader is the header image");
static_assert(offsetof(TableHeader, period_us) == 4 && offsetof(TableHeader, total_ticks) == 20 &&
                  offsetof(TableHeader, stream_bytes) == 28,
              "TableHeader fields at their table offsets minus 4");
// Where the fields of TableValidator::StreamFields start in the header image.
const uint8_t STREAM_FIELDS_AT = offsetof(TableHeader, total_ticks);
static_assert(offsetof(TableHeader, stream_bytes) - STREAM_FIELDS_AT == 8 &&
                  sizeof(TableHeader) - STREAM_FIELDS_AT == 12,
              "StreamFields is the end of the header image");
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "header and U64 images are little-endian");
static_assert(sizeof(U64) == 8 && offsetof(U64, hi) == 4, "U64 is lo then hi");

// The table's first four bytes.
const uint8_t TABLE_MAGIC_BYTES[4] UK_PROGMEM = {'U', 'K', 'T', 'B'};
// Header image offsets (table offset - 4) where a field that must not be 0 ends: counts_per_rev,
// wheel_radius_um, track_width_um, total_ticks, the segment counts and the stream lengths.
const uint32_t NONZERO_FIELD_ENDS = (1ul << 9) | (1ul << 15) | (1ul << 19) | (1ul << 23) |
                                    (1ul << 25) | (1ul << 27) | (1ul << 29) | (1ul << 31);

// Varints in a segment by kind, two bits each from SLOPE up: head plus 1, 1, 0 or 2 payloads.
const uint8_t SEGMENT_VARINTS = (2u << 0) | (2u << 2) | (1u << 4) | (3u << 6);

// TableValidator flag bits.
const uint8_t VF_IN_HEAD = 1;  // the current varint is a segment head
const uint8_t VF_TOO_BIG = 2;  // that head's n is >= 2^32
const uint8_t VF_TICKS = 4;    // that head's n is not 0
const uint8_t VF_OVER = 8;     // this stream's durations already exceed total_ticks

// Bytes covered by the table's CRC-32 (all but the last four).
uint16_t body_bytes(uint16_t size) { return size > 4u ? static_cast<uint16_t>(size - 4u) : 0; }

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
    uint8_t* image = header_image(h);
    for (uint8_t i = 0; i < sizeof(TableHeader); ++i)
        image[i] = src.at(static_cast<uint16_t>(4u + i));
}

// See table.h.
bool read_uvarint(const ByteSource& src, uint16_t* pos, uint16_t end, U64* out) {
    U64 value = {0, 0};
    uint8_t* bytes = reinterpret_cast<uint8_t*>(&value);  // little-endian: lo, then hi
    uint16_t p = *pos;
    uint8_t bit = 0;  // 7 * i: where this byte's 7 bits go
    for (uint8_t i = 0; i < 10; ++i, bit = static_cast<uint8_t>(bit + 7u)) {
        if (p >= end) return false;
        const uint8_t byte = src.at(p++);
        if (i == 9 && byte > 1) return false;  // would exceed 2^64 - 1 (or run past 10 bytes)
        const uint16_t bits = static_cast<uint16_t>((byte & 0x7Fu) << (bit & 7u));
        const uint8_t at = static_cast<uint8_t>(bit >> 3);
        bytes[at] |= static_cast<uint8_t>(bits);
        if (at < 7) bytes[at + 1] |= static_cast<uint8_t>(bits >> 8);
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
    TableValidator v;
    v.begin(src.size);
    for (uint16_t i = 0; i < src.size; ++i) v.feed(src.at(i));
    *h = TableHeader();
    if (src.size >= TABLE_HEADER_BYTES) parse_header(src, h);
    return v.finish(check_crc);
}

// See table.h.
void TableValidator::begin(uint16_t size) {
    crc_reg_ = CRC32_INIT;
    size_ = size;
    fed_ = 0;
    flags_ = 0;
    field_bits_ = 0;
    error_ = size < TABLE_OVERHEAD_BYTES ? TABLE_SIZE : TABLE_OK;
}

// See table.h.
void TableValidator::feed(uint8_t byte) {
    const uint16_t offset = fed_++;
    const uint16_t body = body_bytes(size_);
    if (offset < body) {
        crc_reg_ = crc32_update(crc_reg_, byte);
    } else {
        reinterpret_cast<uint8_t*>(&tail_)[(offset - body) & 3u] = byte;  // little-endian
    }
    if (error_ != TABLE_OK) return;
    if (offset < TABLE_HEADER_BYTES) {
        header_byte(offset, byte);
    } else if (offset < body) {
        stream_byte(byte);
    }
}

// See table.h.
TableCheck TableValidator::finish(bool check_crc) const {
    if (fed_ != size_) return TABLE_SIZE;
    if (error_ != TABLE_OK && error_ < TABLE_CRC) return error_;  // steps 1-4 come before the CRC
    return check_crc && tail_ != body_crc32() ? TABLE_CRC : error_;
}

// See table.h.
uint32_t TableValidator::body_crc32() const { return crc32_final(crc_reg_); }

// Header bytes in table order: the magic (step 2), the version fields (step 3), the ranges of
// step 4 field by field, and after the 36th byte the size check of step 1. Checking in byte order
// keeps the order of section 8 as the first failure is the one kept.
void TableValidator::header_byte(uint16_t offset, uint8_t byte) {
    if (offset < 4u) {
        if (byte != UK_READ_U8(&TABLE_MAGIC_BYTES[offset])) error_ = TABLE_MAGIC;
        return;
    }
    const uint8_t at = static_cast<uint8_t>(offset - 4u);  // offset in the header image
    if (at < 2) {
        if (byte != (at == 0 ? TABLE_FORMAT_VERSION : TABLE_HEADER_BYTES)) error_ = TABLE_VERSION;
    } else if (at < 4) {
        if (byte > TABLE_MAX_SHIFT) error_ = TABLE_HEADER;
    } else if (at < 8) {
        reinterpret_cast<uint8_t*>(&period_us_)[at - 4u] = byte;
        if (at == 7 && (period_us_ < 100 || period_us_ > 1000000ul)) error_ = TABLE_HEADER;
    } else if (at == 10 || at == 11) {
        // right_radius_delta_um: any i16 (the device does not use the radii)
    } else {
        if (at < 10) {
            reinterpret_cast<uint8_t*>(&counts_per_rev_)[at - 8u] = byte;
        } else if (at >= STREAM_FIELDS_AT) {
            reinterpret_cast<uint8_t*>(&fields_)[at - STREAM_FIELDS_AT] = byte;
        }
        field_bits_ |= byte;
        if ((NONZERO_FIELD_ENDS >> at) & 1u) {
            if (field_bits_ == 0) error_ = TABLE_HEADER;
            field_bits_ = 0;
        }
        if (at == TABLE_HEADER_BYTES - 5u && error_ == TABLE_OK) header_done();
    }
}

// The size check of step 1 on the complete header; then the left stream starts.
void TableValidator::header_done() {
    const uint16_t streams =
        static_cast<uint16_t>(size_ - TABLE_OVERHEAD_BYTES);  // size_ >= 40 here
    if (fields_.stream_bytes[0] > streams ||
        static_cast<uint16_t>(streams - fields_.stream_bytes[0]) != fields_.stream_bytes[1]) {
        error_ = TABLE_SIZE;
    } else {
        wheel_ = 0;
        start_stream();
    }
}

// Step 6 for the stream of wheel_ from its first byte.
void TableValidator::start_stream() {
    segments_left_ = fields_.segments[wheel_];
    stream_left_ = fields_.stream_bytes[wheel_];
    ticks_left_ = fields_.total_ticks;
    varint_bytes_ = 0;
    varints_left_ = 0;
    flags_ = 0;
}

// One stream byte: a segment head starts, a varint goes on or ends, the stream may end.
void TableValidator::stream_byte(uint8_t byte) {
    --stream_left_;
    if (varints_left_ == 0) {
        if (segments_left_ == 0) {
            error_ = TABLE_STREAM_LENGTH;  // bytes left after the declared segments
            return;
        }
        --segments_left_;
        const uint8_t kind = byte & 3u;
        varints_left_ = static_cast<uint8_t>((SEGMENT_VARINTS >> (2u * kind)) & 3u);
        flags_ =
            static_cast<uint8_t>((flags_ & VF_OVER) | VF_IN_HEAD);  // clears VF_TOO_BIG, VF_TICKS
    }
    const uint8_t index = varint_bytes_++;
    if (index == 9 && byte > 1) {
        error_ = TABLE_VARINT;  // more than 10 bytes, or above 2^64 - 1
        return;
    }
    if (flags_ & VF_IN_HEAD) head_bits(index, byte & 0x7Fu);
    if ((byte & 0x80u) == 0) varint_done();
    if (error_ == TABLE_OK && stream_left_ == 0) stream_done();
}

// Take the 7 bits of head byte `index`: n = head >> 2 gets bits 0..4 of byte 0, then 7 bits a
// byte at bit 7 * index - 2; each part is taken off this stream's remaining ticks at once.
void TableValidator::head_bits(uint8_t index, uint8_t bits) {
    uint32_t part = 0;
    if (index == 0) {
        part = bits >> 2;
    } else if (index < 5) {
        part = static_cast<uint32_t>(bits) << (7u * index - 2u);
        if (index == 4 && bits >= 0x40u) flags_ |= VF_TOO_BIG;
    } else if (bits != 0) {
        flags_ |= VF_TOO_BIG;
    }
    if (part != 0) flags_ |= VF_TICKS;
    if (part > ticks_left_) {
        flags_ |= VF_OVER;
    } else {
        ticks_left_ -= part;
    }
}

// A varint ended: a segment head must give 1 <= n < 2^32.
void TableValidator::varint_done() {
    varint_bytes_ = 0;
    --varints_left_;
    if ((flags_ & VF_IN_HEAD) == 0) return;
    flags_ &= static_cast<uint8_t>(~VF_IN_HEAD);
    if ((flags_ & VF_TOO_BIG) || (flags_ & VF_TICKS) == 0) error_ = TABLE_DURATION;
}

// The stream's last byte is in: every declared segment must be complete, the durations summed.
void TableValidator::stream_done() {
    if (varints_left_ != 0 || segments_left_ != 0) {
        error_ = TABLE_VARINT;  // the next varint would run past the stream's end
    } else if ((flags_ & VF_OVER) || ticks_left_ != 0) {
        error_ = TABLE_DURATION;
    } else if (wheel_ == 0) {
        wheel_ = 1;
        start_stream();
    }
}

}  // namespace uk
