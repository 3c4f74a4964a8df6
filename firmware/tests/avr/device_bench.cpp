// Cycle count of the whole control tick on the ATmega328P, run on simavr: the real core (Device,
// store, executor, controller) over a minimal HAL with RAM EEPROM and a RAM serial queue; Timer1
// at the CPU clock times the span the scope pin would be high. Output on the UART:
//   "tick cycles: mean M max X over N" for the running ticks, then the same for
//   the ticks of the STOP ramp that follows, and "last tick cycles: L" for the one that ends it.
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
uint16_t last_tick;
uk::Device dev;

// Append one request frame to the receive queue.
void queue(uint8_t type, uint8_t seq, const uint8_t* p, uint8_t n) {
    uint8_t wire[uk::FRAME_MAX_WIRE];
    const uint8_t len = uk::encode_frame(type, seq, p, n, wire);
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
uint8_t tick_counts(int32_t out[2]) {
    out[0] = counts[0];
    out[1] = counts[1];
    return 0;
}
void motor_write(uint8_t, int16_t) {}
void driver_enable(bool) {}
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

// Boot, upload and run the circle, time 300 running ticks, stop, time the ramp; print the figures.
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
    uint8_t begin[6] = {54, 0, 0, 0, 0, 0};
    for (uint8_t i = 0; i < 4; ++i) begin[2 + i] = avr_check::CIRCLE_TABLE[50 + i];
    queue(0x10, 1, begin, 6);
    queue(0x11, 2, avr_check::CIRCLE_TABLE, 54);
    queue(0x12, 3, nullptr, 0);
    queue(0x20, 4, avr_check::CIRCLE_TABLE + 50, 4);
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
    cli();
    sleep_mode();
    return 0;
}
