// AVR check of the assembly control tick (src/core/wheel_avr.S) against the portable C++ one, on
// simavr: `simavr -m atmega328p -f 16000000 build/avr_check/wheel_check.elf` prints "WHEEL OK" or
// "WHEEL FAIL step N" on the UART. Two copies of both wheels' state run side by side through
// random sequences of gains, setpoints, executor states and encoder counts (extremes, clamps and
// saturation included); every byte of the state must agree after every tick.
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdio.h>
#include <string.h>

#include "avr_check.h"
#include "core/wheel.h"

namespace {

uint32_t state = 0x2545F491u;

// xorshift32 pseudo-random numbers.
uint32_t next() {
    state ^= state << 13;
    state ^= state >> 17;
    state ^= state << 5;
    return state;
}

// A 32-bit value of random magnitude: all bit lengths are equally likely, either sign.
int32_t any32() {
    const uint32_t v = next() >> (next() & 31u);
    return (next() & 1u) ? -static_cast<int32_t>(v >> 1) : static_cast<int32_t>(v);
}

// A value near one of the thresholds, or a random one.
int32_t near_edge(int32_t edge) {
    const int32_t jitter = static_cast<int32_t>(next() & 15u) - 8;
    return (next() & 3u) == 0 ? any32() : edge + jitter;
}

// A Q16.16 gain within the parameter range (0 .. 2^26), its ends included.
int32_t any_gain() {
    const uint8_t kind = static_cast<uint8_t>(next() & 7u);
    return kind == 0 ? 0
                     : (kind == 1 ? 0x4000000
                                  : static_cast<int32_t>((next() >> (next() & 31u)) & 0x3FFFFFFu));
}

// One wheel at RUN: random gains and polarity; `calm` sequences have zero gains (the output never
// saturates, so the rate error can walk the integrator across its clamp).
void start(uk::WheelRun& s, bool calm) {
    memset(&s, 0, sizeof s);
    s.gains = uk::controller_gains(
        any_gain(), any_gain(), any_gain(), any_gain(), static_cast<int16_t>(next() % 1025u),
        static_cast<int16_t>((next() & 3u) == 0 ? 1024 : next() % 1025u));
    if (calm) s.gains = uk::controller_gains(0, 0, 0, 0, 0, 1024);
    s.invert = static_cast<uint8_t>(next() & 3u);
    const uint32_t kind = next() & 3u;  // off, the largest limit, or any in range
    s.follow_limit_q4 = kind == 0 ? 0 : (kind == 1 ? 16384L * 16 : (next() % 16385u) * 16);
    s.counts_prev = any32();
    s.in.meas_counts = (next() & 1u) ? any32() : static_cast<int32_t>(next() % 64u) - 32;
}

// A random 64-bit executor value: small, any, or near a wrap.
uk::U64 any64() {
    uk::U64 v = {static_cast<uint32_t>(any32()), static_cast<uint32_t>(any32())};
    if ((next() & 3u) == 0) v.hi = (next() & 1u) ? 0 : 0xFFFFFFFFu;
    return v;
}

// This tick's encoder count: a step from the last one, or anything; in a `walk` the rate error is
// first driven to its ends (k < 20) then stepped by a few Q8 units either way.
int32_t next_count(const uk::WheelRun& s, bool walk, bool up, uint8_t k) {
    if (walk) {
        const int32_t ref = s.in.ref_rate_q16 >> 16;
        const int32_t delta =
            k < 20 ? (up ? ref - 200 : ref + 200) : ref + static_cast<int32_t>(next() % 3u) - 1;
        return s.counts_prev + ((s.invert & 1u) ? -delta : delta);
    }
    return (next() & 3u) == 0 ? any32() : s.counts_prev + static_cast<int32_t>(next() % 41u) - 20;
}

uk::WheelRun fast[2], slow[2];
uk::WheelExecutor fast_ex[2], slow_ex[2];

}  // namespace

// 1,000 sequences of 50 ticks: assembly and C++ must leave identical state.
int main() {
    avr_check::stdout_to_uart();
    static const int32_t rate_edges[] = {0,          0x3FFFFFFF, -0x3FFFFFFF, -0x40000000,
                                         0x40000000, 0x7FFFFF,   -0x800000};
    uint32_t step = 0;
    uint8_t bad = 0;
    for (uint16_t seq = 0; seq < 1000 && !bad; ++seq) {
        const bool walk = (seq & 3u) == 0;
        const bool use_ex = (seq & 1u) != 0 || walk;
        for (uint8_t w = 0; w < 2; ++w) {
            start(slow[w], walk);
            uk::WheelExecutor& e = slow_ex[w];
            memset(&e, 0, sizeof e);
            e.p = any64();
            e.r = any64();
            e.d = (next() & 1u) ? any64() : uk::U64{0, 0};
            e.j = (next() & 1u) ? any64() : uk::U64{0, 0};
            if (walk)
                e.r = uk::U64{static_cast<uint32_t>(next() % 0x200000u - 0x100000) << 16, 0},
                e.d = e.j = uk::U64{0, 0};
        }
        memcpy(fast, slow, sizeof fast);
        memcpy(fast_ex, slow_ex, sizeof fast_ex);
        for (uint8_t k = 0; k < 50 && !bad; ++k, ++step) {
            int32_t counts[2];
            for (uint8_t w = 0; w < 2; ++w) {
                if (!use_ex)
                    slow[w].in.ref_rate_q16 = fast[w].in.ref_rate_q16 =
                        near_edge(rate_edges[next() % 7u]);
                if (!use_ex)
                    slow[w].in.ref_pos_q8 = fast[w].in.ref_pos_q8 = static_cast<uint32_t>(any32());
                counts[w] = next_count(slow[w], walk, (seq & 4u) != 0, k);
            }
            uk::tick_wheels(fast, use_ex ? fast_ex : nullptr, counts);
            uk::tick_wheels_portable(slow, use_ex ? slow_ex : nullptr, counts);
            if (memcmp(fast, slow, sizeof fast) != 0 ||
                memcmp(fast_ex, slow_ex, sizeof fast_ex) != 0)
                bad = 1;
        }
    }
    if (bad) {
        printf("WHEEL FAIL step %lu\r\n", static_cast<unsigned long>(step - 1));
    } else {
        printf("WHEEL OK %lu steps\r\n", static_cast<unsigned long>(step));
    }
    GPIOR0 = bad;
    cli();
    sleep_mode();
    return 0;
}
