// What a motor driver's pins carry for a duty (parameter `driver`): the one place that knows
// the three wirings, used by the AVR HAL's motor_write and observed by the native HAL's tests.
#ifndef UK_MOTOR_PINS_H
#define UK_MOTOR_PINS_H

#include <stdint.h>

#include "proto.h"

namespace uk {

// One wheel's driver pins: the two direction pins (IN1/IN2, AIN1/AIN2; pwm_dir: DIR and the
// spare pin held low) and the PWM compare value in timer counts (0: output off).
struct MotorPins {
    bool in1;
    bool in2;
    uint16_t pwm;
};

// The pins for a signed duty in timer counts (clamped to `top`). l298n and tb6612fng: IN1 high
// forward, IN2 high backward, both low at 0 (coast); pwm_dir: DIR (the IN1 pin) high forward,
// low backward, the IN2 pin always low. STBY is not a wheel's: driver_enable() holds it high
// while the motors are enabled, for every driver.
inline MotorPins motor_pins(uint8_t driver, int16_t duty, uint16_t top) {
    MotorPins p;
    const bool forward = duty > 0;
    const bool backward = duty < 0;
    const uint16_t mag = static_cast<uint16_t>(backward ? -duty : duty);
    p.pwm = mag > top ? top : mag;
    p.in1 = forward;
    p.in2 = backward && driver != proto::driver_value::PWM_DIR;
    return p;
}

}  // namespace uk

#endif  // UK_MOTOR_PINS_H
