// AVR HAL, motors: Timer1 fast PWM (mode 14, TOP = ICR1, 20 kHz) on OC1A/OC1B, two direction pins
// a wheel, and the TB6612FNG's standby pin.
#if defined(__AVR__)

#include "avr.h"

namespace uk {
namespace hal {

volatile int8_t commanded_sign[2];

namespace {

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
void motor_write(uint8_t wheel, int16_t duty) {
    const bool forward = duty > 0;
    const bool backward = duty < 0;
    uint16_t magnitude = static_cast<uint16_t>(backward ? -duty : duty);
    if (magnitude > PWM_TOP) magnitude = PWM_TOP;
    const int8_t sign = static_cast<int8_t>(forward ? 1 : (backward ? -1 : 0));
    if (wheel == LEFT) {
        commanded_sign[0] = sign;
        put_bit(UK_LEFT_IN1_PORT, UK_LEFT_IN1_BIT, forward);
        put_bit(UK_LEFT_IN2_PORT, UK_LEFT_IN2_BIT, backward);
        if (magnitude == 0) {
            TCCR1A &= static_cast<uint8_t>(~(1u << COM1A1));
            put_bit(UK_PWM_PORT, UK_PWM_LEFT_BIT, false);
        } else {
            OCR1A = magnitude - 1u;
            TCCR1A |= static_cast<uint8_t>(1u << COM1A1);
        }
    } else {
        commanded_sign[1] = sign;
        put_bit(UK_RIGHT_IN1_PORT, UK_RIGHT_IN1_BIT, forward);
        put_bit(UK_RIGHT_IN2_PORT, UK_RIGHT_IN2_BIT, backward);
        if (magnitude == 0) {
            TCCR1A &= static_cast<uint8_t>(~(1u << COM1B1));
            put_bit(UK_PWM_PORT, UK_PWM_RIGHT_BIT, false);
        } else {
            OCR1B = magnitude - 1u;
            TCCR1A |= static_cast<uint8_t>(1u << COM1B1);
        }
    }
}

// See hal.h.
void driver_enable(bool on) {
    if (!on) {
        motor_write(LEFT, 0);
        motor_write(RIGHT, 0);
    }
#if UK_DRIVER == UK_DRIVER_TB6612FNG
    put_bit(UK_STBY_PORT, UK_STBY_BIT, on);
#else
    put_bit(UK_STBY_PORT, UK_STBY_BIT, false);
#endif
}

}  // namespace hal
}  // namespace uk

#endif  // __AVR__
