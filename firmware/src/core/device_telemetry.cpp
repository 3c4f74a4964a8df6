// Device telemetry: the TELEMETRY of a tick (its flags taken in the tick, the frame formatted by
// the main loop right after it) and the queue of EVENTs.
#include "../hal/hal.h"
#include "config.h"
#include "device.h"
#include "device_util.h"
#include "fixed.h"
#include "proto.h"

namespace uk {
namespace {

using proto::MsgType;
namespace msg = proto::msg;
namespace telemetry_bit = proto::telemetry_bit;

// A wheel's TELEMETRY fields from its first one (the left wheel's fields, then the right's).
const uint8_t W_REF_COUNTS = 0;
const uint8_t W_MEAS_COUNTS =
    msg::telemetry::OFF_LEFT_MEAS_COUNTS - msg::telemetry::OFF_LEFT_REF_COUNTS;
const uint8_t W_REF_RATE =
    msg::telemetry::OFF_LEFT_REF_RATE_Q16 - msg::telemetry::OFF_LEFT_REF_COUNTS;
const uint8_t W_MEAS_RATE =
    msg::telemetry::OFF_LEFT_MEAS_RATE_Q16 - msg::telemetry::OFF_LEFT_REF_COUNTS;
const uint8_t W_PWM = msg::telemetry::OFF_LEFT_PWM - msg::telemetry::OFF_LEFT_REF_COUNTS;
static_assert(msg::telemetry::OFF_RIGHT_MEAS_COUNTS - msg::telemetry::OFF_RIGHT_REF_COUNTS ==
                      W_MEAS_COUNTS &&
                  msg::telemetry::OFF_RIGHT_REF_RATE_Q16 - msg::telemetry::OFF_RIGHT_REF_COUNTS ==
                      W_REF_RATE &&
                  msg::telemetry::OFF_RIGHT_MEAS_RATE_Q16 - msg::telemetry::OFF_RIGHT_REF_COUNTS ==
                      W_MEAS_RATE &&
                  msg::telemetry::OFF_RIGHT_PWM - msg::telemetry::OFF_RIGHT_REF_COUNTS == W_PWM,
              "TELEMETRY: both wheels' fields in the same order");

// Wire bytes of a TELEMETRY and of an EVENT frame (COBS byte, delimiter, type, seq, CRC-16).
const uint8_t TELEMETRY_WIRE = msg::telemetry::LEN_MAX + 6;
const uint8_t EVENT_WIRE = msg::event::LEN_MAX + 6;
// The longest reply, INFO (ACK, NAK, STATUS and PARAM_VALUE are shorter).
const uint8_t REPLY_WIRE_MAX = msg::info::LEN_MAX + 6;
static_assert(msg::status::LEN_MAX <= msg::info::LEN_MAX &&
                  msg::param_value::LEN_MAX <= msg::info::LEN_MAX &&
                  msg::nak::LEN_MAX <= msg::info::LEN_MAX,
              "INFO: the longest reply");
static_assert(TELEMETRY_WIRE + EVENT_WIRE + REPLY_WIRE_MAX <= SERIAL_TX_FREE_MIN,
              "TX ring: a reply and an EVENT fit beside the TELEMETRY room");
// 115200 baud 8N1: 11,520 bytes/s. The ring empties a TELEMETRY's room well within a tick, so
// that with the room kept free every TELEMETRY fits.
static_assert(TELEMETRY_WIRE * 100000u / 11520u < CONTROL_PERIOD_US / 10u, "TELEMETRY per tick");

// Bits 32..63 as int32: the integer counts of a 2^-32 count position.
inline int32_t counts_of(const U64& p) { return static_cast<int32_t>(p.hi); }

}  // namespace

// At boot: no TELEMETRY due, no EVENT queued, async seq 0.
void Device::telemetry_reset() {
    tel_.async_seq = 0;
    tel_.event_count = 0;
    tel_.due = false;
}

// In a tick of a run: the TELEMETRY flags of the tick, and whether it reports (every
// telemetry_divider ticks, and always on `last_tick`).
void Device::schedule_telemetry(bool last_tick) {
    const WheelRun* const wheel = run_.wheel;
    uint8_t flags =
        static_cast<uint8_t>((wheel[0].ctl.sat_dir != 0 ? telemetry_bit::SAT_LEFT : 0u) |
                             (wheel[1].ctl.sat_dir != 0 ? telemetry_bit::SAT_RIGHT : 0u));
    if (run_.table_end) flags |= telemetry_bit::TABLE_END;
    bool send = last_tick;
    const uint8_t divider = static_cast<uint8_t>(params_.get(proto::param::TELEMETRY_DIVIDER));
    if (divider != 0 && --tel_.countdown == 0) {
        tel_.countdown = divider;
        send = true;
    }
    if (send) {
        tel_.flags = flags;
        tel_.due = true;
    }
}

// Room in the TX ring for a frame of `wire_len` bytes other than TELEMETRY: one TELEMETRY's room
// stays free (TELEMETRY has the first claim on the line) and a reply also leaves room for an
// EVENT while one waits (so that replies to a flood of requests never hold events back).
bool Device::tx_room(uint8_t wire_len, bool reply) const {
    uint16_t need = static_cast<uint16_t>(wire_len + TELEMETRY_WIRE);
    if (reply && tel_.event_count != 0) need = static_cast<uint16_t>(need + EVENT_WIRE);
    return hal::serial_tx_free() >= need;
}

// TELEMETRY of this tick, skipped (and flagged in the next one) when the TX ring is too full:
// never while tx_room keeps its room (TELEMETRY frames are a tick apart, which drains it).
void Device::send_telemetry(uint8_t flags) {
    uint8_t p[msg::telemetry::LEN_MAX];
    if (tel_.dropped) flags |= telemetry_bit::TX_DROPPED;
    store_u32(p + msg::telemetry::OFF_TICK, run_.tick);
    p[msg::telemetry::OFF_STATE] = state_;
    p[msg::telemetry::OFF_FLAGS] = flags;
    const uint8_t base[2] = {msg::telemetry::OFF_LEFT_REF_COUNTS,
                             msg::telemetry::OFF_RIGHT_REF_COUNTS};
    const bool measured_only = open_loop();  // open loop: no reference, the measured counts
    for (uint8_t w = 0; w < 2; ++w) {
        uint8_t* q = p + base[w];
        const WheelRun& s = run_.wheel[w];
        const int32_t ref = measured_only ? s.in.meas_counts : counts_of(exec_.raw_position(w));
        store_u32(q + W_REF_COUNTS, static_cast<uint32_t>(ref));
        store_u32(q + W_MEAS_COUNTS, static_cast<uint32_t>(s.in.meas_counts));
        store_u32(q + W_REF_RATE, static_cast<uint32_t>(s.in.ref_rate_q16));
        store_u32(q + W_MEAS_RATE, static_cast<uint32_t>(s.in.meas_rate_q16));
        store_u16(q + W_PWM, static_cast<uint16_t>(s.pwm));
    }
    uint8_t wire[FRAME_MAX_WIRE];
    const uint8_t n = encode_frame(v(MsgType::TELEMETRY), tel_.async_seq, p, sizeof p, wire);
    if (hal::serial_tx_free() < n) {
        tel_.dropped = true;
        return;
    }
    ++tel_.async_seq;
    tel_.dropped = false;
    hal::serial_write(wire, n);
}

// Queue an EVENT stamped with the current run tick (state and faults are taken when it is
// sent); drops it if the queue is full.
void Device::queue_event(uint8_t code, int32_t detail) {
    if (tel_.event_count == EVENT_SLOTS) return;
    Event& e = tel_.events[tel_.event_count];
    e.code = code;
    e.detail = detail;
    e.tick = run_.tick;
    ++tel_.event_count;
}

// Send queued EVENTs while the TX ring has room (tx_room); after each one, yield to a tick that
// is near (the first one always goes: at boot, EVENT BOOT leaves before any reply).
void Device::flush_events() {
    while (tel_.event_count != 0 && tx_room(EVENT_WIRE, false)) {
        uint8_t p[msg::event::LEN_MAX];
        p[msg::event::OFF_CODE] = tel_.events[0].code;
        p[msg::event::OFF_STATE] = state_;
        store_u16(p + msg::event::OFF_FAULT_BITS, faults_);
        store_u32(p + msg::event::OFF_TICK, tel_.events[0].tick);
        store_u32(p + msg::event::OFF_DETAIL, static_cast<uint32_t>(tel_.events[0].detail));
        uint8_t wire[FRAME_MAX_WIRE];
        const uint8_t n = encode_frame(v(MsgType::EVENT), tel_.async_seq++, p, sizeof p, wire);
        hal::serial_write(wire, n);
        for (uint8_t i = 1; i < tel_.event_count; ++i) tel_.events[i - 1] = tel_.events[i];
        --tel_.event_count;
        if (hal::tick_near()) return;
    }
}

}  // namespace uk
