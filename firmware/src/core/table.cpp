// Trajectory table v3: header fields and the full validation of the format, fed byte by byte.
#include "table.h"

#include "crc.h"
#include "proto.h"

namespace uk {
namespace {

// ByteSource read function for RAM buffers.
uint8_t ram_read(const void* ctx, uint16_t offset) {
    return static_cast<const uint8_t*>(ctx)[offset];
}

// The table's first four bytes.
const uint8_t TABLE_MAGIC_BYTES[4] UK_PROGMEM = {'U', 'K', 'T', 'B'};

// Header varints, in table order.
enum HeaderVarint : uint8_t {
    HV_PERIOD = 0,
    HV_COUNTS_PER_REV,
    HV_RADIUS_DELTA,
    HV_WHEEL_RADIUS,
    HV_TRACK_WIDTH,
    HV_TOTAL_TICKS,
    HV_COUNT
};

// What the next stream bit is (TableValidator::phase_ once the header is in).
enum StreamPhase : uint8_t { PH_KIND0 = 0, PH_KIND1, PH_ZEROS, PH_BITS, PH_END };

// TableValidator::seg_ fields.
const uint8_t SEG_KIND_MASK = 3;
const uint8_t SEG_RIGHT = 4;        // the segment is the right wheel's
const uint8_t SEG_FIELD_SHIFT = 3;  // bits 3-4: 0 the n - 1 code, 1 the slope, 2 the curve
const uint8_t SEG_FIELD_MASK = 3u << SEG_FIELD_SHIFT;
const uint8_t SEG_WIDE = 0x20;  // the code being read has z + k = 32 (m has 33 bits)
const uint8_t SEG_FIELD_CURVE = 2u << SEG_FIELD_SHIFT;
const uint8_t SEG_VALUE = 0x40;  // its value is needed (an n - 1 code, or a wide one)
const uint8_t SEG_DONE = 0x80;   // the segment's wheel has no ticks left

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
bool parse_header(const ByteSource& src, TableHeader* h) {
    if (src.size < TABLE_FIXED_HEADER_BYTES) return false;
    h->format_version = src.at(4);
    h->slope_shift = src.at(5);
    h->curve_shift = src.at(6);
    const uint8_t codes = src.at(7);
    h->k_ticks = codes & 15u;
    h->k_slope = codes >> 4;
    const uint8_t codes2 = src.at(8);
    h->k_curve = codes2 & 15u;
    h->channels = (codes2 & CODES2_CHANNELS) != 0;
    uint32_t v[HV_COUNT];
    uint16_t pos = TABLE_FIXED_HEADER_BYTES;
    for (uint8_t f = 0; f < HV_COUNT; ++f) {
        uint32_t value = 0;
        for (uint8_t i = 0;; ++i) {
            if (pos >= src.size) return false;
            const uint8_t byte = src.at(pos++);
            value |= static_cast<uint32_t>(byte & 0x7Fu) << (7u * i);  // bits above 31 dropped
            if ((byte & 0x80u) == 0) break;
            if (i == 4) return false;
        }
        v[f] = value;
    }
    h->header_bytes = static_cast<uint8_t>(pos);
    h->period_us = v[HV_PERIOD];
    h->counts_per_rev = static_cast<uint16_t>(v[HV_COUNTS_PER_REV]);
    const uint16_t zz = static_cast<uint16_t>(v[HV_RADIUS_DELTA]);
    h->right_radius_delta_um = static_cast<int16_t>((zz >> 1) ^ (0u - (zz & 1u)));
    h->wheel_radius_um = v[HV_WHEEL_RADIUS];
    h->track_width_um = v[HV_TRACK_WIDTH];
    h->total_ticks = v[HV_TOTAL_TICKS];
    return true;
}

// See table.h.
TableCheck validate_table(const ByteSource& src, TableHeader* h, bool check_crc) {
    TableValidator v;
    v.begin(src.size);
    for (uint16_t i = 0; i < src.size; ++i) v.feed(src.at(i));
    if (!parse_header(src, h)) *h = TableHeader();
    return v.finish(check_crc);
}

// See table.h.
void TableValidator::begin(uint16_t size) {
    crc_reg_ = CRC32_INIT;
    tail_ = 0;
    value_ = 0;
    size_ = size;
    fed_ = 0;
    header_bytes_ = 0;
    phase_ = HV_PERIOD;
    count_ = 0;
    error_ = size < TABLE_MIN_BYTES ? TABLE_SIZE : TABLE_OK;
}

// See table.h. Runs of stream bytes go to stream_bytes() whole; the header, the CRC bytes and
// whatever follows a failed check go byte by byte.
void TableValidator::feed(const uint8_t* data, uint8_t n) {
    while (n != 0) {
        const uint16_t body = body_bytes(size_);
        if (error_ == TABLE_OK && header_bytes_ != 0 && fed_ < body) {
            const uint16_t room = static_cast<uint16_t>(body - fed_);
            const uint8_t m = room < n ? static_cast<uint8_t>(room) : n;
            stream_bytes(data, m);
            data += m;
            n = static_cast<uint8_t>(n - m);
        } else {
            feed_other(*data++);
            --n;
        }
    }
}

// One byte outside the stream's checks: a header byte, a CRC byte, or one after a failure.
void TableValidator::feed_other(uint8_t byte) {
    const uint16_t offset = fed_++;
    const uint16_t body = body_bytes(size_);
    if (offset < body) {
        crc_reg_ = crc32_update(crc_reg_, byte);
    } else {
        reinterpret_cast<uint8_t*>(&tail_)[(offset - body) & 3u] = byte;  // little-endian
    }
    if (error_ == TABLE_OK && header_bytes_ == 0) {
        header_byte(offset, byte);  // a header that runs into the CRC bytes is still read
    }
}

// See table.h.
TableCheck TableValidator::finish(bool check_crc) const {
    if (fed_ != size_) return TABLE_SIZE;
    if (error_ != TABLE_OK && error_ < TABLE_CRC) return error_;  // steps 1-4 come before the CRC
    if (error_ == TABLE_OK && header_bytes_ == 0) return TABLE_SIZE;  // the header never ended
    return check_crc && tail_ != body_crc32() ? TABLE_CRC : error_;
}

// See table.h.
uint32_t TableValidator::body_crc32() const { return crc32_final(crc_reg_); }

// Header bytes in table order: the magic (step 2), the version (step 3), the shifts and code
// orders, then the six varints, each range-checked as it ends (step 4). Checking in byte order
// keeps the order of the validation section, as the first failure is the one kept.
void TableValidator::header_byte(uint16_t offset, uint8_t byte) {
    if (offset < 4u) {
        if (byte != UK_READ_U8(&TABLE_MAGIC_BYTES[offset])) error_ = TABLE_MAGIC;
    } else if (offset == 4u) {
        if (byte != TABLE_FORMAT_VERSION) error_ = TABLE_VERSION;
    } else if (offset < 7u) {
        if (byte > TABLE_MAX_SHIFT) error_ = TABLE_HEADER;
    } else if (offset == 7u) {
        codes_ = byte;
    } else if (offset == 8u) {
        codes2_ = byte;
        if (byte & 0xE0u) error_ = TABLE_HEADER;  // bits 5-7; bit 4 is the channels flag
    } else {
        // Bits 28..34 in the 5th byte: any above bit 31 puts the value out of every range.
        if (count_ == 4 && (byte & 0x70u)) {
            error_ = TABLE_HEADER;
            return;
        }
        value_ |= static_cast<uint32_t>(byte & 0x7Fu) << (7u * count_);
        if ((byte & 0x80u) == 0) return header_varint_done();
        if (++count_ == 5) error_ = TABLE_HEADER;  // longer than 5 bytes
    }
}

// A header varint ended: its range, then the next one or, after the sixth, the header's end
// (step 4's size check) and the stream's start.
void TableValidator::header_varint_done() {
    const uint32_t v = value_;
    const uint32_t total_ticks = v;  // read when phase_ is HV_TOTAL_TICKS, the last varint
    bool ok = v != 0;                // counts_per_rev, wheel_radius_um, track_width_um, total_ticks
    if (phase_ == HV_PERIOD) {
        ok = v >= 100u && v <= 1000000ul;
        period_us_ = v;
    } else if (phase_ == HV_COUNTS_PER_REV) {
        ok = ok && v <= 0xFFFFu;
        counts_per_rev_ = static_cast<uint16_t>(v);
    } else if (phase_ == HV_RADIUS_DELTA) {
        ok = v <= 0xFFFFu;  // the zigzag codes of -32768..32767
    }
    if (!ok) {
        error_ = TABLE_HEADER;
        return;
    }
    value_ = 0;
    count_ = 0;
    if (++phase_ < HV_COUNT) return;
    const uint8_t h = static_cast<uint8_t>(fed_);  // the header ends with this byte
    if (static_cast<uint16_t>(h + 5u) > size_) {
        error_ = TABLE_SIZE;  // no room for a stream byte and the CRC
        return;
    }
    header_bytes_ = h;
    rem_[0] = rem_[1] = total_ticks;
    phase_ = PH_KIND0;
}

// Stream bytes (n of them, all before the CRC), least significant bit first, CRC-folded, in one
// loop on locals (the state is loaded once per call, no calls but the CRC's): a code's zero run
// bit by bit, then its z + k value bits, kept only where they decide a check (an n - 1 code, or a
// code whose m has 33 bits: any other slope or curve code is in range, and its bits are skipped in
// one step). A byte after the stream is complete leaves 8 or more bits to spare; a stream still
// incomplete after its last byte runs past its end. After a failure the rest is CRC-folded only.
void TableValidator::stream_bytes(const uint8_t* data, uint8_t n) {
    uint32_t crc = crc_reg_;
    uint8_t phase = phase_;
    uint8_t seg = seg_;
    uint8_t count = count_;
    uint8_t k = k_;
    uint32_t v = value_;
    uint32_t rem0 = rem_[0], rem1 = rem_[1];
    for (uint8_t j = 0; j < n; ++j) crc = crc32_step(crc, data[j]);
    crc_reg_ = crc;
    TableCheck err = TABLE_OK;
    uint8_t i = 0;
    while (i < n) {
        const uint8_t byte = data[i++];
        if (phase == PH_END) {
            err = TABLE_STREAM_LENGTH;
            goto failed;
        }
        uint8_t bits = byte;  // the bits not read yet, the next one in bit 0
        uint8_t left = 8;     // how many
        for (;;) {
            if (phase == PH_BITS) {
                if ((seg & SEG_VALUE) == 0) {
                    if (count > left) {  // the rest of the byte belongs to the code
                        count = static_cast<uint8_t>(count - left);
                        break;
                    }
                    bits = static_cast<uint8_t>(bits >> count);  // count <= left <= 8
                    left = static_cast<uint8_t>(left - count);
                } else {
                    for (; count != 0; --count, --left) {
                        if (left == 0) goto next_byte;
                        v = (v << 1) | (bits & 1u);  // a wide m's leading 1 leaves the 32 bits
                        bits = static_cast<uint8_t>(bits >> 1);
                    }
                    // The code is complete: u = m - 2^k must fit 32 bits; an n - 1 code's n = u + 1
                    // must keep its wheel's sum within total_ticks (checked before the payloads).
                    const uint16_t base = static_cast<uint16_t>(1u << k);  // k <= 15
                    if ((seg & SEG_WIDE) && v >= base) {
                        err = TABLE_VARINT;  // u > 2^32 - 1
                        goto failed;
                    }
                    if ((seg & SEG_FIELD_MASK) == 0) {
                        const uint32_t u = v - base;  // for a wide m: 2^32 + v - 2^k, mod 2^32
                        uint32_t& rem = (seg & SEG_RIGHT) ? rem1 : rem0;
                        if (u >= rem) {
                            err = TABLE_DURATION;
                            goto failed;
                        }
                        rem -= u + 1u;
                        if (rem == 0) seg |= SEG_DONE;  // this wheel's segments are all read
                    }
                }
                // The segment's next code (a slope for SLOPE and SLOPE_CURVE, a curve for CURVE and
                // SLOPE_CURVE), or the next segment, or the end once both wheels' sums are
                // total_ticks.
                const uint8_t kind = seg & SEG_KIND_MASK;
                const uint8_t field = seg & SEG_FIELD_MASK;
                uint8_t next;
                if (field == 0 && (kind == SEG_SLOPE || kind == SEG_SLOPE_CURVE)) {
                    next = 1;
                } else if (field != SEG_FIELD_CURVE &&
                           (kind == SEG_CURVE || kind == SEG_SLOPE_CURVE)) {
                    next = 2;
                } else if ((seg & SEG_DONE) && ((seg & SEG_RIGHT) ? rem0 : rem1) == 0) {
                    phase = PH_END;
                    if (bits != 0) {
                        err = TABLE_STREAM_LENGTH;  // a padding bit that is not 0
                        goto failed;
                    }
                    break;
                } else {
                    phase = PH_KIND0;
                    continue;
                }
                seg = static_cast<uint8_t>((seg & (SEG_KIND_MASK | SEG_RIGHT | SEG_DONE)) |
                                           (next << SEG_FIELD_SHIFT));
                k = next == 1 ? static_cast<uint8_t>(codes_ >> 4)
                              : static_cast<uint8_t>(codes2_ & 15u);
                phase = PH_ZEROS;
                count = 0;
            } else if (phase == PH_ZEROS) {
                while ((bits & 1u) == 0) {
                    if (left == 0) break;
                    bits = static_cast<uint8_t>(bits >> 1);
                    --left;
                    ++count;
                }
                if (count > static_cast<uint8_t>(32u - k)) {
                    err = TABLE_VARINT;  // m would need more than 33 bits
                    goto failed;
                }
                if (left == 0) break;
                bits = static_cast<uint8_t>(bits >> 1);  // the 1 that ends the zero run
                --left;
                count = static_cast<uint8_t>(count + k);  // the value's bits after that 1
                if (count == 32) seg |= SEG_WIDE | SEG_VALUE;
                v = 1;
                phase = PH_BITS;
            } else {
                // The kind, most significant bit first (PH_KIND1: its first bit is in seg already),
                // then the wheel by the interleaving rule (left on a tie), then its n - 1 code.
                if (left == 0) break;
                if (phase == PH_KIND0) {
                    seg = static_cast<uint8_t>((bits & 1u) << 1);
                    bits = static_cast<uint8_t>(bits >> 1);
                    if (--left == 0) {
                        phase = PH_KIND1;
                        break;
                    }
                }
                seg = static_cast<uint8_t>(seg | (bits & 1u) | SEG_VALUE);
                bits = static_cast<uint8_t>(bits >> 1);
                --left;
                if (rem0 < rem1) seg |= SEG_RIGHT;
                k = static_cast<uint8_t>(codes_ & 15u);
                phase = PH_ZEROS;
                count = 0;
            }
        }
    next_byte:;
    }
    if (phase != PH_END && fed_ + n == body_bytes(size_)) err = TABLE_VARINT;
failed:
    fed_ = static_cast<uint16_t>(fed_ + n);
    phase_ = phase;
    seg_ = seg;
    count_ = count;
    k_ = k;
    value_ = v;
    rem_[0] = rem0;
    rem_[1] = rem1;
    if (err != TABLE_OK) error_ = err;
}

}  // namespace uk
