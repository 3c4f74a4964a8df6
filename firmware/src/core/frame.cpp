// COBS framing with CRC-16: the receiver rules of protocol/spec.md section 2, in order.
#include "frame.h"

#include "crc.h"
#include "proto.h"

// Out of line and not specialised for one object: absolute addresses of a global's members cost
// more flash on the AVR than a pointer does.
#if defined(__AVR__)
#define UK_OUT_OF_LINE __attribute__((noinline, noclone))
#else
#define UK_OUT_OF_LINE
#endif

namespace uk {

// See frame.h.
void FrameParser::reset() {
    len_ = 0;
    body_len_ = 0;
    oversize_ = false;
}

// See frame.h.
FrameEvent FrameParser::push(uint8_t byte) {
    if (byte == 0) return finish();
    if (oversize_) return FRAME_NONE;
    if (len_ == FRAME_MAX_COBS) {
        oversize_ = true;  // rule 2: drop everything up to the next delimiter
        return FRAME_NONE;
    }
    buf_[len_++] = byte;
    return FRAME_NONE;
}

// A delimiter arrived: decide what the accumulated bytes were (rules 1 to 5).
FrameEvent FrameParser::finish() {
    const uint8_t len = len_;
    const bool oversize = oversize_;
    len_ = 0;
    oversize_ = false;
    if (oversize) return FRAME_BAD;
    if (len == 0) return FRAME_NONE;
    const int16_t n = cobs_decode(buf_, len, buf_);
    if (n < FRAME_MIN_BODY) return FRAME_BAD;
    if (crc16(buf_, static_cast<uint16_t>(n)) != 0) return FRAME_BAD_CRC;
    body_len_ = static_cast<uint8_t>(n);
    return FRAME_OK;
}

// See frame.h.
UK_OUT_OF_LINE bool EstopWatch::push(uint8_t byte) {
    uint8_t len = len_;
    if (byte == 0) {
        // `len` COBS bytes carry len - 1 body bytes
        const bool estop = len > FRAME_MIN_BODY && len <= FRAME_MAX_COBS && left_ == 0 && crc_ == 0;
        crc_ = CRC16_PRE_INIT;
        len_ = 0;
        left_ = 0;
        return estop;
    }
    if (len > FRAME_MAX_COBS) return false;  // skip to the next delimiter
    uint8_t left = left_;
    uint8_t body = byte;
    if (left == 0) {  // a code byte: the zero that ends the previous block
        left = byte;
        body = 0;
    }
    left_ = static_cast<uint8_t>(left - 1u);
    crc_ = crc16_update(crc_, body);
    if (len == 1 && body != static_cast<uint8_t>(proto::MsgType::ESTOP)) len = FRAME_MAX_COBS;
    len_ = static_cast<uint8_t>(len + 1u);
    return false;
}

// See frame.h.
int16_t cobs_decode(const uint8_t* in, uint8_t len, uint8_t* out) {
    uint8_t r = 0;
    uint8_t w = 0;
    while (r < len) {
        const uint8_t code = in[r++];
        if (code == 0) return -1;
        const uint8_t copy = static_cast<uint8_t>(code - 1u);
        if (copy > len - r) return -1;
        for (uint8_t i = 0; i < copy; ++i) out[w++] = in[r++];
        if (code != 0xFF && r < len) out[w++] = 0;
    }
    return w;
}

// See frame.h.
uint8_t encode_frame(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t payload_len,
                     uint8_t* out) {
    uint8_t body[FRAME_MAX_BODY];
    if (payload_len > FRAME_MAX_PAYLOAD) payload_len = FRAME_MAX_PAYLOAD;
    body[0] = type;
    body[1] = seq;
    for (uint8_t i = 0; i < payload_len; ++i) body[2 + i] = payload[i];
    const uint8_t n = static_cast<uint8_t>(payload_len + 2u);
    const uint16_t crc = crc16(body, n);
    body[n] = static_cast<uint8_t>(crc);
    body[n + 1] = static_cast<uint8_t>(crc >> 8);
    const uint8_t body_len = static_cast<uint8_t>(n + 2u);
    // COBS: each block starts with the distance to the next zero (bodies < 254 bytes).
    uint8_t code_at = 0;
    uint8_t w = 1;
    uint8_t code = 1;
    for (uint8_t i = 0; i < body_len; ++i) {
        if (body[i] == 0) {
            out[code_at] = code;
            code_at = w++;
            code = 1;
        } else {
            out[w++] = body[i];
            ++code;
        }
    }
    out[code_at] = code;
    out[w++] = 0;
    return w;
}

}  // namespace uk
