// DRIVE tests through the native HAL: legality and bounds, RATE (slewed reference, controller)
// and PWM (open loop, clamped) setpoints, the hold_ms failsafe and EVENT DRIVE_TIMEOUT, STOP in
// both modes, the polarity swap bits, the driver parameter's pins and the baud rate at boot.
#include <vector>

#include "check.h"
#include "core/crc.h"
#include "device_harness.h"

using namespace uk;
using namespace test;
using proto::MsgType;

namespace {

const uint8_t RATE = static_cast<uint8_t>(proto::DriveMode::RATE);
const uint8_t PWM = static_cast<uint8_t>(proto::DriveMode::PWM);

// A DRIVE payload.
std::vector<uint8_t> drive(uint8_t mode, int32_t left, int32_t right, uint16_t hold_ms) {
    std::vector<uint8_t> p(proto::msg::drive::LEN_MAX);
    p[proto::msg::drive::OFF_MODE] = mode;
    store_u32(&p[proto::msg::drive::OFF_LEFT], static_cast<uint32_t>(left));
    store_u32(&p[proto::msg::drive::OFF_RIGHT], static_cast<uint32_t>(right));
    store_u16(&p[proto::msg::drive::OFF_HOLD_MS], hold_ms);
    return p;
}

// Set one parameter; true when acknowledged with the value.
bool set_param(Bench& b, uint8_t id, int32_t value) {
    std::vector<uint8_t> p(5);
    p[0] = id;
    store_u32(&p[1], static_cast<uint32_t>(value));
    const Reply r = b.ask(MsgType::PARAM_SET, p);
    return r.type == 0x44 && proto::get_i32(&r.payload[1]) == value;
}

// The NAK code of a reply, 0 for an ACK (0xFF for anything else).
uint8_t code_of(const Reply& r) {
    return r.type == 0x40 ? 0 : r.type == 0x41 ? r.payload[0] : 0xFF;
}

// The last EVENT received with this code (nullptr if none).
const Reply* last_event(const Bench& b, proto::Event code) {
    const Reply* found = nullptr;
    for (const Reply& r : b.got)
        if (r.type == 0x81 && r.payload[0] == static_cast<uint8_t>(code)) found = &r;
    return found;
}

// The last TELEMETRY received (nullptr if none).
const Reply* last_telemetry(const Bench& b) {
    const Reply* found = nullptr;
    for (const Reply& r : b.got)
        if (r.type == 0x80) found = &r;
    return found;
}

uint8_t st(proto::State s) { return static_cast<uint8_t>(s); }

// A booted device in a session, parameters at their defaults.
void start(Bench& b) {
    b.boot(true);
    b.hello();
}

}  // namespace

TEST(drive_legality_bounds_and_mode_switch) {
    Bench b;
    start(b);
    const uint8_t oor = err(proto::Error::OUT_OF_RANGE);
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(PWM, 1025, 0, 100))), oor);
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(PWM, 0, -1025, 100))), oor);
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(RATE, proto::DRIVE_RATE_MAX_Q16 + 1, 0, 100))),
             oor);
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(RATE, 0, 0, 0))), oor);
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(RATE, 0, 0, 2001))), oor);
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(2, 0, 0, 100))), oor);
    std::vector<uint8_t> short_payload = drive(PWM, 0, 0, 100);
    short_payload.pop_back();
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, short_payload)), err(proto::Error::BAD_LENGTH));
    CHECK_EQ(b.state(), st(proto::State::IDLE));
    CHECK(!native::driver_enabled());
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(PWM, 1024, -1024, 2000))), 0);
    CHECK_EQ(b.state(), st(proto::State::DRIVING));
    CHECK(native::driver_enabled());  // STBY high
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(RATE, 0, 0, 100))),
             err(proto::Error::ILLEGAL_STATE));
    CHECK_EQ(code_of(b.ask(MsgType::RUN, crc_payload(0))), err(proto::Error::ILLEGAL_STATE));
    std::vector<uint8_t> begin(6, 0);
    begin[0] = 60;
    CHECK_EQ(code_of(b.ask(MsgType::UPLOAD_BEGIN, begin)), err(proto::Error::ILLEGAL_STATE));
    CHECK_EQ(code_of(b.ask(MsgType::PARAM_DEFAULTS)), err(proto::Error::ILLEGAL_STATE));
    CHECK_EQ(code_of(b.ask(MsgType::CLEAR_FAULT)), 0);  // noop
    CHECK_EQ(b.state(), st(proto::State::DRIVING));
    b.send(MsgType::ESTOP);
    b.pump(1);
    CHECK_EQ(b.state(), st(proto::State::FAULT));
    CHECK_EQ(native::motor(0), 0);
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(PWM, 0, 0, 100))),
             err(proto::Error::FAULT_ACTIVE));
}

TEST(drive_rate_slews_at_stop_ramp_and_tracks) {
    Bench b;
    start(b);
    const int32_t target = 3 << 16;  // 3 counts/tick; stop_ramp 0.5: six ticks of slew
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(RATE, target, -target, 2000))), 0);
    CHECK_EQ(b.dev.run_tick(), 0u);
    b.tick(5);
    const Reply* t = last_telemetry(b);
    CHECK_EQ(proto::get_u32(&t->payload[proto::msg::telemetry::OFF_TICK]), 5u);
    CHECK_EQ(proto::get_i32(&t->payload[proto::msg::telemetry::OFF_LEFT_REF_RATE_Q16]), 5 * 32768);
    b.tick(1);
    t = last_telemetry(b);
    CHECK_EQ(proto::get_i32(&t->payload[proto::msg::telemetry::OFF_LEFT_REF_RATE_Q16]), target);
    CHECK_EQ(proto::get_i32(&t->payload[proto::msg::telemetry::OFF_RIGHT_REF_RATE_Q16]), -target);
    CHECK(native::motor(0) > 0 && native::motor(1) < 0);
    for (int i = 0; i < 10; ++i) {  // keep it alive: a DRIVE every 10 ticks (hold 150 ms)
        CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(RATE, target, -target, 150))), 0);
        b.tick(10);
    }
    CHECK_EQ(b.state(), st(proto::State::DRIVING));
    t = last_telemetry(b);
    const int32_t ref = proto::get_i32(&t->payload[proto::msg::telemetry::OFF_LEFT_REF_COUNTS]);
    const int32_t meas = proto::get_i32(&t->payload[proto::msg::telemetry::OFF_LEFT_MEAS_COUNTS]);
    // The reference integrates the slewed rate: 3 x 106 ticks - the ramp's 7.5 counts short.
    CHECK_EQ(ref, 3 * 106 - 8);
    CHECK(meas > ref - 20 && meas < ref + 20);
    // STOP: the normal ramp, then STOPPED and IDLE.
    CHECK_EQ(code_of(b.ask(MsgType::STOP)), 0);
    CHECK_EQ(b.state(), st(proto::State::STOPPING));
    b.tick(6);
    CHECK_EQ(b.state(), st(proto::State::IDLE));
    CHECK_EQ(b.events(proto::Event::STOPPED), 1);
    CHECK_EQ(native::motor(0), 0);
}

TEST(drive_pwm_is_open_loop_clamped_and_stops_at_once) {
    Bench b;
    start(b);
    CHECK(set_param(b, proto::param::PWM_LIMIT, 512));
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(PWM, 1024, -256, 2000))), 0);
    b.tick(3);
    CHECK_EQ(b.dev.pwm(0), 512);  // clamped to pwm_limit
    CHECK_EQ(b.dev.pwm(1), -256);
    CHECK_EQ(native::motor(0), 400);  // 512 x 25 / 32 timer counts
    CHECK_EQ(native::motor(1), -200);
    const Reply* t = last_telemetry(b);
    CHECK_EQ(t->payload[proto::msg::telemetry::OFF_FLAGS] & 3u, proto::telemetry_bit::SAT_LEFT);
    CHECK_EQ(proto::get_i32(&t->payload[proto::msg::telemetry::OFF_LEFT_REF_RATE_Q16]), 0);
    CHECK_EQ(proto::get_i32(&t->payload[proto::msg::telemetry::OFF_LEFT_REF_COUNTS]),
             proto::get_i32(&t->payload[proto::msg::telemetry::OFF_LEFT_MEAS_COUNTS]));
    // A wheel held still is no following error (there is no reference) but still a stall.
    b.plant = false;
    b.tick(60);
    CHECK_EQ(b.state(), st(proto::State::DRIVING));
    CHECK(!(b.dev.fault_bits() & proto::fault_bit::FOLLOWING_ERROR));
    CHECK(set_param(b, proto::param::STALL_PWM, 0) == false);  // PARAM_SET refused in DRIVING
    CHECK_EQ(code_of(b.ask(MsgType::STOP)), 0);
    CHECK_EQ(b.state(), st(proto::State::IDLE));  // at once, no ramp
    CHECK_EQ(native::motor(0), 0);
    CHECK(!native::driver_enabled());
    CHECK_EQ(b.events(proto::Event::STOPPED), 1);
    // Stall still applies open loop: 600 PWM, no counts, for stall_time_ms.
    b.plant = true;
    CHECK(set_param(b, proto::param::PWM_LIMIT, 1024));
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(PWM, 800, 0, 2000))), 0);
    b.plant = false;
    b.tick(51);
    CHECK_EQ(b.state(), st(proto::State::FAULT));
    CHECK(b.dev.fault_bits() & proto::fault_bit::STALL_LEFT);
}

TEST(drive_hold_expiry_stops_the_wheels) {
    Bench b;
    start(b);
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(PWM, 300, 300, 50))), 0);
    b.tick(5);  // 50 ms of whole ticks: not yet surely 50 ms since the DRIVE
    CHECK_EQ(b.state(), st(proto::State::DRIVING));
    CHECK(native::motor(0) != 0);
    b.tick(1);
    CHECK_EQ(b.state(), st(proto::State::IDLE));
    CHECK_EQ(native::motor(0), 0);
    const Reply* e = last_event(b, proto::Event::DRIVE_TIMEOUT);
    CHECK(e != nullptr);
    if (e) {
        CHECK_EQ(proto::get_i32(&e->payload[proto::msg::event::OFF_DETAIL]), 6);
        CHECK_EQ(proto::get_u16(&e->payload[proto::msg::event::OFF_FAULT_BITS]), 0);
    }
    CHECK_EQ(b.dev.fault_bits(), 0);  // not a fault
    // RATE: the STOP ramp from the tick after the expiry.
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(RATE, 1 << 16, 1 << 16, 30))), 0);
    b.tick(4);
    CHECK_EQ(b.state(), st(proto::State::STOPPING));
    CHECK_EQ(b.events(proto::Event::DRIVE_TIMEOUT), 2);
    b.tick(2);
    CHECK_EQ(b.state(), st(proto::State::IDLE));
    CHECK_EQ(b.events(proto::Event::STOPPED), 1);
    // The general link timeout applies too.
    CHECK(set_param(b, proto::param::LINK_TIMEOUT_MS, 40));
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(PWM, 100, 100, 2000))), 0);
    b.tick(6);
    CHECK_EQ(b.state(), st(proto::State::FAULT));
    CHECK(b.dev.fault_bits() & proto::fault_bit::LINK_TIMEOUT);
}

TEST(drive_swap_bits_route_motors_and_encoders) {
    Bench b;
    start(b);
    CHECK(set_param(b, proto::param::POLARITY, 0x10 | 0x08));  // swap motors, invert right
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(PWM, 400, -200, 2000))), 0);
    b.tick(1);
    CHECK_EQ(native::motor(1), 312);  // the left command (400 x 25 / 32) on the right channel
    CHECK_EQ(native::motor(0), 156);  // the right one, inverted by bit 3, on the left channel
    CHECK_EQ(code_of(b.ask(MsgType::STOP)), 0);
    CHECK(set_param(b, proto::param::POLARITY, 0x20));  // swap encoders
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(PWM, 0, 0, 2000))), 0);
    b.plant = false;
    b.rate[0] = b.rate[1] = 0;
    b.pos[1] += 7;  // the right encoder moves 7 counts in the next tick
    b.tick(1);
    const Reply* t = last_telemetry(b);
    CHECK_EQ(proto::get_i32(&t->payload[proto::msg::telemetry::OFF_LEFT_MEAS_COUNTS]), 7);
    CHECK_EQ(proto::get_i32(&t->payload[proto::msg::telemetry::OFF_RIGHT_MEAS_COUNTS]), 0);
}

TEST(driver_parameter_sets_the_pins_and_stby) {
    Bench b;
    start(b);
    CHECK_EQ(native::driver_kind(), proto::driver_value::L298N);
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(PWM, -512, 512, 2000))), 0);
    b.tick(1);
    CHECK(native::driver_enabled());  // STBY high for the L298N default too
    CHECK(!native::pins(0).in1 && native::pins(0).in2 && native::pins(0).pwm == 400);
    CHECK(native::pins(1).in1 && !native::pins(1).in2);
    CHECK_EQ(code_of(b.ask(MsgType::STOP)), 0);
    CHECK(!native::driver_enabled());
    CHECK(set_param(b, proto::param::DRIVER, proto::driver_value::PWM_DIR));
    CHECK_EQ(native::driver_kind(), proto::driver_value::PWM_DIR);  // at once
    CHECK_EQ(code_of(b.ask(MsgType::DRIVE, drive(PWM, -512, 512, 2000))), 0);
    b.tick(1);
    CHECK(native::driver_enabled());
    // DIR (the IN1 pin) low backward, high forward; the IN2 pin always low.
    CHECK(!native::pins(0).in1 && !native::pins(0).in2 && native::pins(0).pwm == 400);
    CHECK(native::pins(1).in1 && !native::pins(1).in2);
    CHECK_EQ(code_of(b.ask(MsgType::STOP)), 0);
    CHECK(set_param(b, proto::param::DRIVER, 3) == false);  // out of range
    CHECK(set_param(b, proto::param::DRIVER, proto::driver_value::TB6612FNG));
    b.boot(false);  // the stored driver at boot
    CHECK_EQ(native::driver_kind(), proto::driver_value::TB6612FNG);
    CHECK(!native::driver_enabled());
}

TEST(baud_parameter_takes_effect_at_boot) {
    Bench b;
    start(b);
    CHECK_EQ(native::baud(), 115200u);
    CHECK(set_param(b, proto::param::BAUD, 9600));
    CHECK_EQ(native::baud(), 115200u);  // not before the reset
    b.boot(false);
    CHECK_EQ(native::baud(), 9600u);
    CHECK(set_param(b, proto::param::BAUD, 9599) == false);
    // Corrupt parameters: the defaults, 115200.
    native::eeprom()[5] ^= 0x01;
    native::eeprom()[EE_PARAMS_ADDR[1] + 5] ^= 0x01;
    b.boot(false);
    CHECK(b.dev.fault_bits() & proto::fault_bit::PARAMS_CORRUPT);
    CHECK_EQ(native::baud(), 115200u);
}

TEST(params_block_of_the_16_parameter_firmware_is_detected) {
    Bench b;
    b.boot(true);
    // The previous firmware's slot: 'U' 'P' version 2, 16 parameters, a valid CRC-16.
    uint8_t blk[49] = {'U', 'P', 2, 16, 1};
    for (uint8_t i = 5; i < 47; ++i) blk[i] = 0;
    const uint16_t c = crc16(blk, 47);
    blk[47] = static_cast<uint8_t>(c);
    blk[48] = static_cast<uint8_t>(c >> 8);
    for (uint8_t i = 0; i < sizeof blk; ++i) native::eeprom()[i] = blk[i];
    b.boot(false);
    CHECK(b.dev.fault_bits() & proto::fault_bit::PARAMS_CORRUPT);
    CHECK_EQ(b.dev.params().get(proto::param::KP), proto::PARAM_DEFAULT[0]);
    CHECK_EQ(b.dev.params().get(proto::param::BAUD), 115200);
}
