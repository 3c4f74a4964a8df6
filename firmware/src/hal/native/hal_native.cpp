// Native HAL implementation (see hal_native.h). Guarded so the Arduino IDE, which compiles
// everything under src/, skips it on AVR.
#if !defined(__AVR__)

#include "hal_native.h"

#include <string.h>

#include <deque>

#include "../../core/config.h"
#include "../../core/motor_pins.h"
#include "../hal.h"

namespace uk {
namespace {

struct NativeState {
    std::deque<uint8_t> rx;
    size_t rx_peek = 0;  // index in rx of the next byte serial_peek() returns
    std::deque<uint8_t> tx;
    size_t tx_capacity = 128;
    uint16_t rx_overruns = 0;
    uint8_t ticks_pending = 0;
    int32_t counts[2] = {0, 0};
    int32_t latched[2] = {0, 0};
    int16_t motor[2] = {0, 0};
    bool driver = false;
    uint8_t driver_kind = 0;
    native::MotorPins pins[2] = {{false, false, 0}, {false, false, 0}};
    uint32_t baud = 0;  // 0: serial_begin() not called since the reset
    uint8_t enc_swap = 0;
    uint32_t scope_edges = 0;
    bool scope = false;
    uint8_t eeprom[UK_EEPROM_BYTES];
    uint32_t busy_polls = 0;
    uint32_t busy_left = 0;
    uint32_t writes = 0;
    int32_t cut_after = -1;
    bool torn = false;
    bool cut = false;
    uint8_t reset_cause = 1;
};

NativeState& st() {
    static NativeState s;
    return s;
}

}  // namespace

namespace native {

// See hal_native.h.
void reset_volatile() {
    NativeState& s = st();
    s.rx.clear();
    s.rx_peek = 0;
    s.tx.clear();
    s.tx_capacity = 128;
    s.rx_overruns = 0;
    s.ticks_pending = 0;
    s.counts[0] = s.counts[1] = 0;
    s.latched[0] = s.latched[1] = 0;
    s.motor[0] = s.motor[1] = 0;
    s.driver = false;
    s.driver_kind = 0;
    s.pins[0] = s.pins[1] = native::MotorPins{false, false, 0};
    s.baud = 0;
    s.enc_swap = 0;
    s.scope_edges = 0;
    s.scope = false;
    s.busy_left = 0;
    s.cut_after = -1;
    s.cut = false;
    s.reset_cause = 1;
}

// See hal_native.h.
void reset_all() {
    reset_volatile();
    memset(st().eeprom, 0xFF, sizeof st().eeprom);
    st().busy_polls = 0;
    st().writes = 0;
}

// See hal_native.h.
void rx_push(const uint8_t* data, size_t len) { st().rx.insert(st().rx.end(), data, data + len); }
size_t rx_pending() { return st().rx.size(); }

// See hal_native.h.
size_t tx_take(uint8_t* out, size_t max) {
    size_t n = 0;
    while (n < max && !st().tx.empty()) {
        out[n++] = st().tx.front();
        st().tx.pop_front();
    }
    return n;
}

// See hal_native.h.
void set_tx_capacity(size_t bytes) { st().tx_capacity = bytes; }

// See hal_native.h.
void tick(uint8_t n) {
    st().latched[0] = st().counts[0];
    st().latched[1] = st().counts[1];
    st().ticks_pending = static_cast<uint8_t>(st().ticks_pending + n);
}

// See hal_native.h.
void set_counts(uint8_t wheel, int32_t c) { st().counts[wheel & 1u] = c; }
int32_t counts(uint8_t wheel) { return st().counts[wheel & 1u]; }
int16_t motor(uint8_t wheel) { return st().motor[wheel & 1u]; }
bool driver_enabled() { return st().driver; }
uint8_t driver_kind() { return st().driver_kind; }
MotorPins pins(uint8_t wheel) { return st().pins[wheel & 1u]; }
uint32_t baud() { return st().baud; }
uint32_t scope_edges() { return st().scope_edges; }

// See hal_native.h.
uint8_t* eeprom() { return st().eeprom; }
size_t eeprom_size() { return sizeof st().eeprom; }
void set_eeprom_busy_polls(uint32_t polls) { st().busy_polls = polls; }
uint32_t eeprom_writes() { return st().writes; }

// See hal_native.h.
void set_power_cut_after(int32_t writes, bool torn) {
    st().cut_after = writes < 0 ? -1 : static_cast<int32_t>(st().writes) + writes;
    st().torn = torn;
    st().cut = false;
}
bool power_was_cut() { return st().cut; }
void set_reset_cause(uint8_t cause) { st().reset_cause = cause; }

}  // namespace native

namespace hal {

// See hal.h.
void init() {
    st().motor[0] = st().motor[1] = 0;
    st().driver = false;
}

// See hal.h.
bool take_tick(uint8_t* missed) {
    const uint8_t n = st().ticks_pending;
    st().ticks_pending = 0;
    *missed = n > 1 ? static_cast<uint8_t>(n - 1) : 0;
    return n != 0;
}

// See hal.h.
bool tick_near() { return st().ticks_pending != 0; }  // no timer: a waiting tick only

// See hal.h. No timer: a tick is either waiting or not near.
void await_tick() {}

// See hal.h.
uint8_t tick_counts(int32_t out[2]) {
    out[0] = st().latched[st().enc_swap];
    out[1] = st().latched[st().enc_swap ^ 1u];
    return 0;
}

// See hal.h.
void motor_write(uint8_t wheel, int16_t duty) {
    if (duty > static_cast<int16_t>(PWM_TOP)) duty = static_cast<int16_t>(PWM_TOP);
    if (duty < -static_cast<int16_t>(PWM_TOP)) duty = static_cast<int16_t>(-PWM_TOP);
    st().motor[wheel & 1u] = duty;
    const bool uses_in2 = driver_uses_in2(st().driver_kind);
    st().pins[wheel & 1u] =
        native::MotorPins{in1_level(duty), in2_level(uses_in2, duty), pwm_level(duty, PWM_TOP)};
}

// See hal.h.
void driver_enable(bool on) {
    if (!on) {
        motor_write(0, 0);
        motor_write(1, 0);
    }
    st().driver = on;
}

// See hal.h.
void motor_driver(uint8_t driver) {
    driver_enable(false);
    st().driver_kind = driver;
}

// See hal.h.
void serial_begin(uint32_t baud) { st().baud = baud; }

// See hal.h.
void encoder_swap(bool swap) { st().enc_swap = swap ? 1 : 0; }

// See hal.h.
int16_t serial_read() {
    if (st().rx.empty()) return -1;
    const uint8_t b = st().rx.front();
    st().rx.pop_front();
    st().rx_peek = 0;
    return b;
}

// See hal.h.
int16_t serial_peek() {
    if (st().rx_peek >= st().rx.size()) return -1;
    return st().rx[st().rx_peek++];
}

// See hal.h.
bool serial_write(const uint8_t* data, uint8_t n) {
    if (st().tx.size() + n > st().tx_capacity) return false;
    for (uint8_t i = 0; i < n; ++i) st().tx.push_back(data[i]);
    return true;
}

// See hal.h.
uint16_t serial_tx_free() {
    const size_t used = st().tx.size();
    const size_t cap = st().tx_capacity;
    const size_t free_bytes = used >= cap ? 0 : cap - used;
    return static_cast<uint16_t>(free_bytes > 0xFFFF ? 0xFFFF : free_bytes);
}

// See hal.h.
uint16_t serial_rx_overruns() { return st().rx_overruns; }

// See hal.h (no interrupts here).
void serial_hold(bool) {}

// See hal.h.
bool eeprom_ready() {
    if (st().busy_left == 0) return true;
    --st().busy_left;
    return false;
}

// See hal.h.
uint8_t eeprom_read(uint16_t addr) { return addr < UK_EEPROM_BYTES ? st().eeprom[addr] : 0xFF; }

// See hal.h.
void eeprom_write(uint16_t addr, uint8_t value) {
    NativeState& s = st();
    if (s.cut || addr >= UK_EEPROM_BYTES) return;
    if (s.cut_after >= 0 && s.writes >= static_cast<uint32_t>(s.cut_after)) {
        s.cut = true;  // power gone: this byte and every later one are not written
        if (s.torn) s.eeprom[addr] = static_cast<uint8_t>(value ^ 0x5A);
        return;
    }
    s.eeprom[addr] = value;
    ++s.writes;
    s.busy_left = s.busy_polls;
}

// See hal.h.
void watchdog_kick() {}

// See hal.h.
void scope_pin(bool high) {
    if (high && !st().scope) ++st().scope_edges;
    st().scope = high;
}

// See hal.h.
void led(bool) {}

// See hal.h.
uint8_t reset_cause() { return st().reset_cause; }

}  // namespace hal
}  // namespace uk

#endif  // !__AVR__
