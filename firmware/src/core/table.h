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
static const uint8_t TABLE_FORMAT_VERSION = 1;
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
    uint16_t reserved;
    uint32_t wheel_radius_um;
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

// Validate a whole table as trajectory.md section 8 says; fills *out when it gets that far.
// check_crc = false skips step 5 (for a caller that already folded the CRC as bytes arrived).
TableCheck validate_table(const ByteSource& src, TableHeader* out, bool check_crc = true);

}  // namespace uk

#endif  // UK_TABLE_H
