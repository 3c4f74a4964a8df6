// What a motor driver's pins carry for a duty (parameter `driver`): the one place that knows
// the three wirings, used by the AVR HAL's motor_write and observed by the native HAL's tests.
#ifndef UK_MOTOR_PINS_H
#define UK_MOTOR_PINS_H

#include <stdint.h>

#include "proto.h"

namespace uk {

// Whether a driver uses the IN2 pin (pwm_dir does not: it holds it low). The HALs take it once,
// when the driver is selected, not at every motor write.
inline bool driver_uses_in2(uint8_t driver) { return driver != proto::driver_value::PWM_DIR; }

// The pins for a signed duty in timer counts. l298n and tb6612fng (`uses_in2`): IN1 high forward,
// IN2 high backward, both low at 0 (coast); pwm_dir: DIR (the IN1 pin) high forward, low
// backward, the IN2 pin always low. PWM: |duty| clamped to `top` (0: output off). STBY is not a
// wheel's: driver_enable() holds it high while the motors are enabled, for every driver. Three
// small functions rather than a struct: the AVR's motor_write runs in the control tick.
inline bool in1_level(int16_t duty) { return duty > 0; }
inline bool in2_level(bool uses_in2, int16_t duty) { return (duty < 0) & uses_in2; }
inline uint16_t pwm_level(int16_t duty, uint16_t top) {
    const uint16_t mag = static_cast<uint16_t>(duty < 0 ? -duty : duty);
    return mag > top ? top : mag;
}

}  // namespace uk

#endif  // UK_MOTOR_PINS_H
