// AVR check of the assembly controller step against the portable C++ one, on simavr:
// `simavr -m atmega328p -f 16000000 build/avr_check/controller_check.elf` prints "CTL OK" or
// "CTL FAIL step N" on the UART. Two controllers run side by side through random sequences of
// gains and inputs (extremes and saturation included); outputs and state must agree every step.
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdio.h>

#include "avr_check.h"
#include "core/controller.h"
#include "core/fixed.h"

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

// A value near one of the controller's thresholds, or a random one.
int32_t near_edge(int32_t edge) {
    const int32_t jitter = static_cast<int32_t>(next() & 15u) - 8;
    return (next() & 3u) == 0 ? any32() : edge + jitter;
}

// Random gains within the parameter ranges (0 .. 2^26 for gains, 0 .. 1024 for PWM values).
uk::ControllerGains random_gains() {
    uk::ControllerGains g;
    int32_t* q16[4] = {&g.kp_q16, &g.ki_q16, &g.kx_q16, &g.ff_q16};
    for (int32_t* p : q16) {
        const uint8_t kind = static_cast<uint8_t>(next() & 7u);
        *p = kind == 0 ? 0 : (kind == 1 ? 0x4000000 : static_cast<int32_t>((next() >> (next() & 31u)) & 0x3FFFFFFu));
    }
    g.deadband_pwm = static_cast<int16_t>(next() % 1025u);
    g.pwm_limit = static_cast<int16_t>((next() & 3u) == 0 ? 1024 : next() % 1025u);
    return g;
}

// Random inputs around the saturation edges of each error format. In a quarter of the sequences
// the rate error first runs the integrator into its bound (k < 20), then walks it by a few Q8
// steps either way, so the clamp's exact edges are crossed (those sequences run with zero gains:
// an output that saturates would hold the integrator).
uk::ControllerInput random_input(bool walk, bool up, uint8_t k) {
    static const int32_t rate_edges[] = {0, 0x3FFFFFFF, -0x3FFFFFFF, -0x40000000, 0x40000000, 0x7FFFFF, -0x800000};
    static const int32_t pos_edges[] = {0, 0x7FFFFFF, -0x8000000, 0x8000000, 0x7FFFFFFF, 1L << 16};
    uk::ControllerInput in;
    in.ref_rate_q16 = near_edge(rate_edges[next() % 7u]);
    in.meas_rate_q16 = near_edge(rate_edges[next() % 7u]);
    in.ref_pos_q16 = static_cast<uint32_t>(near_edge(pos_edges[next() % 6u]));
    in.meas_counts = (next() & 1u) ? any32() : static_cast<int32_t>(next() % 64u) - 32;
    if (walk) {
        in.ref_rate_q16 = static_cast<int32_t>(next() % 0x200000u) - 0x100000;
        const int32_t e8 = k < 20 ? (up ? 32767 : -32768) : static_cast<int32_t>(next() % 33u) - 16;
        in.meas_rate_q16 = in.ref_rate_q16 - e8 * 256 - static_cast<int32_t>(next() & 255u);
    }
    return in;
}

}  // namespace

// 1,000 sequences of 100 steps with one set of gains each: assembly and C++ must agree.
int main() {
    avr_check::stdout_to_uart();
    uint32_t step = 0;
    uint8_t bad = 0;
    for (uint16_t seq = 0; seq < 1000 && !bad; ++seq) {
        const bool walk = (seq & 3u) == 0;
        uk::ControllerGains g = random_gains();
        if (walk) g.deadband_pwm = 0, g.ff_q16 = g.kp_q16 = g.ki_q16 = g.kx_q16 = 0;  // never saturates
        uk::WheelController fast, slow;
        fast.reset();
        slow.reset();
        for (uint8_t k = 0; k < 100 && !bad; ++k, ++step) {
            const uk::ControllerInput in = random_input(walk, (seq & 4u) != 0, k);
            const uk::ControllerOutput a = fast.step(g, in);
            const uk::ControllerOutput b = slow.step_portable(g, in);
            if (a.pwm != b.pwm || a.saturated != b.saturated || fast.integral_q16() != slow.integral_q16()) bad = 1;
        }
    }
    if (bad) {
        printf("CTL FAIL step %lu\r\n", static_cast<unsigned long>(step - 1));
    } else {
        printf("CTL OK %lu steps\r\n", static_cast<unsigned long>(step));
    }
    GPIOR0 = bad;
    cli();
    sleep_mode();
    return 0;
}
