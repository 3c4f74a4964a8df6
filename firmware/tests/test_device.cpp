// Device tests through the native HAL: handshake and sessions, sequence rules (new, duplicate,
// gap), pipelined uploads, RUN to the end of the table on a simulated motor, STOP ramp, ESTOP
// (also behind a request that waits on the EEPROM, and the ESTOP watch's frame rules), stall,
// link timeout, tick overrun, parameters and their persistence.
#include <math.h>
#include <string.h>

#include <utility>
#include <vector>

#include "check.h"
#include "core/crc.h"
#include "core/device.h"
#include "core/fixed.h"
#include "core/proto.h"
#include "hal/hal.h"
#include "hal/native/hal_native.h"
#include "device_harness.h"
#include "table_builder.h"

using namespace uk;
using namespace test;
using proto::MsgType;

TEST(device_boot_motors_off_and_boot_event) {
    Bench b;
    b.boot(true);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::IDLE));
    CHECK_EQ(native::motor(0), 0);
    CHECK(!native::driver_enabled());
    CHECK_EQ(b.boot_events_before_tick, 1);  // EVENT BOOT goes out at once
    CHECK_EQ(b.events(proto::Event::BOOT), 1);
    // It is preceded by a lone 0x00 that ends any half frame in the host's receiver.
    native::reset_volatile();
    hal::init();
    Identity id = {static_cast<uint8_t>(proto::Board::NATIVE), 0, 0, 192};
    b.dev.boot(id);
    b.dev.loop_once();
    uint8_t first[2] = {0xAA, 0xAA};
    CHECK_EQ(native::tx_take(first, 2), 2);
    CHECK_EQ(first[0], 0);
    CHECK(first[1] != 0);
    CHECK(!(b.dev.fault_bits() & proto::fault_bit::PARAMS_CORRUPT));  // blank EEPROM: defaults
    CHECK_EQ(b.dev.params().get(proto::param::KP), proto::PARAM_DEFAULT[0]);
}

TEST(device_sessions_and_handshake) {
    Bench b;
    b.boot(true);
    Reply r = b.ask(MsgType::UPLOAD_BEGIN, {10, 0, 0, 0, 0, 0});
    CHECK_EQ(r.type, 0x41);
    CHECK_EQ(r.payload[0], err(proto::Error::NO_SESSION));
    CHECK_EQ(b.ask(MsgType::PING).type, 0x40);
    CHECK_EQ(b.ask(MsgType::STATUS_GET).type, 0x43);
    std::vector<uint8_t> bad(5, 0);
    bad[0] = proto::PROTOCOL_VERSION;
    r = b.ask(MsgType::HELLO, bad);
    CHECK_EQ(r.type, 0x42);
    CHECK_EQ(r.payload[proto::msg::info::OFF_SESSION_OK], 0);
    r = b.ask(MsgType::PARAM_GET, {1});
    CHECK_EQ(r.type, 0x41);
    CHECK_EQ(r.payload[0], err(proto::Error::SCHEMA_MISMATCH));
    r = b.hello();
    CHECK_EQ(r.type, 0x42);
    CHECK_EQ(r.payload.size(), proto::msg::info::LEN_MAX);
    CHECK_EQ(r.payload[proto::msg::info::OFF_SESSION_OK], 1);
    CHECK_EQ(proto::get_u32(&r.payload[proto::msg::info::OFF_SCHEMA_HASH]), proto::SCHEMA_HASH);
    CHECK_EQ(proto::get_u32(&r.payload[proto::msg::info::OFF_CONTROL_PERIOD_US]), 10000);
    CHECK_EQ(proto::get_u16(&r.payload[proto::msg::info::OFF_TABLE_CAPACITY_BYTES]),
             MAX_TABLE_BYTES);
    CHECK_EQ(proto::get_u16(&r.payload[proto::msg::info::OFF_RX_WINDOW_BYTES]), 192);
    CHECK_EQ(r.payload[proto::msg::info::OFF_PARAM_COUNT], proto::PARAM_COUNT);
    CHECK_EQ(b.ask(MsgType::PARAM_GET, {1}).type, 0x44);
}

TEST(device_sequence_rules) {
    Bench b;
    b.boot(true);
    b.seq = 250;
    b.hello();                                  // next_seq = 251
    CHECK_EQ(b.ask(MsgType::PING).type, 0x40);  // 251
    // A gap: seq 254 while 252 is expected -> one SEQ_GAP NAK naming 252, then silence.
    b.send_seq(MsgType::PING, 254);
    b.send_seq(MsgType::PING, 255);
    b.pump(4);
    int gaps = 0;
    for (const Reply& r : b.got)
        gaps += r.type == 0x41 && r.payload[0] == err(proto::Error::SEQ_GAP) && r.payload[1] == 252;
    CHECK_EQ(gaps, 1);
    // In-order requests across the wrap 255 -> 0.
    for (int i = 0; i < 6; ++i) CHECK_EQ(b.ask(MsgType::PING).type, 0x40);
    CHECK_EQ(b.seq, 2);
    // A duplicate PARAM_SET is answered with the current value, not executed again.
    std::vector<uint8_t> set(5);
    set[0] = proto::param::TELEMETRY_DIVIDER;
    store_u32(&set[1], 5);
    Reply r = b.ask(MsgType::PARAM_SET, set);
    CHECK_EQ(r.type, 0x44);
    CHECK_EQ(proto::get_u32(&r.payload[1]), 5);
    const size_t before = b.got.size();
    b.send_seq(MsgType::PARAM_SET, static_cast<uint8_t>(b.seq - 1), set);
    b.pump(100);
    CHECK(b.got.size() == before + 1 && b.got.back().type == 0x44 &&
          b.got.back().seq == static_cast<uint8_t>(b.seq - 1));
    // An error NAK is remembered and repeated for its duplicate.
    r = b.ask(MsgType::PARAM_GET, {99});
    CHECK_EQ(r.payload[0], err(proto::Error::BAD_PARAM_ID));
    r = b.ask(MsgType::UPLOAD_COMMIT);
    CHECK_EQ(r.payload[0], err(proto::Error::ILLEGAL_STATE));
    b.send_seq(MsgType::UPLOAD_COMMIT, static_cast<uint8_t>(b.seq - 1));
    b.pump(4);
    CHECK(b.got.back().type == 0x41 && b.got.back().payload[0] == err(proto::Error::ILLEGAL_STATE));
    // Unknown type and bad length.
    CHECK_EQ(b.ask(static_cast<MsgType>(0x3E)).payload[0], err(proto::Error::UNKNOWN_MESSAGE));
    CHECK_EQ(b.ask(MsgType::PARAM_GET, {1, 2}).payload[0], err(proto::Error::BAD_LENGTH));
    // Each request's own limits (one byte too many or too few), here in IDLE where they are legal.
    const MsgType legal_in_idle[] = {MsgType::PING,         MsgType::STATUS_GET,
                                     MsgType::UPLOAD_BEGIN, MsgType::PARAM_GET,
                                     MsgType::PARAM_SET,    MsgType::PARAM_DEFAULTS};
    const uint8_t len_max[] = {0,
                               0,
                               proto::msg::upload_begin::LEN_MAX,
                               proto::msg::param_get::LEN_MAX,
                               proto::msg::param_set::LEN_MAX,
                               0};
    for (int i = 0; i < 6; ++i) {
        const std::vector<uint8_t> more(len_max[i] + 1u, 1);
        CHECK_EQ(b.ask(legal_in_idle[i], more).payload[0], err(proto::Error::BAD_LENGTH));
        if (len_max[i] == 0) continue;
        const std::vector<uint8_t> fewer(len_max[i] - 1u, 1);
        CHECK_EQ(b.ask(legal_in_idle[i], fewer).payload[0], err(proto::Error::BAD_LENGTH));
    }
}

TEST(device_pipelined_upload_status_and_refusals) {
    Bench b;
    b.boot(true);
    b.hello();
    const std::vector<uint8_t> t = cruise_table(100);
    CHECK(b.upload(t));
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::READY));
    Reply s = b.ask(MsgType::STATUS_GET);
    CHECK_EQ(proto::get_u16(&s.payload[proto::msg::status::OFF_TABLE_LEN]), t.size());
    CHECK_EQ(proto::get_u32(&s.payload[proto::msg::status::OFF_TABLE_CRC32]), crc_field(t));
    // A refused UPLOAD_BEGIN (too large) leaves READY and the old table.
    Reply r = b.ask(MsgType::UPLOAD_BEGIN, {0xFF, 0x7F, 0, 0, 0, 0});
    CHECK_EQ(r.payload[0], err(proto::Error::TOO_LARGE));
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::READY));
    // Data beyond total_len: OVERFLOW, the staged bytes are dropped.
    CHECK_EQ(b.ask(MsgType::UPLOAD_BEGIN, {2, 0, 0, 0, 0, 0}).type, 0x40);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::RECEIVING));
    CHECK_EQ(b.ask(MsgType::UPLOAD_DATA, {1, 2, 3}).payload[0], err(proto::Error::OVERFLOW));
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::READY));
    CHECK_EQ(b.dev.store().table_crc32(), crc_field(t));
    // Slow EEPROM (every byte busy for 30 polls): the pipelined upload still completes.
    native::set_eeprom_busy_polls(30);
    const std::vector<uint8_t> t2 = long_table(300);
    CHECK(b.upload(t2));
    native::set_eeprom_busy_polls(0);
    CHECK_EQ(b.dev.store().table_crc32(), crc_field(t2));
}

TEST(device_run_to_end_of_table_tracks_the_reference) {
    Bench b;
    b.boot(true);
    b.hello();
    const std::vector<uint8_t> t = cruise_table(200);
    CHECK(b.upload(t));
    CHECK_EQ(b.ask(MsgType::RUN, crc_payload(crc_field(t) ^ 1)).payload[0],
             err(proto::Error::TABLE_MISMATCH));
    CHECK_EQ(b.ask(MsgType::RUN, crc_payload(crc_field(t))).type, 0x40);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::RUNNING));
    CHECK_EQ(b.events(proto::Event::RUN_STARTED), 1);
    b.tick(199);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::RUNNING));
    b.tick(3);
    CHECK_EQ(b.events(proto::Event::TABLE_DONE), 1);
    CHECK_EQ(b.events(proto::Event::STOPPED), 1);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::READY));
    CHECK_EQ(native::motor(0), 0);
    CHECK_EQ(native::motor(1), 0);
    // Telemetry: one per tick, the reference travel is 2 x 199 = 398 counts, the wheels within 3.
    int telemetry = 0;
    int32_t last_ref = 0, last_meas = 0, error_150 = 0;
    for (const Reply& r : b.got) {
        if (r.type != 0x80) continue;
        ++telemetry;
        last_ref = proto::get_i32(&r.payload[proto::msg::telemetry::OFF_LEFT_REF_COUNTS]);
        last_meas = proto::get_i32(&r.payload[proto::msg::telemetry::OFF_LEFT_MEAS_COUNTS]);
        if (proto::get_u32(&r.payload[proto::msg::telemetry::OFF_TICK]) == 150)
            error_150 = last_ref - last_meas;
    }
    CHECK(telemetry >= 200);
    CHECK_EQ(last_ref, 398);
    // The bench motor's dead band is 60 PWM, the compensation 80: the 20 PWM surplus is balanced by
    // a steady position lead of 20 / (ki + kx) = 20 / 2.5 = 8 counts (+-1 count of quantisation).
    CHECK(error_150 >= -9 && error_150 <= -7);
    // At the end the wheel is 8 counts ahead and still coasting down (at most rate x tau = 10).
    CHECK(last_meas >= 398 + 7 && last_meas <= 398 + 8 + 10);
    CHECK_EQ(proto::get_u32(&b.ask(MsgType::STATUS_GET).payload[proto::msg::status::OFF_RUN_TICK]),
             b.dev.run_tick());
}

TEST(device_stop_ramps_down_and_estop_is_immediate) {
    Bench b;
    b.boot(true);
    b.hello();
    const std::vector<uint8_t> t = cruise_table(1000);
    CHECK(b.upload(t));
    b.ask(MsgType::RUN, crc_payload(crc_field(t)));
    b.tick(50);
    CHECK(native::motor(0) > 0);
    CHECK_EQ(b.ask(MsgType::STOP).type, 0x40);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::STOPPING));
    // stop_ramp 0.5 count/tick per tick from 2 counts/tick: four ticks to zero.
    b.tick(4);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::READY));
    CHECK_EQ(b.events(proto::Event::STOPPED), 1);
    CHECK_EQ(native::motor(0), 0);
    // ESTOP while running: motors off in the same loop pass, before any tick.
    b.ask(MsgType::RUN, crc_payload(crc_field(t)));
    b.tick(20);
    CHECK(native::motor(1) != 0);
    b.send(MsgType::ESTOP);
    b.pump(1);
    CHECK_EQ(native::motor(0), 0);
    CHECK_EQ(native::motor(1), 0);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::FAULT));
    CHECK(b.dev.fault_bits() & proto::fault_bit::ESTOP);
    CHECK_EQ(b.events(proto::Event::FAULT_RAISED), 1);
    CHECK_EQ(b.ask(MsgType::RUN, crc_payload(crc_field(t))).payload[0],
             err(proto::Error::FAULT_ACTIVE));
    // The ESTOP is latched: CLEAR_FAULT is refused, only ESTOP_CLEAR releases it.
    CHECK_EQ(b.ask(MsgType::CLEAR_FAULT).payload[0], err(proto::Error::FAULT_ACTIVE));
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::FAULT));
    CHECK_EQ(b.ask(MsgType::ESTOP_CLEAR).type, 0x40);
    CHECK_EQ(b.events(proto::Event::ESTOP_CLEARED), 1);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::READY));
    CHECK_EQ(b.dev.fault_bits(), 0);
    // ESTOP before any HELLO is honoured too.
    b.boot(false);
    b.send_seq(MsgType::ESTOP, 77);
    b.pump(2);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::FAULT));
}

TEST(device_stall_link_timeout_and_overrun_faults) {
    Bench b;
    b.boot(true);
    b.hello();
    const std::vector<uint8_t> t = cruise_table(1000);
    CHECK(b.upload(t));
    // Stall: the wheels do not turn; PWM climbs past stall_pwm and stays there for 500 ms.
    b.plant = false;
    b.ask(MsgType::RUN, crc_payload(crc_field(t)));
    int ticks = 0, first_high = -1;
    while (b.state() == static_cast<uint8_t>(proto::State::RUNNING) && ticks < 1000) {
        b.tick();
        ++ticks;
        if (first_high < 0 && b.dev.pwm(0) >= 700) first_high = ticks;
    }
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::FAULT));
    CHECK(b.dev.fault_bits() & (proto::fault_bit::STALL_LEFT | proto::fault_bit::STALL_RIGHT));
    // stall_time_ms 500 = 50 ticks at or above stall_pwm 700 without a count.
    CHECK(first_high > 0);
    CHECK_EQ(ticks - first_high, 49);
    CHECK_EQ(native::motor(0), 0);
    b.ask(MsgType::CLEAR_FAULT);
    b.plant = true;
    // Link timeout 100 ms: no frames during the run. The RUN frame came in up to a tick before
    // the first tick, so only after 11 ticks have 100 ms surely passed: fault on the 11th.
    std::vector<uint8_t> set(5);
    set[0] = proto::param::LINK_TIMEOUT_MS;
    store_u32(&set[1], 100);
    CHECK_EQ(b.ask(MsgType::PARAM_SET, set).type, 0x44);
    b.ask(MsgType::RUN, crc_payload(crc_field(t)));
    b.tick(10);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::RUNNING));
    b.tick(1);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::FAULT));
    CHECK(b.dev.fault_bits() & proto::fault_bit::LINK_TIMEOUT);
    b.ask(MsgType::CLEAR_FAULT);
    // PINGs keep it alive.
    b.ask(MsgType::RUN, crc_payload(crc_field(t)));
    for (int i = 0; i < 30; ++i) {
        b.tick(3);
        b.ask(MsgType::PING);
    }
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::RUNNING));
    // Two ticks due at once while running: TICK_OVERRUN.
    native::tick(2);
    b.pump(2);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::FAULT));
    CHECK(b.dev.fault_bits() & proto::fault_bit::TICK_OVERRUN);
}

TEST(device_params_persist_and_are_checked) {
    Bench b;
    b.boot(true);
    b.hello();
    std::vector<uint8_t> set(5);
    set[0] = proto::param::KP;
    store_u32(&set[1], 3 << 16);
    CHECK_EQ(proto::get_u32(&b.ask(MsgType::PARAM_SET, set).payload[1]), 3u << 16);
    store_u32(&set[1], 0x7FFFFFFF);
    CHECK_EQ(b.ask(MsgType::PARAM_SET, set).payload[0], err(proto::Error::OUT_OF_RANGE));
    set[0] = 0;
    CHECK_EQ(b.ask(MsgType::PARAM_SET, set).payload[0], err(proto::Error::BAD_PARAM_ID));
    for (uint8_t i = 0; i < proto::PARAM_COUNT; ++i) CHECK_EQ(proto::PARAM_ID[i], i + 1);
    b.boot(false);
    CHECK(!(b.dev.fault_bits() & proto::fault_bit::PARAMS_CORRUPT));
    CHECK_EQ(b.dev.params().get(proto::param::KP), 3 << 16);
    // A block that is present (magic found) but fails its CRC: defaults and PARAMS_CORRUPT.
    native::eeprom()[5] ^= 0x01;
    b.boot(false);
    CHECK(b.dev.fault_bits() & proto::fault_bit::PARAMS_CORRUPT);
    CHECK_EQ(b.dev.params().get(proto::param::KP), proto::PARAM_DEFAULT[0]);
    native::eeprom()[5] ^= 0x01;
    b.boot(false);
    CHECK(!(b.dev.fault_bits() & proto::fault_bit::PARAMS_CORRUPT));
    b.hello();
    CHECK_EQ(b.ask(MsgType::PARAM_DEFAULTS).type, 0x40);
    CHECK_EQ(b.dev.params().get(proto::param::KP), proto::PARAM_DEFAULT[0]);
}

namespace {

// Wire bytes of one frame.
std::vector<uint8_t> wire(MsgType t, uint8_t seq, const std::vector<uint8_t>& payload = {}) {
    uint8_t w[FRAME_MAX_WIRE];
    const uint8_t n = encode_frame(static_cast<uint8_t>(t), seq, payload.data(),
                                   static_cast<uint8_t>(payload.size()), w);
    return std::vector<uint8_t>(w, w + n);
}

// Queue bytes on the device's serial input.
void push(const std::vector<uint8_t>& bytes) { native::rx_push(bytes.data(), bytes.size()); }

// The replies (not async messages) received from index `from` on, as (type, seq) pairs.
std::vector<std::pair<uint8_t, uint8_t>> replies_from(const Bench& b, size_t from) {
    std::vector<std::pair<uint8_t, uint8_t>> out;
    for (size_t i = from; i < b.got.size(); ++i) {
        if (b.got[i].type < 0x80) out.push_back(std::make_pair(b.got[i].type, b.got[i].seq));
    }
    return out;
}

// A fresh session with table `t` stored and the upload of `t2` begun.
void store_and_begin(Bench& b, const std::vector<uint8_t>& t, const std::vector<uint8_t>& t2) {
    b.boot(true);
    b.hello();
    CHECK(b.upload(t));
    std::vector<uint8_t> begin(6);
    store_u16(&begin[0], static_cast<uint16_t>(t2.size()));
    store_u32(&begin[2], crc_field(t2));
    CHECK_EQ(b.ask(MsgType::UPLOAD_BEGIN, begin).type, 0x40);
}

}  // namespace

TEST(estop_watch_matches_the_parser_rules) {
    EstopWatch w;
    w.push(0);
    // The CRC residue of a body followed by its own little-endian CRC is 0.
    const uint8_t body[] = {0x22, 9};
    const uint16_t crc = crc16(body, 2);
    const uint8_t whole[] = {0x22, 9, static_cast<uint8_t>(crc), static_cast<uint8_t>(crc >> 8)};
    CHECK_EQ(crc16(whole, 4), 0);
    CHECK_EQ(crc16_update(0x3078, 0), CRC16_INIT);
    // An ESTOP with any seq or payload counts; the last byte, the delimiter, says so.
    const std::vector<std::vector<uint8_t>> payloads = {
        {}, {0}, {1, 0, 2}, std::vector<uint8_t>(58, 0)};
    for (const std::vector<uint8_t>& p : payloads) {
        const std::vector<uint8_t> f = wire(MsgType::ESTOP, 0, p);
        for (size_t i = 0; i + 1 < f.size(); ++i) CHECK(!w.push(f[i]));
        CHECK(w.push(0));
    }
    // Not an ESTOP: another type, a bad CRC, an empty frame, a truncated COBS block.
    std::vector<uint8_t> bad = wire(MsgType::PING, 0);
    bad.push_back(0);
    std::vector<uint8_t> flipped = wire(MsgType::ESTOP, 3);
    flipped[2] ^= 0x40;
    bad.insert(bad.end(), flipped.begin(), flipped.end());
    const uint8_t cut[] = {0x05, 0x22, 0x01, 0x00};  // code 5 promises four bytes, two follow
    bad.insert(bad.end(), cut, cut + sizeof cut);
    for (uint8_t b : bad) CHECK(!w.push(b));
}

TEST(device_estop_behind_a_waiting_upload_acts_at_once) {
    Bench b;
    const std::vector<uint8_t> t = cruise_table(100);
    const std::vector<uint8_t> t2 = long_table(300);
    store_and_begin(b, t, t2);
    // Slow EEPROM: the chunk's 58 bytes take 58 x 50 loop passes.
    native::set_eeprom_busy_polls(50);
    const size_t first = b.got.size();
    const uint8_t s = b.seq;
    b.seq = static_cast<uint8_t>(s + 3);
    push(wire(MsgType::UPLOAD_DATA, s, std::vector<uint8_t>(t2.begin(), t2.begin() + 58)));
    // Behind the chunk: garbage, an ESTOP with a bad CRC, a half frame cut by a delimiter.
    push({0x13, 0x37, 0xFF, 0xFF, 0x00, 0x22, 0x01, 0x00});
    std::vector<uint8_t> broken = wire(MsgType::ESTOP, s);
    broken[3] ^= 0x01;
    CHECK(broken[3] != 0);
    push(broken);
    push({0x04, 0x22, 0x00});
    b.pump(20);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::RECEIVING));
    CHECK_EQ(b.dev.fault_bits(), 0);
    CHECK(replies_from(b, first).empty());  // the chunk is still being written
    // A valid ESTOP and a PING behind all that: the ESTOP acts on the next pass.
    push(wire(MsgType::ESTOP, static_cast<uint8_t>(s + 1)));
    push(wire(MsgType::PING, static_cast<uint8_t>(s + 2)));
    b.pump(1);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::FAULT));
    CHECK(b.dev.fault_bits() & proto::fault_bit::ESTOP);
    CHECK_EQ(native::motor(0), 0);
    CHECK(!native::driver_enabled());
    CHECK(replies_from(b, first).empty());
    CHECK(native::rx_pending() > 0);  // nothing was taken from the ring
    // Once the chunk is written, everything behind it is parsed in order and answered.
    for (int pass = 0; pass < 10000 && replies_from(b, first).size() < 3; ++pass) b.pump(1);
    const std::vector<std::pair<uint8_t, uint8_t>> r = replies_from(b, first);
    CHECK_EQ(r.size(), 3);
    if (r.size() == 3) {
        CHECK_EQ(r[0].first, 0x40);  // the chunk: written
        CHECK_EQ(r[0].second, s);
        CHECK_EQ(r[1].first, 0x40);  // the ESTOP: its normal ACK
        CHECK_EQ(r[1].second, static_cast<uint8_t>(s + 1));
        CHECK_EQ(r[2].first, 0x40);  // the PING
        CHECK_EQ(r[2].second, static_cast<uint8_t>(s + 2));
    }
    CHECK_EQ(b.events(proto::Event::FAULT_RAISED), 1);  // the second sight raises nothing
    Reply st = b.ask(MsgType::STATUS_GET);
    CHECK_EQ(proto::get_u16(&st.payload[proto::msg::status::OFF_RX_BAD_CRC]), 1);
    CHECK_EQ(proto::get_u32(&st.payload[proto::msg::status::OFF_TABLE_CRC32]), crc_field(t));
    native::set_eeprom_busy_polls(0);
    CHECK_EQ(b.ask(MsgType::ESTOP_CLEAR).type, 0x40);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::READY));
    CHECK_EQ(b.dev.store().table_crc32(), crc_field(t));
}

TEST(device_estop_during_a_commit_lets_the_commit_finish) {
    Bench b;
    const std::vector<uint8_t> t = cruise_table(100);
    const std::vector<uint8_t> t2 = long_table(300);
    store_and_begin(b, t, t2);
    for (size_t off = 0; off < t2.size(); off += 58) {
        const size_t len = t2.size() - off < 58 ? t2.size() - off : 58;
        CHECK_EQ(b.ask(MsgType::UPLOAD_DATA,
                       std::vector<uint8_t>(t2.begin() + off, t2.begin() + off + len))
                     .type,
                 0x40);
    }
    // The slot record's 12 bytes take 12 x 50 passes; an ESTOP behind the COMMIT acts at once.
    native::set_eeprom_busy_polls(50);
    const size_t first = b.got.size();
    const uint8_t s = b.seq;
    b.seq = static_cast<uint8_t>(s + 2);
    push(wire(MsgType::UPLOAD_COMMIT, s));
    b.pump(3);
    push(wire(MsgType::ESTOP, static_cast<uint8_t>(s + 1)));
    b.pump(1);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::FAULT));
    CHECK(replies_from(b, first).empty());
    for (int pass = 0; pass < 10000 && replies_from(b, first).size() < 2; ++pass) b.pump(1);
    const std::vector<std::pair<uint8_t, uint8_t>> r = replies_from(b, first);
    CHECK_EQ(r.size(), 2);
    if (r.size() == 2) {
        CHECK_EQ(r[0].first, 0x40);  // the commit completed: the new table is stored
        CHECK_EQ(r[1].first, 0x40);
    }
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::FAULT));
    CHECK_EQ(b.dev.store().table_crc32(), crc_field(t2));
    native::set_eeprom_busy_polls(0);
    b.boot(false);  // the slot switch is in EEPROM too
    CHECK_EQ(b.dev.store().table_crc32(), crc_field(t2));
}

namespace {

// The detail of the last EVENT with `code` (0 if none).
int32_t last_event_detail(const Bench& b, proto::Event code) {
    int32_t detail = 0;
    for (const Reply& r : b.got) {
        if (r.type == 0x81 && r.payload[0] == static_cast<uint8_t>(code)) {
            detail = proto::get_i32(&r.payload[proto::msg::event::OFF_DETAIL]);
        }
    }
    return detail;
}

}  // namespace

TEST(device_drops_a_quiet_upload_and_keeps_the_stored_table) {
    const uint32_t timeout_ticks = proto::UPLOAD_IDLE_TIMEOUT_MS / TICK_MS;
    Bench b;
    const std::vector<uint8_t> t = cruise_table(100);
    const std::vector<uint8_t> t2 = long_table(300);
    store_and_begin(b, t, t2);
    std::vector<uint8_t> chunk(t2.begin(), t2.begin() + 58);
    CHECK_EQ(b.ask(MsgType::UPLOAD_DATA, chunk).type, 0x40);
    // PING and STATUS_GET do not keep an upload alive; a frame of the upload (here a duplicate
    // of the DATA just sent, as a host resending after a lost ACK) does.
    b.tick(timeout_ticks / 2);
    CHECK_EQ(b.ask(MsgType::PING).type, 0x40);
    b.send_seq(MsgType::UPLOAD_DATA, static_cast<uint8_t>(b.seq - 2), chunk);
    b.pump(3);
    b.tick(timeout_ticks);  // the full timeout since the duplicate, not since the first DATA
    CHECK_EQ(b.ask(MsgType::STATUS_GET).payload[0], static_cast<uint8_t>(proto::State::RECEIVING));
    CHECK_EQ(b.events(proto::Event::UPLOAD_TIMEOUT), 0);
    b.tick(2);  // past the timeout: dropped within two ticks, in the main loop
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::READY));
    CHECK_EQ(b.events(proto::Event::UPLOAD_TIMEOUT), 1);
    CHECK_EQ(last_event_detail(b, proto::Event::UPLOAD_TIMEOUT), 58);
    CHECK_EQ(b.dev.store().table_crc32(), crc_field(t));
    // The stored table runs, and a new upload after the drop succeeds.
    CHECK_EQ(b.ask(MsgType::RUN, crc_payload(crc_field(t))).type, 0x40);
    b.tick(130);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::READY));
    CHECK(b.upload(t2));
    CHECK_EQ(b.dev.store().table_crc32(), crc_field(t2));
    b.tick(timeout_ticks + 2);  // not RECEIVING: nothing to drop
    CHECK_EQ(b.events(proto::Event::UPLOAD_TIMEOUT), 1);
}

TEST(device_a_damaged_frame_keeps_an_upload_alive) {
    const uint32_t timeout_ticks = proto::UPLOAD_IDLE_TIMEOUT_MS / TICK_MS;
    Bench b;
    const std::vector<uint8_t> t = cruise_table(100);
    const std::vector<uint8_t> t2 = long_table(300);
    store_and_begin(b, t, t2);
    b.tick(timeout_ticks / 2);
    // A resent UPLOAD_DATA damaged on the line (one payload bit flipped: bad CRC).
    uint8_t wire[FRAME_MAX_WIRE];
    const uint8_t n =
        encode_frame(static_cast<uint8_t>(MsgType::UPLOAD_DATA), b.seq, t2.data(), 58, wire);
    wire[10] ^= 0x04;
    native::rx_push(wire, n);
    b.pump(3);
    b.tick(timeout_ticks);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::RECEIVING));
    b.tick(2);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::READY));
    CHECK_EQ(b.events(proto::Event::UPLOAD_TIMEOUT), 1);
}

TEST(device_quiet_upload_without_a_table_returns_to_idle) {
    Bench b;
    b.boot(true);
    b.hello();
    std::vector<uint8_t> begin(6);
    const std::vector<uint8_t> t = cruise_table(100);
    store_u16(&begin[0], static_cast<uint16_t>(t.size()));
    store_u32(&begin[2], crc_field(t));
    CHECK_EQ(b.ask(MsgType::UPLOAD_BEGIN, begin).type, 0x40);
    b.tick(proto::UPLOAD_IDLE_TIMEOUT_MS / TICK_MS + 2);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::IDLE));
    CHECK_EQ(b.events(proto::Event::UPLOAD_TIMEOUT), 1);
    CHECK_EQ(last_event_detail(b, proto::Event::UPLOAD_TIMEOUT), 0);
    CHECK_EQ(b.ask(MsgType::UPLOAD_DATA, {1, 2}).payload[0], err(proto::Error::ILLEGAL_STATE));
}
