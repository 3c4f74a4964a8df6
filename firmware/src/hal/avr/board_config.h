// Board configuration of the AVR HAL: pin map and tick timer per board (the control rate, PWM
// scale and EEPROM size the core uses are in core/config.h; the motor driver is the `driver`
// parameter, core/motor_pins.h). Uno and Nano
// (ATmega328P) share one map; the Mega 2560 has its own because its Timer1 outputs OC1A/OC1B are
// on D11/D12. docs/wiring.md draws both.
#ifndef UK_BOARD_CONFIG_H
#define UK_BOARD_CONFIG_H

#if !defined(__ASSEMBLER__)  // the pin map below is also encoder_avr.S's
#include <stdint.h>

#include "../../core/config.h"
#endif

// Encoders: 2 = quadrature x4 on both channels A and B (default); 1 = channel A only, x2 (both
// edges), the sign taken from the commanded direction (see docs/wiring.md, single-channel
// fallback).
#ifndef UK_ENCODER_CHANNELS
#define UK_ENCODER_CHANNELS 2
#endif
// 1: the two-channel decoder is the assembly handler of encoder_avr.S; 0: encoder.cpp's C++.
#ifndef UK_ENCODER_ASM
#define UK_ENCODER_ASM 1
#endif

#if !defined(__ASSEMBLER__)
namespace uk {

// The tick timer interrupt runs at TICK_ISR_HZ and every TICK_DIVIDER-th interrupt is a
// control tick (CONTROL_RATE_HZ, core/config.h).
static const uint16_t TICK_ISR_HZ = 500;
static const uint8_t TICK_DIVIDER = TICK_ISR_HZ / CONTROL_RATE_HZ;

// PWM: Timer1 fast PWM mode 14, prescaler 1, ICR1 = PWM_TOP - 1 -> 16 MHz / 800 = 20 kHz
// (PWM_TOP: core/config.h).

// Watchdog: the main loop must run at least this often or the MCU resets (motors off).
static const uint16_t WATCHDOG_MS = 250;

}  // namespace uk
#endif

#if defined(__AVR_ATmega2560__)
// ---- Arduino Mega 2560 -----------------------------------------------------------------------
#define UK_BOARD_NAME "mega2560"
// Encoders on A8..A11 = PK0..PK3 (pin-change group 2, PCINT16..19).
#define UK_ENC_PIN PINK
#define UK_ENC_DDR DDRK
#define UK_ENC_PORT PORTK
#define UK_ENC_PCICR_BIT PCIE2
#define UK_ENC_PCMSK PCMSK2
#define UK_ENC_VECT PCINT2_vect
#define UK_ENC_LEFT_A 0   // A8
#define UK_ENC_RIGHT_A 1  // A9
#define UK_ENC_LEFT_B 2   // A10
#define UK_ENC_RIGHT_B 3  // A11
// PWM: left = D11 = PB5 = OC1A, right = D12 = PB6 = OC1B.
#define UK_PWM_DDR DDRB
#define UK_PWM_PORT PORTB
#define UK_PWM_LEFT_BIT 5
#define UK_PWM_RIGHT_BIT 6
// Direction: left IN1 = D8 (PH5), left IN2 = D7 (PH4), right IN1 = D9 (PH6), right IN2 = D10 (PB4).
#define UK_LEFT_IN1_PORT PORTH
#define UK_LEFT_IN1_DDR DDRH
#define UK_LEFT_IN1_BIT 5
#define UK_LEFT_IN2_PORT PORTH
#define UK_LEFT_IN2_DDR DDRH
#define UK_LEFT_IN2_BIT 4
#define UK_RIGHT_IN1_PORT PORTH
#define UK_RIGHT_IN1_DDR DDRH
#define UK_RIGHT_IN1_BIT 6
#define UK_RIGHT_IN2_PORT PORTB
#define UK_RIGHT_IN2_DDR DDRB
#define UK_RIGHT_IN2_BIT 4
// Driver standby (TB6612FNG STBY) = D6 (PH3), high while the motors are enabled.
#define UK_STBY_PORT PORTH
#define UK_STBY_DDR DDRH
#define UK_STBY_BIT 3
// Status LED = D13 (PB7); scope pin = A0 (PF0).
#define UK_LED_PORT PORTB
#define UK_LED_DDR DDRB
#define UK_LED_BIT 7
#define UK_SCOPE_PORT PORTF
#define UK_SCOPE_DDR DDRF
#define UK_SCOPE_BIT 0

#else
// ---- Arduino Uno / Nano (ATmega328P) ---------------------------------------------------------
#if defined(ARDUINO_AVR_NANO)
#define UK_BOARD_NAME "nano"
#else
#define UK_BOARD_NAME "uno"
#endif
// Encoders on D2..D5 = PD2..PD5 (pin-change group 2, PCINT18..21).
#define UK_ENC_PIN PIND
#define UK_ENC_DDR DDRD
#define UK_ENC_PORT PORTD
#define UK_ENC_PCICR_BIT PCIE2
#define UK_ENC_PCMSK PCMSK2
#define UK_ENC_VECT PCINT2_vect
#define UK_ENC_LEFT_A 2   // D2
#define UK_ENC_RIGHT_A 3  // D3
#define UK_ENC_LEFT_B 4   // D4
#define UK_ENC_RIGHT_B 5  // D5
// PWM: left = D9 = PB1 = OC1A, right = D10 = PB2 = OC1B.
#define UK_PWM_DDR DDRB
#define UK_PWM_PORT PORTB
#define UK_PWM_LEFT_BIT 1
#define UK_PWM_RIGHT_BIT 2
// Direction: left IN1 = D8 (PB0), left IN2 = D7 (PD7), right IN1 = D11 (PB3), right IN2 = D12
// (PB4).
#define UK_LEFT_IN1_PORT PORTB
#define UK_LEFT_IN1_DDR DDRB
#define UK_LEFT_IN1_BIT 0
#define UK_LEFT_IN2_PORT PORTD
#define UK_LEFT_IN2_DDR DDRD
#define UK_LEFT_IN2_BIT 7
#define UK_RIGHT_IN1_PORT PORTB
#define UK_RIGHT_IN1_DDR DDRB
#define UK_RIGHT_IN1_BIT 3
#define UK_RIGHT_IN2_PORT PORTB
#define UK_RIGHT_IN2_DDR DDRB
#define UK_RIGHT_IN2_BIT 4
// Driver standby (TB6612FNG STBY) = D6 (PD6), high while the motors are enabled.
#define UK_STBY_PORT PORTD
#define UK_STBY_DDR DDRD
#define UK_STBY_BIT 6
// Status LED = D13 (PB5); scope pin = A0 (PC0).
#define UK_LED_PORT PORTB
#define UK_LED_DDR DDRB
#define UK_LED_BIT 5
#define UK_SCOPE_PORT PORTC
#define UK_SCOPE_DDR DDRC
#define UK_SCOPE_BIT 0
#endif

#endif  // UK_BOARD_CONFIG_H
