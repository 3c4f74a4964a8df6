// ESTOP latch tests through the native HAL: the latch survives a reset, CLEAR_FAULT does not
// release it and ESTOP_CLEAR does; the motors go off before its EEPROM byte is written; the byte
// is written only when the latch changes; every damaged latch reads as latched; a power cut while
// it is written never loses a set latch.
#include <vector>

#include "check.h"
#include "core/proto.h"
#include "core/store.h"
#include "device_harness.h"
#include "hal/native/hal_native.h"

using namespace uk;
using namespace test;
using proto::MsgType;

namespace {

const uint8_t FAULT = static_cast<uint8_t>(proto::State::FAULT);

// The latch's two EEPROM bytes.
uint8_t* latch_bytes() { return native::eeprom() + EE_LATCH_ADDR; }

// True when the device reports a latched ESTOP: FAULT with the ESTOP bit.
bool latched(Bench& b) {
    return b.state() == FAULT && (b.dev.fault_bits() & proto::fault_bit::ESTOP) != 0;
}

// Pump until the latch is stored and no EEPROM write is queued.
void settle(Bench& b) {
    for (int pass = 0; pass < 1000 && !b.dev.store().latch_settled(); ++pass) b.pump(1);
}

// A fresh board with a table stored and a session open, the latch's clear pattern written.
std::vector<uint8_t> ready_board(Bench& b) {
    b.boot(true);
    b.hello();
    const std::vector<uint8_t> t = cruise_table(500);
    CHECK(b.upload(t));
    settle(b);
    return t;
}

}  // namespace

TEST(latch_survives_a_reset_and_only_estop_clear_releases_it) {
    Bench b;
    const std::vector<uint8_t> t = ready_board(b);
    CHECK_EQ(latch_bytes()[0], LATCH_CLEAR);
    CHECK_EQ(latch_bytes()[1], LATCH_MARK);
    b.ask(MsgType::ESTOP);
    settle(b);
    CHECK_EQ(latch_bytes()[0], LATCH_SET);
    for (int reset = 0; reset < 2; ++reset) {
        b.boot(false);
        CHECK(latched(b));
        b.hello();
        CHECK_EQ(b.ask(MsgType::RUN, crc_payload(crc_field(t))).payload[0],
                 err(proto::Error::FAULT_ACTIVE));
        CHECK_EQ(b.ask(MsgType::CLEAR_FAULT).payload[0], err(proto::Error::FAULT_ACTIVE));
        CHECK(latched(b));
    }
    CHECK_EQ(b.ask(MsgType::ESTOP_CLEAR).type, 0x40);  // answered once the byte is written
    CHECK_EQ(latch_bytes()[0], LATCH_CLEAR);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::READY));
    CHECK_EQ(b.dev.fault_bits(), 0);
    CHECK_EQ(b.events(proto::Event::ESTOP_CLEARED), 1);
    b.boot(false);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::READY));
    // Outside FAULT, ESTOP_CLEAR is a no-op.
    b.hello();
    CHECK_EQ(b.ask(MsgType::ESTOP_CLEAR).type, 0x40);
    CHECK_EQ(b.state(), static_cast<uint8_t>(proto::State::READY));
}

TEST(latch_motors_off_before_the_eeprom_byte_and_written_only_on_change) {
    Bench b;
    const std::vector<uint8_t> t = ready_board(b);
    b.ask(MsgType::RUN, crc_payload(crc_field(t)));
    b.tick(30);
    CHECK(native::motor(0) != 0);
    native::set_eeprom_busy_polls(50);
    const uint32_t before = native::eeprom_writes();
    b.send(MsgType::ESTOP);
    b.pump(1);  // the pass that reads the ESTOP turns the motors off; the byte waits for the next
    CHECK_EQ(native::motor(0), 0);
    CHECK_EQ(native::motor(1), 0);
    CHECK(!native::driver_enabled());
    CHECK_EQ(native::eeprom_writes(), before);
    b.pump(1);
    CHECK_EQ(native::eeprom_writes(), before + 1);
    settle(b);
    native::set_eeprom_busy_polls(0);
    // Further ESTOPs, a reset with the latch set and a latched boot's ESTOP write nothing.
    b.ask(MsgType::ESTOP);
    b.boot(false);
    b.send_seq(MsgType::ESTOP, 9);
    b.pump(5);
    CHECK_EQ(native::eeprom_writes(), before + 1);
    b.hello();
    CHECK_EQ(b.ask(MsgType::ESTOP_CLEAR).type, 0x40);
    CHECK_EQ(native::eeprom_writes(), before + 2);
    // A blank latch gets its clear pattern once, at the first boot.
    b.boot(true);
    settle(b);
    CHECK_EQ(native::eeprom_writes(), 2);
    b.boot(false);
    settle(b);
    CHECK_EQ(native::eeprom_writes(), 2);
}

TEST(latch_every_damaged_value_reads_as_latched) {
    Bench b;
    b.boot(true);
    settle(b);
    int released = 0, as_latched = 0;
    for (uint32_t v = 0; v < 0x10000; v += 1) {
        latch_bytes()[0] = static_cast<uint8_t>(v);
        latch_bytes()[1] = static_cast<uint8_t>(v >> 8);
        Store s;
        s.boot();
        if (s.latch_boot()) {
            ++as_latched;
        } else {
            ++released;
        }
    }
    CHECK_EQ(released, 2);  // blank 0xFF 0xFF, and the clear pattern
    CHECK_EQ(as_latched, 0x10000 - 2);
    latch_bytes()[0] = 0x00;
    latch_bytes()[1] = 0x00;  // a worn mark byte: latched, and the device boots in FAULT
    b.boot(false);
    CHECK(latched(b));
    b.hello();
    CHECK_EQ(b.ask(MsgType::ESTOP_CLEAR).type, 0x40);  // writes the state byte and repairs the mark
    CHECK_EQ(latch_bytes()[0], LATCH_CLEAR);
    CHECK_EQ(latch_bytes()[1], LATCH_MARK);
    b.boot(false);
    CHECK(!latched(b));
    printf("firmware unit tests: latch values: 65534 of 65536 read as latched\n");
}

TEST(latch_power_cut_while_writing_keeps_it_set) {
    Bench b;
    for (int torn = 0; torn < 2; ++torn) {
        ready_board(b);
        native::set_power_cut_after(0, torn != 0);  // the latch's write is the one cut
        b.ask(MsgType::ESTOP);
        settle(b);
        native::set_power_cut_after(-1, false);
        b.boot(false);
        // A clean cut (the byte's write never began: the power went first, as it could have gone
        // before the ESTOP came) leaves the clear pattern; a byte cut mid-write reads latched.
        CHECK_EQ(latched(b), torn != 0);
        b.hello();
        b.ask(MsgType::ESTOP);
        settle(b);
        b.boot(false);
        CHECK(latched(b));
        // Cut while releasing: still latched after the power comes back.
        b.hello();
        native::set_power_cut_after(0, torn != 0);
        b.ask(MsgType::ESTOP_CLEAR);
        native::set_power_cut_after(-1, false);
        b.boot(false);
        CHECK(latched(b));
    }
}

TEST(latch_an_estop_during_an_upload_is_written_before_the_staged_bytes) {
    Bench b;
    const std::vector<uint8_t> t = ready_board(b);
    const std::vector<uint8_t> t2 = long_table(300);
    std::vector<uint8_t> begin(6);
    store_u16(&begin[0], static_cast<uint16_t>(t2.size()));
    store_u32(&begin[2], crc_field(t2));
    CHECK_EQ(b.ask(MsgType::UPLOAD_BEGIN, begin).type, 0x40);
    native::set_eeprom_busy_polls(50);  // a chunk's 58 bytes: 58 x 50 passes
    b.send(MsgType::UPLOAD_DATA, std::vector<uint8_t>(t2.begin(), t2.begin() + 58));
    b.pump(3);
    CHECK(b.dev.store().busy());
    b.send(MsgType::ESTOP);
    b.pump(1);
    CHECK(latched(b));
    CHECK_EQ(native::motor(0), 0);
    // The chunk's remaining bytes are dropped: the latch is in EEPROM after the byte in progress.
    int passes = 0;
    for (; passes < 1000 && latch_bytes()[0] != LATCH_SET; ++passes) b.pump(1);
    CHECK(passes <= 2 * 51);
    settle(b);
    native::set_eeprom_busy_polls(0);
    b.boot(false);
    CHECK(latched(b));
    CHECK_EQ(b.dev.store().table_crc32(), crc_field(t));  // the stored table is untouched
    CHECK_EQ(b.dev.fault_bits(), proto::fault_bit::ESTOP);
}
