// Controller tests: the fixed-point multiply against exact 64-bit arithmetic, and closed-loop step
// responses on a first-order DC motor model (overshoot, settling, saturation without windup).
#include <stdlib.h>

#include "check.h"
#include "core/controller.h"
#include "core/fixed.h"

using namespace uk;

namespace {

// A first-order motor: wheel rate (counts/tick) approaches gain * (|pwm| - dead band) with time
// constant tau ticks; sub-count travel accumulates so encoder counts are quantised as on hardware.
struct Motor {
    double rate = 0;      // counts per tick
    double position = 0;  // counts (continuous)
    double gain;          // counts/tick per PWM unit above the dead band
    double deadband;      // PWM units
    double tau_ticks;
    // Advance one tick under a PWM command; returns the integer encoder count.
    long step(int pwm) {
        const double mag = abs(pwm) > deadband ? abs(pwm) - deadband : 0;
        const double target = (pwm >= 0 ? 1 : -1) * gain * mag;
        rate += (target - rate) / tau_ticks;
        position += rate;
        return static_cast<long>(position >= 0 ? position : position - 1);
    }
};

// Gains for the test motor (static gain K = 1/30 count/tick per PWM, tau = 8 ticks). With exact
// feed-forward the position error x obeys tau x'' + (1 + K kp) x' + K (ki + kx) x = 0; a rate
// overshoot is what pays back the travel lost while the motor lags, and its size is about the
// ratio of the two real poles. kp = 30, ki + kx = 0.75 put them 18x apart (about 5.6 %).
// ff = 30 matches the motor's gain of 1/30 below.
ControllerGains default_gains() {
    return controller_gains(30 << 16, 1 << 14, 1 << 15, 30 << 16, 80, 1024);
}

// Run a constant-rate reference for `ticks`; report the largest measured rate (smoothed over 5
// ticks) and the mean rate over the last 50 ticks.
struct StepResult {
    double peak_rate;
    double final_rate;
    double final_pos_error;
    int saturated_ticks;
};

StepResult run_step(const ControllerGains& g, Motor m, double ref_rate, int ticks) {
    WheelController c;
    c.reset();
    const int32_t ref_q16 = static_cast<int32_t>(ref_rate * 65536.0);
    uint64_t ref_pos = 0;  // Q16 (the controller takes it as Q8)
    long prev = 0;
    double window[5] = {0, 0, 0, 0, 0};
    StepResult r = {0, 0, 0, 0};
    double tail = 0;
    int pwm = 0;
    for (int k = 0; k < ticks; ++k) {
        const long counts = m.step(pwm);
        const long delta = counts - prev;
        prev = counts;
        ref_pos += static_cast<uint64_t>(static_cast<int64_t>(ref_q16));
        ControllerInput in;
        in.ref_rate_q16 = ref_q16;
        in.ref_pos_q8 = static_cast<uint32_t>(ref_pos >> 8);
        in.meas_counts = static_cast<int32_t>(counts);
        in.meas_rate_q16 = static_cast<int32_t>(delta * 65536);
        const ControllerOutput out = c.step(g, in);
        pwm = out.pwm;
        if (out.saturated) ++r.saturated_ticks;
        window[k % 5] = static_cast<double>(delta);
        const double avg = (window[0] + window[1] + window[2] + window[3] + window[4]) / 5.0;
        if (k >= 5 && avg > r.peak_rate) r.peak_rate = avg;
        if (k >= ticks - 50) tail += static_cast<double>(delta) / 50.0;
        r.final_pos_error = static_cast<double>(ref_pos) / 65536.0 - static_cast<double>(counts);
    }
    r.final_rate = tail;
    return r;
}

}  // namespace

TEST(gains_take_the_widths_of_the_products) {
    const ControllerGains g = controller_gains(67108864, 4194304, 65535, 511, 80, 1024);
    CHECK_EQ(g.kp_q8, 262144);   // kp >> 8
    CHECK_EQ(g.ki_q12, 262144);  // ki >> 4
    CHECK_EQ(g.kx_q12, 4095);
    CHECK_EQ(g.ff_q8, 1);
    CHECK_EQ(q8_sat(-1), -1);
    CHECK_EQ(q8_sat(0x7FFFFFFF), 32767);
    CHECK_EQ(q8_sat(-0x7FFFFFFF), -32768);
}

TEST(one_step_by_hand) {
    // ref 10.5 counts/tick, 10 measured, position 3.25 counts behind, integrator empty:
    // e_rate8 = 128, e_pos4 = 52, I4 = 128 >> 4 = 8; sum = 7680 x 2688 + 7680 x 128 + 1024 x 8
    // + 2048 x 52 = 21,741,568 -> 331 PWM (floor of 331.75), + 80 dead band = 411.
    ControllerGains g = default_gains();
    WheelController c;
    c.reset();
    ControllerInput in = {static_cast<int32_t>(10.5 * 65536), static_cast<uint32_t>(103.25 * 256),
                          100, 10 * 65536};
    ControllerOutput out = c.step(g, in);
    CHECK_EQ(out.pwm, 411);
    CHECK(!out.saturated);
    CHECK_EQ(c.integral_q16(), 128 * 256);
}

TEST(position_error_saturates_and_keeps_its_sign) {
    // A wheel that lags (or leads) its reference by any amount up to 2^23 counts: the position
    // term saturates at 2^19 - 1 (or -2^19) Q4 and the command keeps the sign of the error, where
    // a 32-bit Q16 difference would have wrapped at 32,768 counts (issue 13, item 1).
    ControllerGains g = controller_gains(0, 0, 2 * 65536, 0, 0, 200);
    const int32_t lags[] = {32767, 32768, 40000, 65536, 100000, 1000000, 8388000};
    for (unsigned i = 0; i < sizeof lags / sizeof lags[0]; ++i) {
        for (int sign = -1; sign <= 1; sign += 2) {
            WheelController c;
            c.reset();
            const int32_t meas = 1000;
            const int32_t ref = meas + sign * lags[i];
            ControllerInput in = {0, static_cast<uint32_t>(ref) << 8, meas, 0};
            const ControllerOutput out = c.step(g, in);
            CHECK_EQ(out.pwm, sign * 200);
            CHECK(out.saturated);
        }
    }
}

TEST(step_response_settles_without_overshoot) {
    // Motor: 1/30 count/tick per PWM unit, dead band 80, tau 8 ticks (80 ms at 100 Hz).
    Motor m;
    m.gain = 1.0 / 30.0;
    m.deadband = 80;
    m.tau_ticks = 8;
    const double ref = 10.0;  // counts per tick
    StepResult r = run_step(default_gains(), m, ref, 400);
    CHECK(r.peak_rate <= ref * 1.10);
    CHECK(r.final_rate > ref - 0.05 && r.final_rate < ref + 0.05);
    CHECK(r.final_pos_error > -1.5 && r.final_pos_error < 1.5);
}

TEST(step_response_with_gain_mismatch_tracks) {
    // The motor is 20 % weaker than the feed-forward assumes: feedback must make up the rest.
    Motor m;
    m.gain = 0.8 / 30.0;
    m.deadband = 100;
    m.tau_ticks = 10;
    StepResult r = run_step(default_gains(), m, 8.0, 1500);
    CHECK(r.peak_rate <= 8.0 * 1.10);
    CHECK(r.final_rate > 7.95 && r.final_rate < 8.05);
    // The integral and position terms both integrate the rate error, so a constant shortfall of
    // the feed-forward (here 100 + 8 x 30 / 0.8 - (80 + 8 x 30) = 80 PWM) is held by a constant
    // position error of 80 / (ki + kx) = 80 / 0.75 = 106.7 counts: bounded, not drifting.
    CHECK(r.final_pos_error > 106.7 - 2.0 && r.final_pos_error < 106.7 + 2.0);
}

TEST(saturation_recovers_without_windup) {
    // Reference beyond what the motor can do for 200 ticks, then a reachable one: with
    // conditional integration the integrator stays bounded and the rate settles quickly.
    Motor m;
    m.gain = 1.0 / 30.0;
    m.deadband = 80;
    m.tau_ticks = 8;
    ControllerGains g = default_gains();
    g.kx_q12 = 0;  // the position term is meant to catch up after saturation; test the PI alone
    WheelController c;
    c.reset();
    int pwm = 0;
    long prev = 0;
    int32_t max_integral = 0;
    int recovery_tick = -1;
    for (int k = 0; k < 600; ++k) {
        const double ref = k < 200 ? 60.0 : 10.0;  // 60 counts/tick needs PWM 1880 > 1024
        const long counts = m.step(pwm);
        const long delta = counts - prev;
        prev = counts;
        ControllerInput in;
        in.ref_rate_q16 = static_cast<int32_t>(ref * 65536);
        in.ref_pos_q8 = 0;
        in.meas_counts = 0;
        in.meas_rate_q16 = static_cast<int32_t>(delta * 65536);
        const ControllerOutput out = c.step(g, in);
        pwm = out.pwm;
        if (k < 200) {
            const int32_t i = c.integral_q16() < 0 ? -c.integral_q16() : c.integral_q16();
            if (i > max_integral) max_integral = i;
        }
        if (k >= 200 && recovery_tick < 0 && m.rate < 10.5) recovery_tick = k - 200;
    }
    // Held while saturated: only the first tick (before any saturation was seen) integrates; a
    // plain integrator would have run into its bound (INTEGRAL_LIMIT_Q8, 2048 counts).
    CHECK(max_integral <= 60 * 65536);
    CHECK(max_integral < INTEGRAL_LIMIT_Q8 * 256);
    // Back within 5 % of the new reference in well under a second (100 ticks).
    CHECK(recovery_tick >= 0 && recovery_tick < 30);
    CHECK(m.rate > 9.5 && m.rate < 10.5);
}

TEST(output_is_clamped_and_signed) {
    ControllerGains g = default_gains();
    g.pwm_limit = 500;
    WheelController c;
    c.reset();
    ControllerInput in = {static_cast<int32_t>(-40 * 65536), 0, 0, 0};
    ControllerOutput out = c.step(g, in);
    CHECK_EQ(out.pwm, -500);
    CHECK(out.saturated);
    in.ref_rate_q16 = 0;
    c.reset();
    out = c.step(g, in);
    CHECK_EQ(out.pwm, 0);
    CHECK(!out.saturated);
}
