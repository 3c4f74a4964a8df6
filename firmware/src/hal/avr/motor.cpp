// AVR HAL, motors: Timer1 fast PWM (mode 14, TOP = ICR1, 20 kHz) on OC1A/OC1B, two direction pins
// a wheel (what they carry depends on the `driver` parameter: core/motor_pins.h), and the
// standby pin, high while the motors are enabled.
#if defined(__AVR__)

#include "../../core/motor_pins.h"
#include "avr.h"

namespace uk {
namespace hal {

volatile int8_t commanded_sign[2];

namespace {

uint8_t driver_kind;  // parameter `driver` (proto::driver_value)

// Configure all motor pins as outputs, driven low: both wheels coast, the driver is in standby.
void motors_off_pins() {
    put_bit(UK_LEFT_IN1_PORT, UK_LEFT_IN1_BIT, false);
    put_bit(UK_LEFT_IN2_PORT, UK_LEFT_IN2_BIT, false);
    put_bit(UK_RIGHT_IN1_PORT, UK_RIGHT_IN1_BIT, false);
    put_bit(UK_RIGHT_IN2_PORT, UK_RIGHT_IN2_BIT, false);
    put_bit(UK_STBY_PORT, UK_STBY_BIT, false);
    put_bit(UK_PWM_PORT, UK_PWM_LEFT_BIT, false);
    put_bit(UK_PWM_PORT, UK_PWM_RIGHT_BIT, false);
    put_bit(UK_LEFT_IN1_DDR, UK_LEFT_IN1_BIT, true);
    put_bit(UK_LEFT_IN2_DDR, UK_LEFT_IN2_BIT, true);
    put_bit(UK_RIGHT_IN1_DDR, UK_RIGHT_IN1_BIT, true);
    put_bit(UK_RIGHT_IN2_DDR, UK_RIGHT_IN2_BIT, true);
    put_bit(UK_STBY_DDR, UK_STBY_BIT, true);
    put_bit(UK_PWM_DDR, UK_PWM_LEFT_BIT, true);
    put_bit(UK_PWM_DDR, UK_PWM_RIGHT_BIT, true);
}

// Timer1: fast PWM mode 14 (TOP = ICR1), prescaler 1, outputs disconnected until a duty is set.
void pwm_init() {
    TCCR1A = static_cast<uint8_t>(1u << WGM11);
    TCCR1B = static_cast<uint8_t>((1u << WGM13) | (1u << WGM12) | (1u << CS10));
    ICR1 = PWM_TOP - 1;
    OCR1A = 0;
    OCR1B = 0;
    TCNT1 = 0;
}

}  // namespace

// See avr.h.
void motors_init() {
    motors_off_pins();
    pwm_init();
}

// See hal.h.
void motor_driver(uint8_t driver) {
    driver_enable(false);
    driver_kind = driver;
}

// See hal.h.
void motor_write(uint8_t wheel, int16_t duty) {
    const MotorPins pins = motor_pins(driver_kind, duty, PWM_TOP);
    const uint16_t magnitude = pins.pwm;
    const int8_t sign = static_cast<int8_t>(duty > 0 ? 1 : (duty < 0 ? -1 : 0));
    if (wheel == LEFT) {
        commanded_sign[0] = sign;
        put_bit(UK_LEFT_IN1_PORT, UK_LEFT_IN1_BIT, pins.in1);
        put_bit(UK_LEFT_IN2_PORT, UK_LEFT_IN2_BIT, pins.in2);
        if (magnitude == 0) {
            TCCR1A &= static_cast<uint8_t>(~(1u << COM1A1));
            put_bit(UK_PWM_PORT, UK_PWM_LEFT_BIT, false);
        } else {
            OCR1A = magnitude - 1u;
            TCCR1A |= static_cast<uint8_t>(1u << COM1A1);
        }
    } else {
        commanded_sign[1] = sign;
        put_bit(UK_RIGHT_IN1_PORT, UK_RIGHT_IN1_BIT, pins.in1);
        put_bit(UK_RIGHT_IN2_PORT, UK_RIGHT_IN2_BIT, pins.in2);
        if (magnitude == 0) {
            TCCR1A &= static_cast<uint8_t>(~(1u << COM1B1));
            put_bit(UK_PWM_PORT, UK_PWM_RIGHT_BIT, false);
        } else {
            OCR1B = magnitude - 1u;
            TCCR1A |= static_cast<uint8_t>(1u << COM1B1);
        }
    }
}

// See hal.h. STBY follows `on` for every driver: a TB6612FNG needs it high to drive at all, on
// an L298N or a PWM+DIR board the pin is unconnected.
void driver_enable(bool on) {
    if (!on) {
        motor_write(LEFT, 0);
        motor_write(RIGHT, 0);
    }
    put_bit(UK_STBY_PORT, UK_STBY_BIT, on);
}

}  // namespace hal
}  // namespace uk

#endif  // __AVR__
