// Velocity controller arithmetic (see firmware/README.md for the normative description).
#include "controller.h"

#include "fixed.h"

namespace uk {

// See controller.h.
ControllerGains controller_gains(int32_t kp_q16, int32_t ki_q16, int32_t kx_q16, int32_t ff_q16,
                                 int16_t deadband_pwm, int16_t pwm_limit) {
    ControllerGains g;
    g.kp_q8 = kp_q16 >> 8;
    g.ki_q12 = ki_q16 >> 4;
    g.kx_q12 = kx_q16 >> 4;
    g.ff_q8 = ff_q16 >> 8;
    g.deadband_pwm = deadband_pwm;
    g.pwm_limit = pwm_limit;
    return g;
}

// See controller.h.
void WheelController::reset() {
    integral_q8 = 0;
    sat_dir = 0;
}

// See controller.h.
ControllerOutput WheelController::step(const ControllerGains& g, const ControllerInput& in) {
    const int32_t ref = clamp_sym(in.ref_rate_q16, Q16_OPERAND_LIMIT);
    // Errors: the rate error as saturated Q8, the position error as Q4 saturated to 20 bits (its
    // Q8 difference wraps only at 2^23 counts).
    const int16_t e_rate8 = q8_sat(
        static_cast<int32_t>(static_cast<uint32_t>(ref) - static_cast<uint32_t>(in.meas_rate_q16)));
    int32_t e_pos4 =
        static_cast<int32_t>(in.ref_pos_q8 - (static_cast<uint32_t>(in.meas_counts) << 8)) >> 4;
    if (e_pos4 > POSITION_ERROR_MAX_Q4) e_pos4 = POSITION_ERROR_MAX_Q4;
    if (e_pos4 < -POSITION_ERROR_MAX_Q4 - 1) e_pos4 = -POSITION_ERROR_MAX_Q4 - 1;

    // Conditional integration: hold the integrator while the previous output was saturated in
    // the direction this error would push it.
    const bool hold = (sat_dir > 0 && e_rate8 > 0) || (sat_dir < 0 && e_rate8 < 0);
    if (!hold) integral_q8 = clamp_sym(integral_q8 + e_rate8, INTEGRAL_LIMIT_Q8);

    // Every term in Q16 PWM, summed exactly, floored once.
    const int64_t sum = static_cast<int64_t>(g.ff_q8) * (ref >> 8) +
                        static_cast<int64_t>(g.kp_q8) * e_rate8 +
                        static_cast<int64_t>(g.ki_q12) * (integral_q8 >> 4) +
                        static_cast<int64_t>(g.kx_q12) * e_pos4;
    int32_t u = static_cast<int32_t>(sum >> 16);  // arithmetic shift (floor), as gcc and Python do
    if (ref > 0) u += g.deadband_pwm;
    if (ref < 0) u -= g.deadband_pwm;

    ControllerOutput out;
    const int32_t limit = g.pwm_limit;
    sat_dir = static_cast<int8_t>(u > limit ? 1 : (u < -limit ? -1 : 0));
    out.saturated = sat_dir != 0;
    out.pwm = static_cast<int16_t>(clamp_sym(u, limit));
    out.e_pos4 = e_pos4;
    return out;
}

}  // namespace uk
