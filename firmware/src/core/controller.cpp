// Velocity controller arithmetic (see firmware/README.md for the normative description).
#include "controller.h"

#include <stddef.h>

#include "fixed.h"
#if defined(__AVR__)
#include "controller_avr.h"
#endif

namespace uk {

// See controller.h.
void WheelController::reset() {
    integral_q8_ = 0;
    sat_dir_ = 0;
}

// See controller.h.
ControllerOutput WheelController::step_portable(const ControllerGains& g, const ControllerInput& in) {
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

#if defined(__AVR__)
// See controller.h. The arithmetic of step_portable() in one assembly block (controller_avr.h):
// about half the cycles of the compiled C++ (tests/avr/controller_check.cpp compares the two).
ControllerOutput WheelController::step(const ControllerGains& g, const ControllerInput& in) {
    static_assert(offsetof(WheelController, integral_q8_) == 0 && offsetof(WheelController, sat_dir_) == 4,
                  "controller_avr.h addresses the state at these offsets");
    static_assert(offsetof(ControllerGains, kp_q16) == 0 && offsetof(ControllerGains, ki_q16) == 4 &&
                      offsetof(ControllerGains, kx_q16) == 8 && offsetof(ControllerGains, ff_q16) == 12 &&
                      offsetof(ControllerGains, deadband_pwm) == 16 && offsetof(ControllerGains, pwm_limit) == 18,
                  "controller_avr.h addresses the gains at these offsets");
    static_assert(offsetof(ControllerInput, ref_rate_q16) == 0 && offsetof(ControllerInput, ref_pos_q16) == 4 &&
                      offsetof(ControllerInput, meas_counts) == 8 && offsetof(ControllerInput, meas_rate_q16) == 12,
                  "controller_avr.h addresses the inputs at these offsets");
    register const ControllerInput* in_ptr asm("r30") = &in;
    register WheelController* self_ptr asm("r26") = this;
    register const ControllerGains* gains_ptr asm("r22") = &g;
    register int16_t pwm asm("r24");
    asm volatile(UK_CONTROLLER_STEP_ASM
                 : "=r"(pwm), "+r"(in_ptr), "+r"(self_ptr), "+r"(gains_ptr)
                 :
                 : "r2", "r3", "r4", "r5", "r6", "r7", "r8", "r9", "r10", "r11", "r12", "r13", "r14",
                   "r15", "r16", "r17", "r18", "r19", "r20", "r21", "memory");
    ControllerOutput out;
    out.pwm = pwm;
    out.saturated = sat_dir_ != 0;
    return out;
}
#else
// See controller.h.
ControllerOutput WheelController::step(const ControllerGains& g, const ControllerInput& in) {
    return step_portable(g, in);
}
#endif

}  // namespace uk
