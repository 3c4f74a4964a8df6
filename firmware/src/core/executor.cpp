// Table executor: segment decoding at boundaries, three wrapping 64-bit additions per wheel a tick.
#include "executor.h"

#include <stddef.h>

#include "fixed.h"

namespace uk {

// See executor.h.
void Executor::start(const ByteSource& table, const TableHeader& header) {
    src_ = table;
    total_ticks_ = header.total_ticks;
    tick_ = 0;
    slope_shift_ = header.slope_shift;
    curve_shift_ = header.curve_shift;
    for (uint8_t w = 0; w < 2; ++w) {
        WheelExecutor& e = wheel_[w];
        const U64 zero = {0, 0};
        e.p = e.r = e.d = e.j = zero;
        e.remaining = 0;
        e.next_ready = false;
        e.pos = header.stream_offset(w);
        e.end = static_cast<uint16_t>(e.pos + header.stream_bytes[w]);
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
    w.remaining = w.next_n;
    w.next_ready = false;
}

namespace {

// D += J, R += D, P += R (each mod 2^64), each sum kept in registers for the next.
#if defined(__AVR__)
// One asm block through one pointer register: 32 loads, 24 stores, 24 adds (~136 cycles), where
// avr-gcc would address each byte absolutely (four bytes of code each) and reload the sums.
UK_ALWAYS_INLINE void integrate(WheelExecutor& w) {
    static_assert(offsetof(WheelExecutor, p) == 0 && offsetof(WheelExecutor, r) == 8 &&
                  offsetof(WheelExecutor, d) == 16 && offsetof(WheelExecutor, j) == 24,
                  "integrate() addresses p, r, d, j at these offsets");
    U64 a, b;
    asm volatile(
        "ldd %A[a], %a[w]+24\n\t" "ldd %B[a], %a[w]+25\n\t" "ldd %C[a], %a[w]+26\n\t" "ldd %D[a], %a[w]+27\n\t"
        "ldd %A[ah], %a[w]+28\n\t" "ldd %B[ah], %a[w]+29\n\t" "ldd %C[ah], %a[w]+30\n\t" "ldd %D[ah], %a[w]+31\n\t"
        "ldd %A[b], %a[w]+16\n\t" "ldd %B[b], %a[w]+17\n\t" "ldd %C[b], %a[w]+18\n\t" "ldd %D[b], %a[w]+19\n\t"
        "ldd %A[bh], %a[w]+20\n\t" "ldd %B[bh], %a[w]+21\n\t" "ldd %C[bh], %a[w]+22\n\t" "ldd %D[bh], %a[w]+23\n\t"
        // b = d + j
        "add %A[b], %A[a]\n\t" "adc %B[b], %B[a]\n\t" "adc %C[b], %C[a]\n\t" "adc %D[b], %D[a]\n\t"
        "adc %A[bh], %A[ah]\n\t" "adc %B[bh], %B[ah]\n\t" "adc %C[bh], %C[ah]\n\t" "adc %D[bh], %D[ah]\n\t"
        "std %a[w]+16, %A[b]\n\t" "std %a[w]+17, %B[b]\n\t" "std %a[w]+18, %C[b]\n\t" "std %a[w]+19, %D[b]\n\t"
        "std %a[w]+20, %A[bh]\n\t" "std %a[w]+21, %B[bh]\n\t" "std %a[w]+22, %C[bh]\n\t" "std %a[w]+23, %D[bh]\n\t"
        // a = r + b
        "ldd %A[a], %a[w]+8\n\t" "ldd %B[a], %a[w]+9\n\t" "ldd %C[a], %a[w]+10\n\t" "ldd %D[a], %a[w]+11\n\t"
        "ldd %A[ah], %a[w]+12\n\t" "ldd %B[ah], %a[w]+13\n\t" "ldd %C[ah], %a[w]+14\n\t" "ldd %D[ah], %a[w]+15\n\t"
        "add %A[a], %A[b]\n\t" "adc %B[a], %B[b]\n\t" "adc %C[a], %C[b]\n\t" "adc %D[a], %D[b]\n\t"
        "adc %A[ah], %A[bh]\n\t" "adc %B[ah], %B[bh]\n\t" "adc %C[ah], %C[bh]\n\t" "adc %D[ah], %D[bh]\n\t"
        "std %a[w]+8, %A[a]\n\t" "std %a[w]+9, %B[a]\n\t" "std %a[w]+10, %C[a]\n\t" "std %a[w]+11, %D[a]\n\t"
        "std %a[w]+12, %A[ah]\n\t" "std %a[w]+13, %B[ah]\n\t" "std %a[w]+14, %C[ah]\n\t" "std %a[w]+15, %D[ah]\n\t"
        // p += a
        "ldd %A[b], %a[w]+0\n\t" "ldd %B[b], %a[w]+1\n\t" "ldd %C[b], %a[w]+2\n\t" "ldd %D[b], %a[w]+3\n\t"
        "ldd %A[bh], %a[w]+4\n\t" "ldd %B[bh], %a[w]+5\n\t" "ldd %C[bh], %a[w]+6\n\t" "ldd %D[bh], %a[w]+7\n\t"
        "add %A[b], %A[a]\n\t" "adc %B[b], %B[a]\n\t" "adc %C[b], %C[a]\n\t" "adc %D[b], %D[a]\n\t"
        "adc %A[bh], %A[ah]\n\t" "adc %B[bh], %B[ah]\n\t" "adc %C[bh], %C[ah]\n\t" "adc %D[bh], %D[ah]\n\t"
        "std %a[w]+0, %A[b]\n\t" "std %a[w]+1, %B[b]\n\t" "std %a[w]+2, %C[b]\n\t" "std %a[w]+3, %D[b]\n\t"
        "std %a[w]+4, %A[bh]\n\t" "std %a[w]+5, %B[bh]\n\t" "std %a[w]+6, %C[bh]\n\t" "std %a[w]+7, %D[bh]"
        : [a] "=&r"(a.lo), [ah] "=&r"(a.hi), [b] "=&r"(b.lo), [bh] "=&r"(b.hi)
        : [w] "b"(&w)
        : "memory");
}
#else
inline void integrate(WheelExecutor& w) {
    add64(w.d, w.j);
    add64(w.r, w.d);
    add64(w.p, w.r);
}
#endif

}  // namespace

// Rules 1 to 5 of one tick for one wheel.
UK_ALWAYS_INLINE void Executor::advance(WheelExecutor& w) {
    if (w.remaining == 0) enter_segment(w);
    integrate(w);
    --w.remaining;
}

// See executor.h.
bool Executor::advance() {
    if (tick_ >= total_ticks_) return false;
    advance(wheel_[0]);
    advance(wheel_[1]);
    ++tick_;
    return true;
}

// See executor.h.
void Executor::step(Setpoint out[2]) {
    const bool running = advance();
    for (uint8_t i = 0; i < 2; ++i) {
        out[i].rate_q16 = running ? rate_q16(i) : 0;
        out[i].position_q16 = position_q16(i);
    }
}

// See executor.h.
uint32_t Executor::coast(uint8_t wheel, int32_t rate_q16) {
    U64& p = wheel_[wheel & 1u].p;
    add64(p, from_q16(rate_q16));
    return mid32(p);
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
