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

namespace {

// A COBS encoder writing into a frame buffer: each block starts with the distance to the next
// zero (bodies are shorter than 254 bytes, so no block is ever full).
struct CobsWriter {
    uint8_t* out;
    uint8_t code_at;
    uint8_t w;
    uint8_t code;
    uint16_t crc;  // CRC-16 of the body bytes so far

    // Append a body byte that the CRC covers.
    inline __attribute__((always_inline)) void put_checked(uint8_t b) {
        crc = crc16_update(crc, b);
        put(b);
    }

    // Append a body byte.
    inline __attribute__((always_inline)) void put(uint8_t b) {
        if (b == 0) {
            out[code_at] = code;
            code_at = w++;
            code = 1;
        } else {
            out[w++] = b;
            ++code;
        }
    }
};

}  // namespace

// See frame.h. One pass: each byte goes into the CRC and out through COBS at once (a reply is
// encoded between two control ticks, so this is on the main loop's longest step).
#if defined(__AVR__)
__attribute__((flatten))
#endif
uint8_t
encode_frame(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t payload_len, uint8_t* out) {
    if (payload_len > FRAME_MAX_PAYLOAD) payload_len = FRAME_MAX_PAYLOAD;
    CobsWriter c{out, 0, 1, 1, CRC16_INIT};
    c.put_checked(type);
    c.put_checked(seq);
    for (uint8_t i = 0; i < payload_len; ++i) c.put_checked(payload[i]);
    const uint16_t crc = c.crc;
    c.put(static_cast<uint8_t>(crc));
    c.put(static_cast<uint8_t>(crc >> 8));
    out[c.code_at] = c.code;
    out[c.w++] = 0;
    return c.w;
}

}  // namespace uk
