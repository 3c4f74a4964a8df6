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

bool uses_in2 = true;  // the `driver` parameter's driver_uses_in2()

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
    uses_in2 = driver_uses_in2(driver);
}

// See hal.h.
void motor_write(uint8_t wheel, int16_t duty) {
    const bool in1 = in1_level(duty);
    // pwm_dir: the IN2 pin is not written at all (motor_driver left it low): a test here costs
    // less in the control tick than computing its level.
    const bool in2 = in2_level(true, duty);
    const uint16_t magnitude = pwm_level(duty, PWM_TOP);
#if UK_ENCODER_CHANNELS == 1  // only the single-channel decoder needs the sign (encoder.cpp)
    commanded_sign[wheel & 1u] = static_cast<int8_t>(in1 ? 1 : (duty < 0 ? -1 : 0));
#endif
    if (wheel == LEFT) {
        put_bit(UK_LEFT_IN1_PORT, UK_LEFT_IN1_BIT, in1);
        if (uses_in2) put_bit(UK_LEFT_IN2_PORT, UK_LEFT_IN2_BIT, in2);
        if (magnitude == 0) {
            TCCR1A &= static_cast<uint8_t>(~(1u << COM1A1));
            put_bit(UK_PWM_PORT, UK_PWM_LEFT_BIT, false);
        } else {
            OCR1A = magnitude - 1u;
            TCCR1A |= static_cast<uint8_t>(1u << COM1A1);
        }
    } else {
        put_bit(UK_RIGHT_IN1_PORT, UK_RIGHT_IN1_BIT, in1);
        if (uses_in2) put_bit(UK_RIGHT_IN2_PORT, UK_RIGHT_IN2_BIT, in2);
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
// an L298N or a PWM+DIR board the pin is unconnected. Off writes the pins motor_write(w, 0) would,
// directly: the end of a run does it inside the control tick.
void driver_enable(bool on) {
    if (!on) {
        TCCR1A &= static_cast<uint8_t>(~((1u << COM1A1) | (1u << COM1B1)));
        put_bit(UK_PWM_PORT, UK_PWM_LEFT_BIT, false);
        put_bit(UK_PWM_PORT, UK_PWM_RIGHT_BIT, false);
        put_bit(UK_LEFT_IN1_PORT, UK_LEFT_IN1_BIT, false);
        put_bit(UK_LEFT_IN2_PORT, UK_LEFT_IN2_BIT, false);
        put_bit(UK_RIGHT_IN1_PORT, UK_RIGHT_IN1_BIT, false);
        put_bit(UK_RIGHT_IN2_PORT, UK_RIGHT_IN2_BIT, false);
        commanded_sign[0] = commanded_sign[1] = 0;
    }
    put_bit(UK_STBY_PORT, UK_STBY_BIT, on);
}

}  // namespace hal
}  // namespace uk

#endif  // __AVR__
