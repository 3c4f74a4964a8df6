// Cycle count of the whole control tick on the ATmega328P, run on simavr: the real core (Device,
// store, executor, controller) over a minimal HAL with RAM EEPROM and a RAM serial queue; Timer1
// at the CPU clock times the span the scope pin would be high. Output on the UART:
//   "tick cycles: mean M max X over N" for the running ticks, then the same for
//   the ticks of the STOP ramp that follows, and "last tick cycles: L" for the one that ends it;
//   then the ticks of a RATE-mode and of a PWM-mode DRIVE ("drive rate/pwm tick cycles").
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdio.h>

#include "avr_check.h"
#include "core/device.h"
#include "core/frame.h"
#include "core/proto.h"
#include "core/config.h"
#include "hal/hal.h"

namespace {

uint8_t ee[UK_EEPROM_BYTES];  // built with -DUK_EEPROM_BYTES=384 to fit the RAM
uint8_t rx[112];
uint16_t rx_len, rx_pos, rx_peek;  // rx_peek: next byte serial_peek() returns
bool tick_flag;
int32_t counts[2];
uint16_t t_start;
uint8_t state_at_start;
avr_check::Span running, stopping;  // the ticks that began in RUNNING, in STOPPING
avr_check::Span driving[2];         // the ticks that began in DRIVING, by drive mode
uint8_t drive_mode;                 // the mode of the DRIVE being timed
uint16_t last_tick;
uk::Device dev;

// Append one request frame to the receive queue.
void queue(uint8_t type, uint8_t seq, const uint8_t* p, uint8_t n) {
    uint8_t wire[uk::FRAME_MAX_WIRE];
    const uint8_t len = uk::encode_frame(type, seq, p, n, wire);
    if (rx_pos == rx_len) rx_pos = rx_len = rx_peek = 0;  // all read: start again at the front
    for (uint8_t i = 0; i < len; ++i) rx[rx_len++] = wire[i];
}

}  // namespace

namespace uk {
namespace hal {
void init() {}
bool take_tick(uint8_t* missed) {
    *missed = 0;
    const bool t = tick_flag;
    tick_flag = false;
    return t;
}
bool tick_near() { return tick_flag; }
void await_tick() {}
uint8_t tick_counts(int32_t out[2]) {
    out[0] = counts[0];
    out[1] = counts[1];
    return 0;
}
void motor_write(uint8_t, int16_t) {}
void driver_enable(bool) {}
void motor_driver(uint8_t) {}
void encoder_swap(bool) {}
void serial_begin(uint32_t) {}
int16_t serial_read() {
    if (rx_pos >= rx_len) return -1;
    rx_peek = static_cast<uint16_t>(rx_pos + 1u);
    return rx[rx_pos++];
}
int16_t serial_peek() { return rx_peek < rx_len ? rx[rx_peek++] : -1; }
bool serial_write(const uint8_t*, uint8_t) { return true; }
uint16_t serial_tx_free() { return 1000; }
uint16_t serial_rx_overruns() { return 0; }
void serial_hold(bool) {}
bool eeprom_ready() { return true; }
uint8_t eeprom_read(uint16_t a) { return ee[a % UK_EEPROM_BYTES]; }
void eeprom_write(uint16_t a, uint8_t v) { ee[a % UK_EEPROM_BYTES] = v; }
void watchdog_kick() {}
void scope_pin(bool high) {
    const uint16_t now = TCNT1;
    if (high) {
        PORTC |= 1u;  // the span, for a cycle profiler watching PC0 as on the real board
        t_start = now;
        state_at_start = dev.state();
    } else {
        PORTC &= static_cast<uint8_t>(~1u);
        const uint16_t d = static_cast<uint16_t>(now - t_start);
        const bool ends = dev.state() != state_at_start;
        if (state_at_start == static_cast<uint8_t>(proto::State::RUNNING)) running.add(d);
        if (state_at_start == static_cast<uint8_t>(proto::State::DRIVING))
            driving[drive_mode & 1u].add(d);
        if (state_at_start == static_cast<uint8_t>(proto::State::STOPPING)) {
            if (ends) {
                last_tick = d;
            } else {
                stopping.add(d);
            }
        }
    }
}
void led(bool) {}
uint8_t reset_cause() { return 1; }
}  // namespace hal
}  // namespace uk

// Run `ticks` control ticks with both encoders moving.
void run_ticks(uint16_t ticks) {
    for (uint16_t k = 0; k < ticks; ++k) {
        counts[0] += 5;
        counts[1] += 9;
        tick_flag = true;
        for (uint8_t i = 0; i < 4; ++i) dev.loop_once();
    }
}

// DRIVE (mode, left = right = value, hold 2 s) with `seq`, 100 ticks, then STOP with seq + 1 and
// ticks until the wheels are off.
void drive_for_100_ticks(uint8_t mode, int32_t value, uint8_t seq) {
    uint8_t p[uk::proto::msg::drive::LEN_MAX] = {mode};
    uk::store_u32(p + uk::proto::msg::drive::OFF_LEFT, static_cast<uint32_t>(value));
    uk::store_u32(p + uk::proto::msg::drive::OFF_RIGHT, static_cast<uint32_t>(value));
    uk::store_u16(p + uk::proto::msg::drive::OFF_HOLD_MS, 2000);
    drive_mode = mode;
    queue(static_cast<uint8_t>(uk::proto::MsgType::DRIVE), seq, p, sizeof p);
    run_ticks(100);
    queue(0x21, static_cast<uint8_t>(seq + 1u), nullptr, 0);  // STOP
    run_ticks(70);
}

// Boot, upload and run the circle, time 300 running ticks, stop, time the ramp; then a RATE and a
// PWM drive; print the figures.
int main() {
    avr_check::stdout_to_uart();
    TCCR1A = 0;
    TCCR1B = static_cast<uint8_t>(1u << CS10);
    for (uint16_t i = 0; i < sizeof ee; ++i) ee[i] = 0xFF;
    uk::Identity id = {1, 0, 0, 192};
    dev.boot(id);
    uint8_t hello[5] = {uk::proto::PROTOCOL_VERSION, 0, 0, 0, 0};
    uk::store_u32(hello + 1, uk::proto::SCHEMA_HASH);
    queue(0x01, 0, hello, 5);
    const uint8_t len = sizeof avr_check::CIRCLE_TABLE;
    uint8_t begin[6] = {len, 0, 0, 0, 0, 0};
    for (uint8_t i = 0; i < 4; ++i) begin[2 + i] = avr_check::CIRCLE_TABLE[len - 4 + i];
    queue(0x10, 1, begin, 6);
    queue(0x11, 2, avr_check::CIRCLE_TABLE, len);
    queue(0x12, 3, nullptr, 0);
    queue(0x20, 4, avr_check::CIRCLE_TABLE + len - 4, 4);
    for (uint16_t i = 0; i < 2000; ++i) dev.loop_once();
    for (uint16_t k = 0; k < 300; ++k) {
        counts[0] += 5;
        counts[1] += 9;
        tick_flag = true;
        for (uint8_t i = 0; i < 4; ++i) dev.loop_once();
    }
    const uint8_t stop_seq = 5;
    queue(0x21, stop_seq, nullptr, 0);  // STOP
    for (uint16_t k = 0; k < 400 && dev.state() != static_cast<uint8_t>(uk::proto::State::READY);
         ++k) {
        counts[0] += 5;
        counts[1] += 9;
        tick_flag = true;
        for (uint8_t i = 0; i < 4; ++i) dev.loop_once();
    }
    running.print("tick");
    stopping.print("stop ramp tick");
    printf("last tick cycles: %u (state %u)\r\n", last_tick, dev.state());
    drive_for_100_ticks(static_cast<uint8_t>(uk::proto::DriveMode::RATE), 6l << 16, 6);
    drive_for_100_ticks(static_cast<uint8_t>(uk::proto::DriveMode::PWM), 600, 8);
    driving[0].print("drive rate tick");
    driving[1].print("drive pwm tick");
    cli();
    sleep_mode();
    return 0;
}
