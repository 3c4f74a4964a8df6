// Framing (protocol/spec.md section 2): COBS-encoded body ending in 0x00; body = type, seq,
// payload, CRC-16/MCRF4XX (LE). A byte-at-a-time parser with a bounded buffer, and the encoder.
#ifndef UK_FRAME_H
#define UK_FRAME_H

#include <stdint.h>

namespace uk {

static const uint8_t FRAME_MAX_WIRE = 64;   // delimiter included
static const uint8_t FRAME_MAX_COBS = 63;   // bytes before the delimiter
static const uint8_t FRAME_MAX_BODY = 62;   // type + seq + payload + CRC
static const uint8_t FRAME_MIN_BODY = 4;
static const uint8_t FRAME_MAX_PAYLOAD = 58;

// What one byte did to the parser.
enum FrameEvent : uint8_t {
    FRAME_NONE = 0,   // byte consumed, no frame finished (also: empty frame ignored)
    FRAME_OK,         // a valid frame is in body()/body_len()
    FRAME_BAD,        // dropped: oversize, bad COBS or too short (counts rx_bad_frame)
    FRAME_BAD_CRC,    // dropped: CRC mismatch (counts rx_bad_crc)
};

class FrameParser {
public:
    // Start empty.
    void reset();
    // Feed one received byte.
    FrameEvent push(uint8_t byte);
    // The decoded body of the last FRAME_OK (valid until the next push).
    const uint8_t* body() const { return buf_; }
    uint8_t body_len() const { return body_len_; }
    // Message type and seq of the last FRAME_OK; payload and its length.
    uint8_t type() const { return buf_[0]; }
    uint8_t seq() const { return buf_[1]; }
    const uint8_t* payload() const { return buf_ + 2; }
    uint8_t payload_len() const { return static_cast<uint8_t>(body_len_ - 4u); }

private:
    FrameEvent finish();

    uint8_t buf_[FRAME_MAX_COBS];
    uint8_t len_;
    uint8_t body_len_;
    bool oversize_;
};

// COBS-decode `in` (no zero bytes, no delimiter) into `out` (may alias `in`); returns the body
// length or -1 when a block runs past the end.
int16_t cobs_decode(const uint8_t* in, uint8_t len, uint8_t* out);

// Build a whole wire frame: type, seq, payload, CRC, COBS and the 0x00 delimiter. `out` must
// hold FRAME_MAX_WIRE bytes; payload_len <= FRAME_MAX_PAYLOAD. Returns the wire length.
uint8_t encode_frame(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t payload_len,
                     uint8_t* out);

}  // namespace uk

#endif  // UK_FRAME_H
