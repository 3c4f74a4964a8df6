// Per-wheel control tick in portable C++: the reference of the AVR assembly (hal/avr/wheel_avr.S).
#include "wheel.h"

namespace uk {

// See wheel.h.
void control_wheel_portable(WheelRun& s, int32_t counts) {
    const uint32_t raw = static_cast<uint32_t>(counts) - static_cast<uint32_t>(s.counts_prev);
    s.counts_prev = counts;
    const uint32_t delta = (s.invert & 1u) ? 0u - raw : raw;
    s.moved = delta != 0 ? 1 : 0;
    s.in.meas_counts = static_cast<int32_t>(static_cast<uint32_t>(s.in.meas_counts) + delta);
    s.in.meas_rate_q16 = static_cast<int32_t>(delta << 16);
    const ControllerOutput out = s.ctl.step(s.gains, s.in);
    const int16_t pwm = out.pwm;
    s.pwm = pwm;
    const int32_t lim = s.follow_limit_q4;
    s.follow_over = lim != 0 && (out.e_pos4 > lim || out.e_pos4 < -lim) ? 1 : 0;
    s.duty = duty_of(pwm, s.invert);
}

// See wheel.h.
void tick_wheels_portable(WheelRun wheels[2], WheelExecutor* ex, const int32_t counts[2]) {
    for (uint8_t w = 0; w < 2; ++w) {
        if (ex) {
            integrate(ex[w]);
            wheels[w].in.ref_rate_q16 = setpoint(ex[w]).rate_q16;
            wheels[w].in.ref_pos_q8 = low32_q8(ex[w].p);
        }
        control_wheel_portable(wheels[w], counts[w]);
    }
}

#if !UK_WHEEL_ASM
// See wheel.h.
void tick_wheels(WheelRun wheels[2], WheelExecutor* ex, const int32_t counts[2]) {
    tick_wheels_portable(wheels, ex, counts);
}
#endif

}  // namespace uk
