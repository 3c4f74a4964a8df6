// The AVR control tick of both wheels: tick_wheels() of core/wheel.h as the assembly routine of
// wheel_avr.S, and the compile-time check of the field offsets that routine uses.
#include "../../core/wheel.h"

#if defined(__AVR__) && UK_WHEEL_ASM

#include <stddef.h>

#include "wheel_layout.h"

namespace uk {
namespace {

// Offset of a ControllerInput field inside WheelRun.
#define UK_IN(f) (offsetof(WheelRun, in) + offsetof(ControllerInput, f))
// Offset of a WheelController field inside WheelRun.
#define UK_CTL(f) (offsetof(WheelRun, ctl) + offsetof(WheelController, f))
// Offset of a ControllerGains field inside WheelRun.
#define UK_GAIN(f) (offsetof(WheelRun, gains) + offsetof(ControllerGains, f))

static_assert(UK_IN(ref_rate_q16) == UK_WR_REF_RATE, "wheel_layout.h: ref_rate_q16");
static_assert(UK_IN(ref_pos_q8) == UK_WR_REF_POS, "wheel_layout.h: ref_pos_q8");
static_assert(UK_IN(meas_counts) == UK_WR_MEAS_COUNTS, "wheel_layout.h: meas_counts");
static_assert(UK_IN(meas_rate_q16) == UK_WR_MEAS_RATE, "wheel_layout.h: meas_rate_q16");
static_assert(UK_CTL(integral_q8) == UK_WR_INTEGRAL, "wheel_layout.h: integral_q8");
static_assert(UK_CTL(sat_dir) == UK_WR_SAT_DIR, "wheel_layout.h: sat_dir");
static_assert(UK_GAIN(kp_q8) == UK_WR_KP, "wheel_layout.h: kp_q8");
static_assert(UK_GAIN(ki_q12) == UK_WR_KI, "wheel_layout.h: ki_q12");
static_assert(UK_GAIN(kx_q12) == UK_WR_KX, "wheel_layout.h: kx_q12");
static_assert(UK_GAIN(ff_q8) == UK_WR_FF, "wheel_layout.h: ff_q8");
static_assert(UK_GAIN(deadband_pwm) == UK_WR_DEADBAND, "wheel_layout.h: deadband_pwm");
static_assert(UK_GAIN(pwm_limit) == UK_WR_LIMIT, "wheel_layout.h: pwm_limit");
static_assert(offsetof(WheelRun, counts_prev) == UK_WR_COUNTS_PREV, "wheel_layout.h: counts_prev");
static_assert(offsetof(WheelRun, pwm) == UK_WR_PWM, "wheel_layout.h: pwm");
static_assert(offsetof(WheelRun, duty) == UK_WR_DUTY, "wheel_layout.h: duty");
static_assert(offsetof(WheelRun, moved) == UK_WR_MOVED, "wheel_layout.h: moved");
static_assert(offsetof(WheelRun, invert) == UK_WR_INVERT, "wheel_layout.h: invert");
static_assert(offsetof(WheelRun, stall_ms) == UK_WR_STALL_MS, "wheel_layout.h: stall_ms");
static_assert(offsetof(WheelRun, follow_limit_q4) == UK_WR_FOLLOW_LIMIT,
              "wheel_layout.h: follow_limit_q4");
static_assert(offsetof(WheelRun, follow_over) == UK_WR_FOLLOW_OVER, "wheel_layout.h: follow_over");
static_assert(sizeof(WheelRun) == UK_WR_SIZE, "wheel_layout.h: sizeof(WheelRun)");
static_assert(offsetof(WheelExecutor, p) == 0, "wheel_avr.S: WheelExecutor::p");
static_assert(offsetof(WheelExecutor, r) == 8, "wheel_avr.S: WheelExecutor::r");
static_assert(offsetof(WheelExecutor, d) == 16, "wheel_avr.S: WheelExecutor::d");
static_assert(offsetof(WheelExecutor, j) == 24, "wheel_avr.S: WheelExecutor::j");
static_assert(sizeof(WheelExecutor) == UK_WE_SIZE, "wheel_layout.h: sizeof(WheelExecutor)");

#undef UK_IN
#undef UK_CTL
#undef UK_GAIN

}  // namespace

// wheel_avr.S: both wheels, the registers as in the comment at its top.
extern "C" void uk_tick_wheels(WheelRun* wheels, const int32_t* counts, WheelExecutor* ex);

// See core/wheel.h.
void tick_wheels(WheelRun wheels[2], WheelExecutor* ex, const int32_t counts[2]) {
    uk_tick_wheels(wheels, counts, ex);
}

}  // namespace uk

#endif  // __AVR__ && UK_WHEEL_ASM
