// Table executor: segment decoding at boundaries and the bookkeeping of each tick.
#include "executor.h"

#include "fixed.h"

namespace uk {

// See executor.h.
void Executor::start(const ByteSource& table, const TableHeader& header) {
    src_ = table;
    ticks_left_ = header.total_ticks;
    change_at_ = header.total_ticks;  // both wheels enter their first segment before the first tick
    slope_shift_ = header.slope_shift;
    curve_shift_ = header.curve_shift;
    for (uint8_t w = 0; w < 2; ++w) {
        WheelExecutor& e = wheel_[w];
        const U64 zero = {0, 0};
        e.p = e.r = e.d = e.j = zero;
        e.ends_at = header.total_ticks;
        e.next_ready = false;
        e.pos = header.stream_offset(w);
        e.end = static_cast<uint16_t>(e.pos + header.stream_bytes[w]);
    }
}

// See executor.h.
void Executor::clear() {
    ticks_left_ = change_at_ = 0;
    for (uint8_t w = 0; w < 2; ++w) {
        WheelExecutor& e = wheel_[w];
        const U64 zero = {0, 0};
        e.p = e.r = e.d = e.j = zero;
        e.ends_at = 0;
        e.next_ready = false;
        e.pos = e.end = 0;
    }
}

// Decode a wheel's next segment into its next_* fields.
void Executor::decode_next(WheelExecutor& w) {
    const U64 zero = {0, 0};
    U64 head = {4, 0};
    // The table was validated before the run: reads cannot fail; a failure acts as a 1-tick KEEP.
    if (!read_uvarint(src_, &w.pos, w.end, &head)) head = U64{4, 0};
    const uint8_t kind = static_cast<uint8_t>(head.lo & 3u);
    w.next_d = zero;
    w.next_j = zero;
    if (kind == SEG_SLOPE || kind == SEG_SLOPE_CURVE) {
        U64 a = zero;
        if (!read_uvarint(src_, &w.pos, w.end, &a)) a = zero;
        w.next_d = shl64(zigzag64(a), slope_shift_);
    }
    if (kind == SEG_CURVE || kind == SEG_SLOPE_CURVE) {
        U64 b = zero;
        if (!read_uvarint(src_, &w.pos, w.end, &b)) b = zero;
        w.next_j = shl64(zigzag64(b), curve_shift_);
    }
    w.next_kind = kind;
    w.next_n = (head.lo >> 2) | (head.hi << 30);
    if (w.next_n == 0) w.next_n = 1;
    w.next_ready = true;
}

// See executor.h.
void Executor::prefetch() {
    // A segment that has run out is left here, between ticks, rather than by the next tick.
    if (ticks_left_ != 0 && ticks_left_ == change_at_) catch_up();
    for (uint8_t i = 0; i < 2; ++i) {
        WheelExecutor& w = wheel_[i];
        if (!w.next_ready && w.pos < w.end) decode_next(w);
    }
}

// Enter a wheel's next segment: SLOPE sets D, CURVE sets J, KEEP clears J (trajectory.md).
void Executor::enter_segment(WheelExecutor& w) {
    if (!w.next_ready) decode_next(w);
    if (w.next_kind == SEG_SLOPE || w.next_kind == SEG_SLOPE_CURVE) w.d = w.next_d;
    w.j = w.next_j;  // zero unless the segment is a CURVE or SLOPE_CURVE
    // A validated table never runs a segment past the end; the guard keeps ends_at from wrapping.
    w.ends_at = w.next_n < ticks_left_ ? ticks_left_ - w.next_n : 0;
    w.next_ready = false;
}

// Enter each wheel's next segment whose current one has run out; note when the next change is due.
void Executor::catch_up() {
    for (uint8_t i = 0; i < 2; ++i) {
        if (wheel_[i].ends_at == ticks_left_) enter_segment(wheel_[i]);
    }
    const uint32_t a = wheel_[0].ends_at, b = wheel_[1].ends_at;
    change_at_ = a > b ? a : b;  // ticks_left_ counts down: the larger one comes first
}

// See executor.h.
bool Executor::begin_tick() {
    if (ticks_left_ == 0) return false;
    if (ticks_left_ == change_at_) catch_up();  // prefetch() did not run since a segment ran out
    --ticks_left_;
    return true;
}

// See executor.h.
bool Executor::advance() {
    if (!begin_tick()) return false;
    integrate(wheel_[0]);
    integrate(wheel_[1]);
    return true;
}

// See executor.h.
void Executor::step(Setpoint out[2]) {
    const bool running = advance();
    for (uint8_t i = 0; i < 2; ++i) {
        out[i] = setpoint(wheel_[i]);
        if (!running) out[i].rate_q16 = 0;
    }
}

// See executor.h.
int64_t Executor::position_q16_full(uint8_t wheel) const {
    const U64 p = wheel_[wheel & 1u].p;
    // Arithmetic shift by 16 of the two's complement pattern, written without signed overflow.
    const uint64_t bits = (static_cast<uint64_t>(p.hi) << 32) | p.lo;
    const uint64_t sign_fill = (p.hi >> 31) ? 0xFFFF000000000000ull : 0;
    return static_cast<int64_t>((bits >> 16) | sign_fill);
}

}  // namespace uk
