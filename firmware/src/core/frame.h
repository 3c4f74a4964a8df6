// Framing (protocol/spec.md section 2): COBS-encoded body ending in 0x00; body = type, seq,
// payload, CRC-16/MCRF4XX (LE). A byte-at-a-time parser with a bounded buffer, and the encoder.
#ifndef UK_FRAME_H
#define UK_FRAME_H

#include <stdint.h>

namespace uk {

static const uint8_t FRAME_MAX_WIRE = 64;  // delimiter included
static const uint8_t FRAME_MAX_COBS = 63;  // bytes before the delimiter
static const uint8_t FRAME_MAX_BODY = 62;  // type + seq + payload + CRC
static const uint8_t FRAME_MIN_BODY = 4;
static const uint8_t FRAME_MAX_PAYLOAD = 58;

// What one byte did to the parser.
enum FrameEvent : uint8_t {
    FRAME_NONE = 0,  // byte consumed, no frame finished (also: empty frame ignored)
    FRAME_OK,        // a valid frame is in body()/body_len()
    FRAME_BAD,       // dropped: oversize, bad COBS or too short (counts rx_bad_frame)
    FRAME_BAD_CRC,   // dropped: CRC mismatch (counts rx_bad_crc)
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

// Streaming ESTOP detector over bytes the FrameParser has not read yet: the receiver rules of
// protocol/spec.md section 2 without a buffer. COBS is decoded on the fly (in a frame of at most
// 63 bytes, COBS byte i >= 1 stands for body byte i - 1: a code byte for the zero that ends the
// previous block) and the CRC-16 runs over the body; a valid body followed by its own
// little-endian CRC leaves the residue 0. Feed it a 0x00 first to put it at a frame boundary.
class EstopWatch {
public:
    // Feed one byte; true when it is the delimiter of a valid frame of type ESTOP (any seq, any
    // payload: the rule of Device::on_frame).
    bool push(uint8_t byte);

private:
    // The CRC register starts one zero byte before CRC16_INIT: the first code byte, which stands
    // for no body byte, folds in as that zero (crc16_update(0x3078, 0) == 0xFFFF).
    static const uint16_t CRC16_PRE_INIT = 0x3078;
    uint16_t crc_;
    uint8_t len_;   // COBS bytes of this frame; above FRAME_MAX_COBS: oversize or not an ESTOP
    uint8_t left_;  // bytes left in the current COBS block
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
