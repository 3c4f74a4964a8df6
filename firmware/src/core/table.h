// Trajectory table v1 (protocol/trajectory.md): header parsing, validation and varint reading
// from any byte source (RAM in tests, EEPROM on the device).
#ifndef UK_TABLE_H
#define UK_TABLE_H

#include <stdint.h>

#include "fixed.h"

namespace uk {

// A read-only byte array the table code reads through: RAM, or an EEPROM slot.
struct ByteSource {
    uint8_t (*read)(const void* ctx, uint16_t offset);
    const void* ctx;
    uint16_t size;
    // The byte at `offset` (callers keep offset < size).
    uint8_t at(uint16_t offset) const { return read(ctx, offset); }
};

// A ByteSource over a RAM buffer.
ByteSource ram_source(const uint8_t* data, uint16_t size);

static const uint16_t TABLE_HEADER_BYTES = 36;
static const uint16_t TABLE_OVERHEAD_BYTES = 40;  // header + CRC32
static const uint8_t TABLE_FORMAT_VERSION = 2;
static const uint8_t TABLE_MAX_SHIFT = 40;

// Segment kinds (header varint & 3).
enum SegmentKind : uint8_t { SEG_SLOPE = 0, SEG_CURVE = 1, SEG_KEEP = 2, SEG_SLOPE_CURVE = 3 };

// Result of validating a table, in the order of trajectory.md section 8.
enum TableCheck : uint8_t {
    TABLE_OK = 0,
    TABLE_SIZE,
    TABLE_MAGIC,
    TABLE_VERSION,
    TABLE_HEADER,
    TABLE_CRC,
    TABLE_VARINT,
    TABLE_DURATION,
    TABLE_STREAM_LENGTH,
};

// The decoded 36-byte header.
struct TableHeader {
    uint8_t format_version;
    uint8_t header_bytes;
    uint8_t slope_shift;
    uint8_t curve_shift;
    uint32_t period_us;
    uint16_t counts_per_rev;
    int16_t right_radius_delta_um;  // right radius - left (odometry is the host's, not used here)
    uint32_t wheel_radius_um;       // the left wheel's
    uint32_t track_width_um;
    uint32_t total_ticks;
    uint16_t segments[2];      // left, right
    uint16_t stream_bytes[2];  // left, right
    // Offset of a wheel's stream from the start of the table.
    uint16_t stream_offset(uint8_t wheel) const {
        return static_cast<uint16_t>(TABLE_HEADER_BYTES + (wheel ? stream_bytes[0] : 0));
    }
};

// Little-endian field readers on a ByteSource.
uint16_t read_u16(const ByteSource& src, uint16_t offset);
uint32_t read_u32(const ByteSource& src, uint16_t offset);

// Decode the header fields (no checks; src.size >= TABLE_HEADER_BYTES).
void parse_header(const ByteSource& src, TableHeader* out);

// Read one uvarint at *pos, never past `end`; false on the `varint` error of section 8.
// The value is returned in 32-bit halves (see fixed.h).
bool read_uvarint(const ByteSource& src, uint16_t* pos, uint16_t end, U64* out);

// Validate a whole table as trajectory.md section 8 says (a TableValidator fed every byte); *out
// gets the header fields as read (all 0 for a table shorter than its header).
// check_crc = false skips step 5.
UK_NOINLINE TableCheck validate_table(const ByteSource& src, TableHeader* out,
                                      bool check_crc = true);

// The checks of trajectory.md section 8 run on a table fed one byte at a time in table order (an
// upload as its chunks arrive, or a stored table read back), with the CRC-32 folded on the way.
// Once every byte is in, finish() gives what checking the whole table gives, in the same order.
// (UK_NOINLINE below: inlined copies at each caller would cost flash.)
class TableValidator {
public:
    // Start on a table of `size` bytes.
    UK_NOINLINE void begin(uint16_t size);
    // Take the next byte of the table (callers feed at most `size` bytes).
    void feed(uint8_t byte);
    // The first failed check once all `size` bytes are in (TABLE_SIZE while some are missing);
    // check_crc = false skips step 5.
    UK_NOINLINE TableCheck finish(bool check_crc) const;
    // CRC-32 of bytes [0, size - 4), the value the table's last four bytes must hold.
    uint32_t body_crc32() const;
    // Header fields the device matches against its own (valid once the header is in).
    uint32_t period_us() const { return period_us_; }
    uint16_t counts_per_rev() const { return counts_per_rev_; }
    uint16_t size() const { return size_; }
    uint16_t fed() const { return fed_; }

private:
    // The header fields the stream checks need (table offsets [24, 36), in table order).
    struct StreamFields {
        uint32_t total_ticks;
        uint16_t segments[2];
        uint16_t stream_bytes[2];
    };

    void header_byte(uint16_t offset, uint8_t byte);
    void header_done();
    UK_NOINLINE void start_stream();
    void stream_byte(uint8_t byte);
    void head_bits(uint8_t index, uint8_t bits);
    void varint_done();
    void stream_done();

    StreamFields fields_;
    uint32_t period_us_;  // header fields the commit checks against the device
    uint16_t counts_per_rev_;
    uint32_t tail_;           // the last four bytes fed (the table's CRC-32 once all are in)
    uint32_t crc_reg_;        // running CRC-32 of the body bytes fed so far
    uint32_t ticks_left_;     // total_ticks minus the durations of this stream so far
    uint16_t size_;           // table bytes
    uint16_t fed_;            // bytes fed so far
    uint16_t segments_left_;  // segments of this stream not yet started
    uint16_t stream_left_;    // bytes of this stream not yet fed
    uint8_t wheel_;           // 0 left, 1 right
    uint8_t varint_bytes_;    // bytes read of the current varint
    uint8_t varints_left_;    // varints of the current segment still to end (0: at a segment start)
    uint8_t flags_;           // VF_* bits (table.cpp)
    uint8_t field_bits_;      // OR of the bytes of the header field being read
    TableCheck error_;        // first failed check of steps 1-4 or 6 (the CRC is kept apart)
};

}  // namespace uk

#endif  // UK_TABLE_H
