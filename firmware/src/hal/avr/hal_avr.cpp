// AVR implementation of the HAL for the ATmega328P (Uno, Nano) and ATmega2560 (Mega):
// Timer2 CTC control tick, Timer1 fast-PWM motors, pin-change quadrature encoders, interrupt-driven
// USART0 ring buffers, non-blocking EEPROM writes, watchdog, scope pin.
#if defined(__AVR__)

#include <avr/eeprom.h>
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/wdt.h>
#include <util/atomic.h>

#include "../../board_config.h"
#include "../hal.h"

#if defined(USART0_RX_vect)
#define USART_RX_vect_NAME USART0_RX_vect
#define USART_UDRE_vect_NAME USART0_UDRE_vect
#else
#define USART_RX_vect_NAME USART_RX_vect
#define USART_UDRE_vect_NAME USART_UDRE_vect
#endif

#ifndef UK_SERIAL_RX_BYTES
#define UK_SERIAL_RX_BYTES 192
#endif
#ifndef UK_SERIAL_TX_BYTES
#define UK_SERIAL_TX_BYTES 128
#endif

namespace uk {
namespace hal {
namespace {

static_assert((UK_SERIAL_TX_BYTES & (UK_SERIAL_TX_BYTES - 1)) == 0, "TX ring: power of two");
static_assert(UK_SERIAL_RX_BYTES <= 256 && UK_SERIAL_TX_BYTES <= 256, "8-bit ring indices");

volatile uint8_t rx_buf[UK_SERIAL_RX_BYTES];
volatile uint8_t rx_head;  // written by the ISR
volatile uint8_t rx_tail;  // written by the main loop
volatile uint16_t rx_overruns;
uint8_t rx_peek;           // next byte serial_peek() returns (main loop only)
volatile uint8_t tx_buf[UK_SERIAL_TX_BYTES];
volatile uint8_t tx_head;  // written by the main loop
volatile uint8_t tx_tail;  // written by the ISR

volatile int32_t enc_counts[2];  // brought up to date by each Timer2 interrupt
// Counts since the last Timer2 interrupt: the edge interrupt adds to one byte only. Below 128 for
// any encoder below 63,500 counts/s a wheel (one Timer2 period is 2 ms).
volatile int8_t enc_steps[2];
volatile uint8_t enc_prev_state;  // last sampled encoder pins, bit layout of UK_ENC_PIN
volatile int8_t commanded_sign[2];  // for the single-channel fallback

volatile uint8_t tick_phase;
volatile uint8_t ticks_pending;
volatile int32_t latched_counts[2];

uint8_t mcusr_at_boot __attribute__((section(".noinit")));

// Quadrature decoding: index (previous AB << 2 | current AB) -> count change.
const int8_t QUAD_DELTA[16] = {0, 1, -1, 0, -1, 0, 0, 1, 1, 0, 0, -1, 0, -1, 1, 0};

// Clear the watchdog as early as possible after a reset (a watchdog reset leaves it running).
void early_wdt_off() __attribute__((naked, used, section(".init3")));
void early_wdt_off() {
    mcusr_at_boot = MCUSR;
    MCUSR = 0;
    wdt_disable();
}

// Set (high = true) or clear one output bit of a port.
inline void put_bit(volatile uint8_t& port, uint8_t bit, bool high) {
    if (high) {
        port |= static_cast<uint8_t>(1u << bit);
    } else {
        port &= static_cast<uint8_t>(~(1u << bit));
    }
}

// QUAD_DELTA index of one wheel from two samples of the encoder port: previous A, previous B,
// current A, current B from bit 3 down (bit tests: avr-gcc shifts an int otherwise).
inline __attribute__((always_inline)) uint8_t quad_index(uint8_t prev, uint8_t pins, uint8_t a_bit, uint8_t b_bit) {
    uint8_t index = 0;
    if (prev & (1u << a_bit)) index |= 8u;
    if (prev & (1u << b_bit)) index |= 4u;
    if (pins & (1u << a_bit)) index |= 2u;
    if (pins & (1u << b_bit)) index |= 1u;
    return index;
}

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

// Timer2: CTC at TICK_ISR_HZ (prescaler 128, 16 MHz / 128 / 250 = 500 Hz).
void tick_timer_init() {
    static_assert(TICK_ISR_HZ == 500, "Timer2 settings below give 500 Hz at 16 MHz");
    TCCR2A = static_cast<uint8_t>(1u << WGM21);
    TCCR2B = static_cast<uint8_t>((1u << CS22) | (1u << CS20));
    OCR2A = 249;
    TCNT2 = 0;
    TIFR2 = static_cast<uint8_t>(1u << OCF2A);
    TIMSK2 = static_cast<uint8_t>(1u << OCIE2A);
}

// Encoder pins as inputs with pull-ups and their pin-change interrupts enabled.
void encoders_init() {
    const uint8_t mask = static_cast<uint8_t>((1u << UK_ENC_LEFT_A) | (1u << UK_ENC_RIGHT_A) |
                                              (1u << UK_ENC_LEFT_B) | (1u << UK_ENC_RIGHT_B));
    UK_ENC_DDR &= static_cast<uint8_t>(~mask);
    UK_ENC_PORT |= mask;
    enc_prev_state = UK_ENC_PIN;
#if UK_ENCODER_CHANNELS == 2
    UK_ENC_PCMSK |= mask;
#else
    UK_ENC_PCMSK |= static_cast<uint8_t>((1u << UK_ENC_LEFT_A) | (1u << UK_ENC_RIGHT_A));
#endif
    PCIFR = static_cast<uint8_t>(1u << UK_ENC_PCICR_BIT);
    PCICR |= static_cast<uint8_t>(1u << UK_ENC_PCICR_BIT);
}

// USART0: 115200 8N1 with U2X (UBRR 16 at 16 MHz, +2.1 %: what every Arduino uses), RX interrupt.
void serial_init() {
    UCSR0A = static_cast<uint8_t>(1u << U2X0);
    UBRR0 = 16;
    UCSR0C = static_cast<uint8_t>((1u << UCSZ01) | (1u << UCSZ00));
    UCSR0B = static_cast<uint8_t>((1u << RXEN0) | (1u << TXEN0) | (1u << RXCIE0));
}

}  // namespace

// See hal.h.
void init() {
    cli();
    motors_off_pins();
    put_bit(UK_LED_DDR, UK_LED_BIT, true);
    put_bit(UK_LED_PORT, UK_LED_BIT, false);
    put_bit(UK_SCOPE_DDR, UK_SCOPE_BIT, true);
    put_bit(UK_SCOPE_PORT, UK_SCOPE_BIT, false);
    pwm_init();
    tick_timer_init();
    // Timer2 keeps the time here; the Arduino core's millis() interrupt (Timer0 overflow, every
    // 1.024 ms) would only add jitter to the tick and the encoder interrupt.
    TIMSK0 = static_cast<uint8_t>(TIMSK0 & ~(1u << TOIE0));
    encoders_init();
    serial_init();
    wdt_enable(WDTO_250MS);
    sei();
}

// See hal.h.
bool take_tick(uint8_t* missed) {
    uint8_t pending;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        pending = ticks_pending;
        ticks_pending = 0;
    }
    *missed = pending > 1 ? static_cast<uint8_t>(pending - 1) : 0;
    return pending != 0;
}

// See hal.h.
void tick_counts(int32_t out_counts[2]) {
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        out_counts[0] = latched_counts[0];
        out_counts[1] = latched_counts[1];
    }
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

// See hal.h.
int16_t serial_read() {
    const uint8_t tail = rx_tail;
    if (tail == rx_head) return -1;
    const uint8_t byte = rx_buf[tail];
    const uint8_t next = static_cast<uint8_t>(tail + 1u == UK_SERIAL_RX_BYTES ? 0 : tail + 1u);
    rx_tail = next;
    rx_peek = next;
    return byte;
}

// See hal.h.
int16_t serial_peek() {
    const uint8_t at = rx_peek;
    if (at == rx_head) return -1;
    rx_peek = static_cast<uint8_t>(at + 1u == UK_SERIAL_RX_BYTES ? 0 : at + 1u);
    return rx_buf[at];
}

// See hal.h.
bool serial_write(uint8_t byte) {
    const uint8_t head = tx_head;
    const uint8_t next = static_cast<uint8_t>((head + 1u) & (UK_SERIAL_TX_BYTES - 1u));
    if (next == tx_tail) return false;
    tx_buf[head] = byte;
    tx_head = next;
    UCSR0B |= static_cast<uint8_t>(1u << UDRIE0);
    return true;
}

// See hal.h.
uint16_t serial_tx_free() {
    const uint8_t used = static_cast<uint8_t>((tx_head - tx_tail) & (UK_SERIAL_TX_BYTES - 1u));
    return static_cast<uint16_t>(UK_SERIAL_TX_BYTES - 1u - used);
}

// See hal.h.
uint16_t serial_rx_overruns() {
    uint16_t n;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { n = rx_overruns; }
    return n;
}

// See hal.h.
bool eeprom_ready() { return eeprom_is_ready(); }

// See hal.h.
uint8_t eeprom_read(uint16_t addr) {
    return eeprom_read_byte(reinterpret_cast<const uint8_t*>(addr));
}

// See hal.h.
void eeprom_write(uint16_t addr, uint8_t value) {
    // Ready was checked by the caller, so avr-libc's wait for EEPE returns at once.
    eeprom_write_byte(reinterpret_cast<uint8_t*>(addr), value);
}

// See hal.h.
void watchdog_kick() { wdt_reset(); }

// See hal.h.
void scope_pin(bool high) { put_bit(UK_SCOPE_PORT, UK_SCOPE_BIT, high); }

// See hal.h.
void led(bool on) { put_bit(UK_LED_PORT, UK_LED_BIT, on); }

// See hal.h.
uint8_t reset_cause() { return mcusr_at_boot; }

}  // namespace hal
}  // namespace uk

using namespace uk::hal;

// Control tick timebase: fold in the encoder edges, latch the counts exactly at each control tick.
ISR(TIMER2_COMPA_vect) {
    enc_counts[0] += enc_steps[0];  // no edge interrupt can run inside this one
    enc_counts[1] += enc_steps[1];
    enc_steps[0] = 0;
    enc_steps[1] = 0;
    uint8_t phase = static_cast<uint8_t>(tick_phase + 1u);
    if (phase >= uk::TICK_DIVIDER) {
        phase = 0;
        latched_counts[0] = enc_counts[0];
        latched_counts[1] = enc_counts[1];
        if (ticks_pending != 0xFF) ticks_pending = static_cast<uint8_t>(ticks_pending + 1u);
    }
    tick_phase = phase;
}

// Encoder edges: x4 quadrature decoding of both wheels from one port sample.
ISR(UK_ENC_VECT) {
    const uint8_t pins = UK_ENC_PIN;
    const uint8_t prev = enc_prev_state;
    enc_prev_state = pins;
#if UK_ENCODER_CHANNELS == 2
    enc_steps[0] = static_cast<int8_t>(enc_steps[0] + QUAD_DELTA[quad_index(prev, pins, UK_ENC_LEFT_A, UK_ENC_LEFT_B)]);
    enc_steps[1] = static_cast<int8_t>(enc_steps[1] + QUAD_DELTA[quad_index(prev, pins, UK_ENC_RIGHT_A, UK_ENC_RIGHT_B)]);
#else
    const uint8_t changed = static_cast<uint8_t>(prev ^ pins);
    if (changed & (1u << UK_ENC_LEFT_A)) enc_steps[0] = static_cast<int8_t>(enc_steps[0] + commanded_sign[0]);
    if (changed & (1u << UK_ENC_RIGHT_A)) enc_steps[1] = static_cast<int8_t>(enc_steps[1] + commanded_sign[1]);
#endif
}

// USART0 receive: into the RX ring, counting overruns when it is full.
ISR(USART_RX_vect_NAME) {
    const uint8_t status = UCSR0A;
    const uint8_t byte = UDR0;
    const uint8_t head = rx_head;
    const uint8_t next = static_cast<uint8_t>(head + 1u == UK_SERIAL_RX_BYTES ? 0 : head + 1u);
    if (next == rx_tail || (status & (1u << DOR0))) {
        if (rx_overruns != 0xFFFF) rx_overruns = static_cast<uint16_t>(rx_overruns + 1u);  // saturating
        if (next == rx_tail) return;
    }
    rx_buf[head] = byte;
    rx_head = next;
}

// USART0 data register empty: send the next byte of the TX ring.
ISR(USART_UDRE_vect_NAME) {
    const uint8_t tail = tx_tail;
    if (tail == tx_head) {
        UCSR0B &= static_cast<uint8_t>(~(1u << UDRIE0));
        return;
    }
    UDR0 = tx_buf[tail];
    tx_tail = static_cast<uint8_t>((tail + 1u) & (UK_SERIAL_TX_BYTES - 1u));
}

#endif  // __AVR__
