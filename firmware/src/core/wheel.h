// One wheel's run state and its control tick: executor integration, encoder measurement and the
// controller (controller.h). The portable C++ here (wheel.cpp) is the reference: native builds
// run it, the Python emulator follows it, and on AVR one assembly routine does both wheels
// (hal/avr/wheel_avr.S, checked against it by tests/avr/wheel_check.cpp).
#ifndef UK_WHEEL_H
#define UK_WHEEL_H

#include <stdint.h>

#include "controller.h"
#include "executor.h"

// 1: tick_wheels() is the AVR HAL's assembly (the default on AVR); 0: the portable C++.
#ifndef UK_WHEEL_ASM
#if defined(__AVR__)
#define UK_WHEEL_ASM 1
#else
#define UK_WHEEL_ASM 0
#endif
#endif

namespace uk {

// A wheel's state during a run. hal/avr/wheel_avr.S addresses the fields at the offsets of
// hal/avr/wheel_layout.h (AVR packs them without padding); hal/avr/wheel_tick.cpp checks them
// at compile time.
struct WheelRun {
    ControllerInput in;  // this tick's reference and measurement (telemetry reports them)
    WheelController ctl;
    ControllerGains gains;  // taken from the parameters at RUN (they cannot change during a run)
    int32_t counts_prev;    // raw encoder count at the previous tick
    int16_t pwm;        // command of this tick, PWM_FULL_SCALE units (0 while the motors are off)
    int16_t duty;       // the same in timer counts (x 25/32 = 800/1024), motor polarity applied
    uint8_t moved;      // 1 when the encoder counted during this tick, else 0
    uint8_t invert;     // polarity bits of this wheel: 1 encoder, 2 motor
    uint16_t stall_ms;  // how long the wheel has been driven without moving
    int32_t follow_limit_q4;  // following_error_max x 16 (0: no check), set at RUN
    uint8_t follow_over;      // 1 when |e_pos4| > follow_limit_q4 this tick (with a limit), else 0
};

// A PWM command (PWM_FULL_SCALE units, |pwm| <= 1024) in timer counts (x 25/32 = 800/1024),
// negated when the motor polarity bit (invert bit 1) is set: WheelRun::duty.
inline int16_t duty_of(int16_t pwm, uint8_t invert) {
    const uint16_t mag = static_cast<uint16_t>(pwm < 0 ? -pwm : pwm);  // x 25 fits 16 bits
    const int16_t duty = static_cast<int16_t>(static_cast<uint16_t>(mag * 25u) >> 5);
    return (pwm < 0) != ((invert & 2u) != 0) ? static_cast<int16_t>(-duty) : duty;
}

// Measurement and controller of one wheel whose in.ref_* is set, from the raw latched encoder
// count: in.meas_*, moved, counts_prev, ctl, pwm and duty are updated (portable C++).
void control_wheel_portable(WheelRun& s, int32_t counts);

// One control tick of both wheels: when `ex` is given (the table runs, Executor::begin_tick()
// done) each wheel's executor integrates and its setpoint becomes in.ref_*; otherwise in.ref_* is
// already set (STOP ramp). Then measurement and controller of each wheel. Defined by wheel.cpp
// (the portable C++) or, when UK_WHEEL_ASM, by hal/avr/wheel_tick.cpp (the assembly).
void tick_wheels(WheelRun wheels[2], WheelExecutor* ex, const int32_t counts[2]);
// tick_wheels() in portable C++: the reference the AVR assembly must equal.
void tick_wheels_portable(WheelRun wheels[2], WheelExecutor* ex, const int32_t counts[2]);

}  // namespace uk

#endif  // UK_WHEEL_H
