// Table executor: the interleaved segment stream decoded between ticks, and the bookkeeping of
// each tick.
#include "executor.h"

#include "fixed.h"

namespace uk {
namespace {

// Bits of the segment stream, the least significant bit of each byte first, never read at or
// past `end`.
struct BitReader {
    const ByteSource* src;
    uint16_t next;  // the byte to load next
    uint16_t end;   // the first byte that may not be read
    uint8_t cur;    // the loaded byte's bits not read yet, the next one in bit 0
    uint8_t left;   // how many
};

// An exp-Golomb code of order k into *u: the zero run z, then m = 1 and z + k more bits, u = m -
// 2^k. False when the code needs a bit at or past the end, or its value does not fit 32 bits
// (z + k > 32, or u > 2^32 - 1): the reader is then left as it was. The reader's state is kept
// in locals (registers) for the bit loops.
UK_NOINLINE bool read_code(BitReader& r, uint8_t k, uint32_t* u) {
    uint16_t next = r.next;
    uint8_t cur = r.cur, left = r.left;
    uint8_t n = k;  // z + k: the bits of m after its leading 1
    for (;;) {
        if (left == 0) {
            if (next >= r.end) return false;
            cur = r.src->at(next++);
            left = 8;
        }
        if (cur == 0) {  // the rest of this byte is zeros
            n = static_cast<uint8_t>(n + left);
            left = 0;
            if (n > 32) return false;
            continue;
        }
        const uint8_t b = cur & 1u;
        cur = static_cast<uint8_t>(cur >> 1);
        --left;
        if (b) break;
        if (++n > 32) return false;
    }
    uint32_t m = 1;
    for (uint8_t i = n; i != 0; --i) {
        if (left == 0) {
            if (next >= r.end) return false;
            cur = r.src->at(next++);
            left = 8;
        }
        m = (m << 1) | (cur & 1u);  // with n = 32 the leading 1 leaves the 32 bits
        cur = static_cast<uint8_t>(cur >> 1);
        --left;
    }
    const uint32_t base = static_cast<uint32_t>(1) << k;
    if (n == 32 && m >= base) return false;
    *u = m - base;  // with n = 32: 2^32 + m - 2^k, mod 2^32
    r.next = next;
    r.cur = cur;
    r.left = left;
    return true;
}

// Executor::codes2_'s k_curve (header byte 8's bits 0-3; bit 4: CODES2_CHANNELS, table.h).
const uint8_t CODES2_K_CURVE = 15;

#if defined(__AVR__)
// a -= b (mod 2^64): one subtract-with-carry chain (hal/avr/arch.h).
UK_ALWAYS_INLINE void sub64(U64& a, const U64& b) { arch::sub64(a.lo, a.hi, b.lo, b.hi); }

// v >>= 1, arithmetic (the sign bit kept): one shift-and-rotate chain (hal/avr/arch.h).
UK_ALWAYS_INLINE void halve(U64& v) { arch::halve64(v.lo, v.hi); }
#else
// a -= b (mod 2^64).
UK_ALWAYS_INLINE void sub64(U64& a, const U64& b) {
    a.hi = a.hi - b.hi - (a.lo < b.lo ? 1u : 0u);
    a.lo = a.lo - b.lo;
}

// v >>= 1, arithmetic (the sign bit kept).
UK_ALWAYS_INLINE void halve(U64& v) {
    v.lo = (v.lo >> 1) | (v.hi << 31);
    v.hi = (v.hi >> 1) | (v.hi & 0x80000000u);
}
#endif

// (a, b) <- (a + b, a - b), each mod 2^64: channels (A, B) to wheels (L, R); with `halved` then
// both shifted right by 1 (arithmetic): wheels to channels.
UK_ALWAYS_INLINE void butterfly(U64& a, U64& b, bool halved) {
    const U64 y = b;
    U64 sum = a, diff = a;
    add64(sum, y);
    sub64(diff, y);
    if (halved) {
        halve(sum);
        halve(diff);
    }
    a = sum;
    b = diff;
}

// A zigzag-coded payload as a 64-bit value times 2^shift (D = a * 2^slope_shift, J likewise).
U64 payload(uint32_t u, uint8_t shift) {
    const uint32_t v = (u >> 1) ^ (0u - (u & 1u));
    U64 x;
    x.lo = v;
    x.hi = (v >> 31) ? 0xFFFFFFFFu : 0u;
    return shl64(x, shift);
}

}  // namespace

// See executor.h.
void Executor::start(const ByteSource& table, const TableHeader& header) {
    src_ = table;
    limit_ = table.size;
    ticks_left_ = header.total_ticks;
    change_at_ = header.total_ticks;  // both wheels enter their first segment before the first tick
    slope_shift_ = header.slope_shift;
    curve_shift_ = header.curve_shift;
    codes_ = static_cast<uint8_t>((header.k_ticks & 15u) | (header.k_slope << 4));
    codes2_ = static_cast<uint8_t>((header.k_curve & CODES2_K_CURVE) |
                                   (header.channels ? CODES2_CHANNELS : 0u));
    pos_ = header.header_bytes;
    bit_ = 0;
    waiting_ = false;
    for (uint8_t w = 0; w < 2; ++w) {
        WheelExecutor& e = wheel_[w];
        const U64 zero = {0, 0};
        e.p = e.r = e.d = e.j = zero;
        e.ends_at = header.total_ticks;
        e.next_ready = false;
    }
}

// See executor.h.
void Executor::clear() {
    ticks_left_ = change_at_ = 0;
    pos_ = limit_ = 0;
    bit_ = 0;
    waiting_ = false;
    for (uint8_t w = 0; w < 2; ++w) {
        WheelExecutor& e = wheel_[w];
        const U64 zero = {0, 0};
        e.p = e.r = e.d = e.j = zero;
        e.ends_at = 0;
        e.next_ready = false;
    }
}

// Decode the stream's next segment into the next_* slot of the stream (wheel or channel) it
// belongs to (the first, left or A, when E_L <= E_R). False, with the read position unchanged,
// when every segment has been read, that stream's slot is still full, or the segment's bits are not
// all readable yet (not retried then until set_limit() moves the limit: a stored table is all
// readable).
bool Executor::decode_next() {
    const uint32_t end_l = known_end(0), end_r = known_end(1);
    if ((end_l | end_r) == 0) return false;
    WheelExecutor& w = wheel_[end_l >= end_r ? 0 : 1];
    if (w.next_ready || waiting_) return false;
    waiting_ = true;  // until the segment is complete
    const uint16_t stream_end = src_.size > 4u ? static_cast<uint16_t>(src_.size - 4u) : 0;
    BitReader r;
    r.src = &src_;
    r.end = limit_ < stream_end ? limit_ : stream_end;
    r.next = pos_;
    r.left = 0;
    if (bit_ != 0) {  // resume inside the byte at pos_
        if (pos_ >= r.end) return false;
        r.cur = static_cast<uint8_t>(src_.at(pos_) >> bit_);
        r.left = static_cast<uint8_t>(8u - bit_);
        r.next = static_cast<uint16_t>(pos_ + 1u);
    }
    // The kind: two bits, the first one its high bit.
    uint8_t kind = 0;
    for (uint8_t i = 0; i < 2; ++i) {
        if (r.left == 0) {
            if (r.next >= r.end) return false;
            r.cur = src_.at(r.next++);
            r.left = 8;
        }
        kind = static_cast<uint8_t>((kind << 1) | (r.cur & 1u));
        r.cur = static_cast<uint8_t>(r.cur >> 1);
        --r.left;
    }
    const bool slope = kind == SEG_SLOPE || kind == SEG_SLOPE_CURVE;
    const bool curve = kind == SEG_CURVE || kind == SEG_SLOPE_CURVE;
    uint32_t n1, a = 0, b = 0;
    if (!read_code(r, codes_ & 15u, &n1)) return false;
    if (slope && !read_code(r, static_cast<uint8_t>(codes_ >> 4), &a)) return false;
    if (curve && !read_code(r, codes2_ & CODES2_K_CURVE, &b)) return false;
    waiting_ = false;
    pos_ = r.left ? static_cast<uint16_t>(r.next - 1u) : r.next;
    bit_ = r.left ? static_cast<uint8_t>(8u - r.left) : 0;
    w.next_kind = kind;
    const U64 zero = {0, 0};
    w.next_d = a ? payload(a, slope_shift_) : zero;  // zero unless the segment has a slope
    w.next_j = b ? payload(b, curve_shift_) : zero;  // zero unless it has a curve
    // A validated table never runs a segment past the end; the guard keeps ends_at from wrapping.
    w.next_ends_at = n1 < w.ends_at ? w.ends_at - n1 - 1u : 0;
    w.next_ready = true;
    return true;
}

// See executor.h.
void Executor::prefetch() {
    // Each pass fills one slot; only entering a segment (at most once per wheel here) empties
    // one, so this ends after a few passes.
    for (;;) {
        if (ticks_left_ != 0 && ticks_left_ == change_at_) catch_up();
        if (!decode_next()) return;
    }
}

// Enter each stream's next segment whose current one has run out (SLOPE sets D, CURVE sets J,
// KEEP clears J: trajectory.md) and note when the next change is due. False, with nothing
// changed, when such a stream's next segment is not decoded yet. In channel mode the streams are
// channels A and B while the wheels hold L = A + B and R = A - B: their D and J are turned into
// the channels' ((L + R) >> 1, (L - R) >> 1: exact while |D|, |J| < 2^62, trajectory.md section 5)
// for the entries, then back (P and R, integrated on the wheels directly, are left alone).
bool Executor::catch_up() {
    for (uint8_t i = 0; i < 2; ++i) {
        if (wheel_[i].ends_at == ticks_left_ && !wheel_[i].next_ready) return false;
    }
    const bool channels = (codes2_ & CODES2_CHANNELS) != 0;
    if (channels) mix(true);
    for (uint8_t i = 0; i < 2; ++i) {
        WheelExecutor& w = wheel_[i];
        if (w.ends_at != ticks_left_) continue;
        if (w.next_kind == SEG_SLOPE || w.next_kind == SEG_SLOPE_CURVE) w.d = w.next_d;
        w.j = w.next_j;
        w.ends_at = w.next_ends_at;
        w.next_ready = false;
    }
    if (channels) mix(false);
    const uint32_t a = wheel_[0].ends_at, b = wheel_[1].ends_at;
    change_at_ = a > b ? a : b;  // ticks_left_ counts down: the larger one comes first
    return true;
}

// See executor.h: (L, R) -> (A, B) = ((L + R) >> 1, (L - R) >> 1) with `halved`, else
// (A, B) -> (L, R) = (A + B, A - B), for D and for J (wheel_[0] holds L or A, wheel_[1] R or B).
void Executor::mix(bool halved) {
    for (uint8_t f = 0; f < 2; ++f) {
        butterfly(f ? wheel_[0].j : wheel_[0].d, f ? wheel_[1].j : wheel_[1].d, halved);
    }
}

// See executor.h.
Executor::Tick Executor::begin_tick() {
    if (ticks_left_ == 0) return TICK_ENDED;
    // prefetch() did not run since a segment ran out: enter the decoded next ones (no decoding).
    if (ticks_left_ == change_at_ && !catch_up()) return TICK_STARVED;
    --ticks_left_;
    return TICK_RUN;
}

// See executor.h.
bool Executor::advance() {
    if (begin_tick() != TICK_RUN) return false;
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
