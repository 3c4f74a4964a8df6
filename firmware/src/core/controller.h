// Per-wheel velocity controller: integer PI on the rate error with feed-forward, dead-band
// compensation, a position-error term, output clamp and conditional-integration anti-windup.
// The arithmetic is specified in firmware/README.md ("Controller arithmetic") so that the Python
// emulator reproduces it bit for bit; on AVR the control tick runs it in assembly (wheel.h).
#ifndef UK_CONTROLLER_H
#define UK_CONTROLLER_H

#include <stdint.h>

namespace uk {

// The position error's range in Q4 counts, -2^19 .. 2^19 - 1 (about 32,768 counts either way):
// beyond it the error saturates, so the position term keeps its sign while a wheel lags or leads.
static const int32_t POSITION_ERROR_MAX_Q4 = (1L << 19) - 1;

// The integrator's bound in Q8 counts: 32767 x 16 (2047.9 counts), so that its Q4 view
// (integral >> 4) always fits an int16.
static const int32_t INTEGRAL_LIMIT_Q8 = 32767L * 16;

// Gains and limits of one wheel in the widths the products use: each gain is below 2^23, so the
// AVR code multiplies three bytes of it. Made from the parameters by controller_gains().
struct ControllerGains {
    int32_t kp_q8;         // kp >> 8: PWM per (count/tick), Q8
    int32_t ki_q12;        // ki >> 4: PWM per count, Q12
    int32_t kx_q12;        // kx >> 4: PWM per count, Q12
    int32_t ff_q8;         // ff >> 8: PWM per (count/tick), Q8
    int16_t deadband_pwm;  // PWM_FULL_SCALE units
    int16_t pwm_limit;     // PWM_FULL_SCALE units
};

// Gains from the Q16.16 parameter values (0 <= gain <= 2^26) and the two PWM limits.
ControllerGains controller_gains(int32_t kp_q16, int32_t ki_q16, int32_t kx_q16, int32_t ff_q16,
                                 int16_t deadband_pwm, int16_t pwm_limit);

// Inputs of one tick for one wheel.
struct ControllerInput {
    int32_t ref_rate_q16;   // reference counts for this tick, Q16.16
    uint32_t ref_pos_q8;    // reference position at the end of this tick, Q8 (low 32 bits)
    int32_t meas_counts;    // encoder position since RUN, counts
    int32_t meas_rate_q16;  // counts measured during this tick, Q16.16
};

// What the controller did this tick.
struct ControllerOutput {
    int16_t pwm;     // command, -pwm_limit..pwm_limit
    bool saturated;  // the unclamped command exceeded pwm_limit
    int32_t e_pos4;  // the position error it acted on, Q4 counts (saturated)
};

// The controller's memory between ticks.
struct WheelController {
    int32_t integral_q8;  // sum of the Q8 rate errors, |.| <= INTEGRAL_LIMIT_Q8
    int8_t sat_dir;       // +1 / -1 when the previous tick saturated high / low, else 0

    // Bumpless start: zero integrator and saturation memory (called at RUN).
    void reset();
    // One control tick in portable C++ (the AVR control tick's assembly is checked against it).
    ControllerOutput step(const ControllerGains& g, const ControllerInput& in);
    // The integrator as Q16.16 counts, for tests and telemetry.
    int32_t integral_q16() const { return integral_q8 * 256; }
};

}  // namespace uk

#endif  // UK_CONTROLLER_H
