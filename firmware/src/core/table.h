// Trajectory table version 3 (protocol/trajectory.md): header parsing and the full validation,
// from any byte source (RAM in tests, EEPROM on the device), on bytes fed one at a time.
#ifndef UK_TABLE_H
#define UK_TABLE_H

#include <stdint.h>

#include "fixed.h"

namespace uk {

// A read-only byte array the table code reads through: RAM, or an EEPROM slot (or a ring that
// maps table offsets onto the bytes received so far: the executor's readable limit says which).
struct ByteSource {
    uint8_t (*read)(const void* ctx, uint16_t offset);
    const void* ctx;
    uint16_t size;  // the table's size S
    // The byte at `offset` (callers keep offset < size).
    uint8_t at(uint16_t offset) const { return read(ctx, offset); }
};

// A ByteSource over a RAM buffer.
ByteSource ram_source(const uint8_t* data, uint16_t size);

static const uint8_t TABLE_FORMAT_VERSION = 3;
static const uint8_t TABLE_MAX_SHIFT = 40;
// Header byte 8 (codes2): bits 0-3 k_curve, bit 4 the channels flag, bits 5-7 zero.
static const uint8_t CODES2_CHANNELS = 0x10;
// Header bytes: 9 fixed ones and six varints of 1 to 5 bytes.
static const uint8_t TABLE_FIXED_HEADER_BYTES = 9;
static const uint8_t TABLE_MAX_HEADER_BYTES = 39;
// The smallest table: a 15-byte header, one stream byte and the CRC-32.
static const uint16_t TABLE_MIN_BYTES = 20;

// Segment kinds (the stream's 2-bit kind field).
enum SegmentKind : uint8_t { SEG_SLOPE = 0, SEG_CURVE = 1, SEG_KEEP = 2, SEG_SLOPE_CURVE = 3 };

// Result of validating a table, in the order of the format's validation section.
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

// The decoded header (header_bytes H: the segment stream starts there).
struct TableHeader {
    uint8_t format_version;
    uint8_t header_bytes;
    uint8_t slope_shift;
    uint8_t curve_shift;
    uint8_t k_ticks;  // exp-Golomb orders of the n - 1, slope and curve codes
    uint8_t k_slope;
    uint8_t k_curve;
    bool channels;  // codes2 bit 4: the streams are channels A (mean) and B (half-difference)
    uint32_t period_us;
    uint16_t counts_per_rev;
    int16_t right_radius_delta_um;  // right radius - left (odometry is the host's, not used here)
    uint32_t wheel_radius_um;       // the left wheel's
    uint32_t track_width_um;
    uint32_t total_ticks;
};

// Little-endian field readers on a ByteSource.
uint16_t read_u16(const ByteSource& src, uint16_t offset);
uint32_t read_u32(const ByteSource& src, uint16_t offset);

// Decode the header fields without range checks (a varint's bits above 32 are dropped); false
// when a varint is longer than 5 bytes or the header runs past src.size.
bool parse_header(const ByteSource& src, TableHeader* out);

// Validate a whole table as the format's validation section says (a TableValidator fed every
// byte); *out gets the header fields as parse_header reads them (all 0 for a table too short to
// hold its header). check_crc = false skips step 5.
UK_NOINLINE TableCheck validate_table(const ByteSource& src, TableHeader* out,
                                      bool check_crc = true);

// The checks of the validation section run on a table fed one byte at a time in table order (an
// upload as its chunks arrive, or a stored table read back): header varints, then the segment
// stream bit by bit (exp-Golomb codes, the interleaving sums of each wheel, the padding), with
// the CRC-32 folded on the way. Once every byte is in, finish() gives what checking the whole
// table gives, in the same order. (UK_NOINLINE below: inlined copies at each caller cost flash.)
class TableValidator {
public:
    // Start on a table of `size` bytes.
    UK_NOINLINE void begin(uint16_t size);
    // Take the next n bytes of the table (callers feed at most `size` bytes in all).
    UK_NOINLINE void feed(const uint8_t* data, uint8_t n);
    // Take the next byte of the table.
    void feed(uint8_t byte) { feed(&byte, 1); }
    // The first failed check once all `size` bytes are in (TABLE_SIZE while some are missing);
    // check_crc = false skips step 5.
    UK_NOINLINE TableCheck finish(bool check_crc) const;
    // CRC-32 of bytes [0, size - 4), the value the table's last four bytes must hold.
    uint32_t body_crc32() const;
    // Header fields the device matches against its own (valid once the header is in).
    uint32_t period_us() const { return period_us_; }
    uint16_t counts_per_rev() const { return counts_per_rev_; }
    // Bytes of the header once it has been read and checked (0 before, or after a failure in it).
    uint8_t header_bytes() const { return header_bytes_; }
    // True once the header is complete and passed its checks (period_us() etc. are then valid).
    bool header_done() const { return header_bytes_ != 0; }
    // The first failed check of steps 1-4 and 6 among the bytes fed so far (the CRC aside).
    TableCheck error() const { return error_; }
    uint16_t size() const { return size_; }
    uint16_t fed() const { return fed_; }

private:
    void header_byte(uint16_t offset, uint8_t byte);
    void header_varint_done();
    void feed_other(uint8_t byte);
    void stream_bytes(const uint8_t* data, uint8_t n);

    uint32_t tail_;       // the last four bytes fed (the table's CRC-32 once all are in)
    uint32_t crc_reg_;    // running CRC-32 of the body bytes fed so far
    uint32_t period_us_;  // header fields the commit checks against the device
    uint32_t rem_[2];     // total_ticks - E_L and total_ticks - E_R (the ticks each wheel has left)
    uint32_t value_;      // the header varint or stream code being read
    uint16_t size_;       // table bytes
    uint16_t fed_;        // bytes fed so far
    uint16_t counts_per_rev_;
    uint8_t header_bytes_;  // H once the header is complete, else 0
    uint8_t codes_;  // header byte 7 (k_ticks, k_slope), then byte 8 (k_curve, channels) in codes2_
    uint8_t codes2_;
    uint8_t phase_;  // header: varint index (VF_* in table.cpp); stream: what the next bit is
    uint8_t count_;  // header: bytes of the varint so far; stream: zeros counted, or bits to read
    uint8_t seg_;    // stream: kind (bits 0-1), wheel (2), field (3-4), wide (5), value needed (6)
    uint8_t k_;      // stream: the exp-Golomb order of the code being read
    TableCheck error_;  // first failed check of steps 1-4 or 6 (the CRC is kept apart)
};

}  // namespace uk

#endif  // UK_TABLE_H
