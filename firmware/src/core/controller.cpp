// Velocity controller arithmetic (see firmware/README.md for the normative description).
#include "controller.h"

#include "fixed.h"

namespace uk {

// See controller.h.
void WheelController::reset() {
    integral_q16_ = 0;
    sat_dir_ = 0;
}

// See controller.h.
ControllerOutput WheelController::step(const ControllerGains& g, const ControllerInput& in) {
    const int32_t ref = clamp_sym(in.ref_rate_q16, Q16_OPERAND_LIMIT);
    const int32_t e_rate = ref - clamp_sym(in.meas_rate_q16, Q16_OPERAND_LIMIT);
    const uint32_t meas_pos_q16 = static_cast<uint32_t>(in.meas_counts) << 16;
    const int32_t e_pos = static_cast<int32_t>(in.ref_pos_q16 - meas_pos_q16);

    // Conditional integration: hold the integrator while the previous output was saturated in
    // the direction this error would push it; keep it within what its Q4 view can express.
    const bool hold = (sat_dir_ > 0 && e_rate > 0) || (sat_dir_ < 0 && e_rate < 0);
    if (!hold) integral_q16_ = clamp_sym(integral_q16_ + clamp_sym(e_rate, INTEGRAL_LIMIT_Q16),
                                         INTEGRAL_LIMIT_Q16);

    int32_t u = mul_q16_q16(g.ff_q16, ref);
    if (ref > 0) u += g.deadband_pwm;
    if (ref < 0) u -= g.deadband_pwm;
    u += mul_q16_q8(g.kp_q16, q8_sat(e_rate));
    u += mul_q16_q4(g.ki_q16, q4_sat(integral_q16_));
    u += mul_q16_q4(g.kx_q16, q4_sat(e_pos));

    ControllerOutput out;
    const int32_t limit = g.pwm_limit;
    sat_dir_ = static_cast<int8_t>(u > limit ? 1 : (u < -limit ? -1 : 0));
    out.saturated = sat_dir_ != 0;
    out.pwm = static_cast<int16_t>(clamp_sym(u, limit));
    return out;
}

}  // namespace uk
