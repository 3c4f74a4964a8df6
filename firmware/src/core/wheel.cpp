// Per-wheel control tick in portable C++, and the AVR entry to wheel_avr.S.
#include "wheel.h"

#include <stddef.h>

namespace uk {

// See wheel.h.
void control_wheel_portable(WheelRun& s, int32_t counts) {
    const uint32_t raw = static_cast<uint32_t>(counts) - static_cast<uint32_t>(s.counts_prev);
    s.counts_prev = counts;
    const uint32_t delta = (s.invert & 1u) ? 0u - raw : raw;
    s.moved = delta != 0 ? 1 : 0;
    s.in.meas_counts = static_cast<int32_t>(static_cast<uint32_t>(s.in.meas_counts) + delta);
    s.in.meas_rate_q16 = static_cast<int32_t>(delta << 16);
    const int16_t pwm = s.ctl.step(s.gains, s.in).pwm;
    s.pwm = pwm;
    const uint16_t mag = static_cast<uint16_t>(pwm < 0 ? -pwm : pwm);  // <= 1024: x 25 fits 16 bits
    const int16_t duty = static_cast<int16_t>(static_cast<uint16_t>(mag * 25u) >> 5);
    s.duty = (pwm < 0) != ((s.invert & 2u) != 0) ? static_cast<int16_t>(-duty) : duty;
}

// See wheel.h.
void tick_wheels_portable(WheelRun wheels[2], WheelExecutor* ex, const int32_t counts[2]) {
    for (uint8_t w = 0; w < 2; ++w) {
        if (ex) {
            integrate(ex[w]);
            const Setpoint sp = setpoint(ex[w]);
            wheels[w].in.ref_rate_q16 = sp.rate_q16;
            wheels[w].in.ref_pos_q16 = sp.position_q16;
        }
        control_wheel_portable(wheels[w], counts[w]);
    }
}

#if defined(__AVR__)
static_assert(offsetof(WheelRun, in) + offsetof(ControllerInput, ref_rate_q16) == UK_WR_REF_RATE &&
                  offsetof(WheelRun, in) + offsetof(ControllerInput, ref_pos_q16) == UK_WR_REF_POS &&
                  offsetof(WheelRun, in) + offsetof(ControllerInput, meas_counts) == UK_WR_MEAS_COUNTS &&
                  offsetof(WheelRun, in) + offsetof(ControllerInput, meas_rate_q16) == UK_WR_MEAS_RATE,
              "wheel_avr.S: ControllerInput offsets");
static_assert(offsetof(WheelRun, ctl) + offsetof(WheelController, integral_q8) == UK_WR_INTEGRAL &&
                  offsetof(WheelRun, ctl) + offsetof(WheelController, sat_dir) == UK_WR_SAT_DIR,
              "wheel_avr.S: WheelController offsets");
static_assert(offsetof(WheelRun, gains) + offsetof(ControllerGains, kp_q8) == UK_WR_KP &&
                  offsetof(WheelRun, gains) + offsetof(ControllerGains, ki_q12) == UK_WR_KI &&
                  offsetof(WheelRun, gains) + offsetof(ControllerGains, kx_q12) == UK_WR_KX &&
                  offsetof(WheelRun, gains) + offsetof(ControllerGains, ff_q8) == UK_WR_FF &&
                  offsetof(WheelRun, gains) + offsetof(ControllerGains, deadband_pwm) == UK_WR_DEADBAND &&
                  offsetof(WheelRun, gains) + offsetof(ControllerGains, pwm_limit) == UK_WR_LIMIT,
              "wheel_avr.S: ControllerGains offsets");
static_assert(offsetof(WheelRun, counts_prev) == UK_WR_COUNTS_PREV && offsetof(WheelRun, pwm) == UK_WR_PWM &&
                  offsetof(WheelRun, duty) == UK_WR_DUTY &&
                  offsetof(WheelRun, moved) == UK_WR_MOVED && offsetof(WheelRun, invert) == UK_WR_INVERT &&
                  sizeof(WheelRun) == UK_WR_SIZE,
              "wheel_avr.S: WheelRun offsets");
static_assert(offsetof(WheelExecutor, p) == 0 && offsetof(WheelExecutor, r) == 8 && offsetof(WheelExecutor, d) == 16 &&
                  offsetof(WheelExecutor, j) == 24 && sizeof(WheelExecutor) == UK_WE_SIZE,
              "wheel_avr.S: WheelExecutor offsets");

extern "C" void uk_tick_wheels(WheelRun* wheels, const int32_t* counts, WheelExecutor* ex);

// See wheel.h.
void tick_wheels(WheelRun wheels[2], WheelExecutor* ex, const int32_t counts[2]) {
    uk_tick_wheels(wheels, counts, ex);
}
#else
// See wheel.h.
void tick_wheels(WheelRun wheels[2], WheelExecutor* ex, const int32_t counts[2]) {
    tick_wheels_portable(wheels, ex, counts);
}
#endif

}  // namespace uk
