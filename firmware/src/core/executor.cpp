// Table executor: segment decoding at boundaries, three wrapping 64-bit additions per wheel a tick.
#include "executor.h"

#include "fixed.h"

namespace uk {
namespace {

// Bits 16..47 of a 64-bit pattern as int32 (the Q16 view of a 2^-32 quantity), via byte moves.
inline uint32_t bits_16_to_47(uint64_t v) {
    const uint32_t lo = static_cast<uint32_t>(v);
    const uint32_t hi = static_cast<uint32_t>(v >> 32);
    return (lo >> 16) | (hi << 16);
}

}  // namespace

// See executor.h.
void Executor::start(const ByteSource& table, const TableHeader& header) {
    src_ = table;
    total_ticks_ = header.total_ticks;
    tick_ = 0;
    slope_shift_ = header.slope_shift;
    curve_shift_ = header.curve_shift;
    for (uint8_t w = 0; w < 2; ++w) {
        WheelExecutor& e = wheel_[w];
        e.p = e.r = e.d = e.j = 0;
        e.remaining = 0;
        e.pos = header.stream_offset(w);
        e.end = static_cast<uint16_t>(e.pos + header.stream_bytes[w]);
    }
}

// Decode the next segment of a wheel and apply its "on entering" rule.
void Executor::enter_segment(WheelExecutor& w) {
    uint64_t head = 0;
    uint64_t a = 0;
    uint64_t b = 0;
    // The table was validated before the run: reads cannot fail; a failure ends the segment at once.
    if (!read_uvarint(src_, &w.pos, w.end, &head)) head = 4;  // 1-tick KEEP
    const uint8_t kind = static_cast<uint8_t>(head & 3u);
    if (kind == SEG_SLOPE || kind == SEG_SLOPE_CURVE) {
        if (!read_uvarint(src_, &w.pos, w.end, &a)) a = 0;
        w.d = zigzag_decode(a) << slope_shift_;
    }
    if (kind == SEG_CURVE || kind == SEG_SLOPE_CURVE) {
        if (!read_uvarint(src_, &w.pos, w.end, &b)) b = 0;
        w.j = zigzag_decode(b) << curve_shift_;
    } else {
        w.j = 0;
    }
    w.remaining = static_cast<uint32_t>(head >> 2);
    if (w.remaining == 0) w.remaining = 1;
}

// Rules 1 to 5 of one tick for one wheel.
void Executor::advance(WheelExecutor& w) {
    if (w.remaining == 0) enter_segment(w);
    w.d += w.j;
    w.r += w.d;
    w.p += w.r;
    --w.remaining;
}

// See executor.h.
void Executor::step(Setpoint out[2]) {
    const bool running = tick_ < total_ticks_;
    for (uint8_t i = 0; i < 2; ++i) {
        WheelExecutor& w = wheel_[i];
        if (running) advance(w);
        out[i].rate_q16 = running ? static_cast<int32_t>(bits_16_to_47(w.r)) : 0;
        out[i].position_q16 = bits_16_to_47(w.p);
    }
    if (running) ++tick_;
}

// See executor.h.
int64_t Executor::position_q16_full(uint8_t wheel) const {
    const uint64_t p = wheel_[wheel & 1u].p;
    // Arithmetic shift by 16 of the two's complement pattern, written without signed overflow.
    const uint64_t shifted = p >> 16;
    const uint64_t sign_fill = (p >> 63) ? 0xFFFF000000000000ull : 0;
    return static_cast<int64_t>(shifted | sign_fill);
}

}  // namespace uk
