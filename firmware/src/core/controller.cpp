// Velocity controller arithmetic (see firmware/README.md for the normative description).
#include "controller.h"

#include "fixed.h"

namespace uk {

// See controller.h.
void WheelController::reset() {
    integral_q8_ = 0;
    sat_dir_ = 0;
}

// See controller.h.
ControllerOutput WheelController::step(const ControllerGains& g, const ControllerInput& in) {
    const int32_t ref = clamp_sym(in.ref_rate_q16, Q16_OPERAND_LIMIT);
    // Errors in the short formats the products use (wrapping 32-bit differences, floor, saturate).
    const int16_t e_rate8 = q8_sat(static_cast<int32_t>(static_cast<uint32_t>(ref) -
                                                        static_cast<uint32_t>(in.meas_rate_q16)));
    const int16_t e_pos4 =
        q4_sat(static_cast<int32_t>(in.ref_pos_q16 - (static_cast<uint32_t>(in.meas_counts) << 16)));

    // Conditional integration: hold the integrator while the previous output was saturated in
    // the direction this error would push it.
    const bool hold = (sat_dir_ > 0 && e_rate8 > 0) || (sat_dir_ < 0 && e_rate8 < 0);
    if (!hold) integral_q8_ = clamp_sym(integral_q8_ + e_rate8, INTEGRAL_LIMIT_Q8);

    int32_t u = mul_q16_q16(g.ff_q16, ref);
    if (ref > 0) u += g.deadband_pwm;
    if (ref < 0) u -= g.deadband_pwm;
    u += mul_q16_q8(g.kp_q16, e_rate8);
    u += mul_q16_q4(g.ki_q16, static_cast<int16_t>(integral_q8_ >> 4));
    u += mul_q16_q4(g.kx_q16, e_pos4);

    ControllerOutput out;
    const int32_t limit = g.pwm_limit;
    sat_dir_ = static_cast<int8_t>(u > limit ? 1 : (u < -limit ? -1 : 0));
    out.saturated = sat_dir_ != 0;
    out.pwm = static_cast<int16_t>(clamp_sym(u, limit));
    return out;
}

}  // namespace uk
