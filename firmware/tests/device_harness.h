// The native test harness of the device tests: a host talking to a Device over the native HAL
// (frames in and out, a crude motor model on the encoders) and small table and payload helpers.
#ifndef UK_TEST_DEVICE_HARNESS_H
#define UK_TEST_DEVICE_HARNESS_H

#include <math.h>
#include <string.h>

#include <vector>

#include "check.h"
#include "core/device.h"
#include "core/fixed.h"
#include "core/proto.h"
#include "hal/hal.h"
#include "hal/native/hal_native.h"
#include "table_builder.h"

namespace test {

using namespace uk;
using proto::MsgType;

struct Reply {
    uint8_t type;
    uint8_t seq;
    std::vector<uint8_t> payload;
};

// A host talking to a Device over the native HAL, with a crude motor model on the encoders.
struct Bench {
    Device dev;
    FrameParser rx;
    std::vector<Reply> got;
    uint8_t seq = 0;
    double pos[2] = {0, 0};
    double rate[2] = {0, 0};
    bool plant = true;

    // Power-on: fresh volatile state (EEPROM kept unless `erase`), boot the device.
    void boot(bool erase) {
        if (erase) {
            native::reset_all();
        } else {
            native::reset_volatile();
        }
        hal::init();
        Identity id = {static_cast<uint8_t>(proto::Board::NATIVE), 0, 0x1234, 192};
        dev.boot(id);
        rx.reset();
        got.clear();
        pump(3);
        boot_events_before_tick = events(proto::Event::BOOT);
        native::tick();  // the first control tick; events go out from then on
        pump(3);
    }
    int boot_events_before_tick = 0;
    // Run the main loop and collect whatever the device sent.
    void pump(int passes) {
        for (int i = 0; i < passes; ++i) {
            dev.loop_once();
            uint8_t buf[256];
            const size_t n = native::tx_take(buf, sizeof buf);
            for (size_t k = 0; k < n; ++k) {
                if (rx.push(buf[k]) == FRAME_OK) {
                    got.push_back(
                        Reply{rx.type(), rx.seq(),
                              std::vector<uint8_t>(rx.payload(), rx.payload() + rx.payload_len())});
                }
            }
        }
    }
    // One control tick with the motor model: rate follows (|pwm| - 60) / 30 counts/tick, tau 5
    // ticks.
    void tick(int n = 1) {
        for (int i = 0; i < n; ++i) {
            for (uint8_t w = 0; w < 2; ++w) {
                const double pwm = native::motor(w) * 1024.0 / 800.0;
                const double mag = fabs(pwm) > 60 ? fabs(pwm) - 60 : 0;
                const double target = plant ? (pwm >= 0 ? 1 : -1) * mag / 30.0 : 0;
                rate[w] += (target - rate[w]) / 5.0;
                pos[w] += rate[w];
                native::set_counts(w, static_cast<int32_t>(floor(pos[w])));
            }
            native::tick();
            pump(2);
        }
    }
    // Send one frame with an explicit seq.
    void send_seq(MsgType t, uint8_t s, const std::vector<uint8_t>& payload = {}) {
        uint8_t wire[FRAME_MAX_WIRE];
        const uint8_t n = encode_frame(static_cast<uint8_t>(t), s, payload.data(),
                                       static_cast<uint8_t>(payload.size()), wire);
        native::rx_push(wire, n);
    }
    // Send the next request in sequence.
    void send(MsgType t, const std::vector<uint8_t>& payload = {}) { send_seq(t, seq++, payload); }
    // Send, pump, and return the reply (type 0 if none).
    Reply ask(MsgType t, const std::vector<uint8_t>& payload = {}) {
        const size_t before = got.size();
        const uint8_t s = seq;
        send(t, payload);
        for (int pass = 0; pass < 2000; ++pass) {
            pump(1);
            for (size_t i = before; i < got.size(); ++i) {
                if (got[i].type < 0x80 && got[i].seq == s) return got[i];
            }
        }
        return Reply{0, 0, std::vector<uint8_t>(64, 0)};
    }
    // HELLO with the right version and hash; returns INFO.
    Reply hello() {
        std::vector<uint8_t> p(5);
        p[0] = proto::PROTOCOL_VERSION;
        store_u32(&p[1], proto::SCHEMA_HASH);
        return ask(MsgType::HELLO, p);
    }
    // Events of a given code received so far.
    int events(proto::Event code) const {
        int n = 0;
        for (const Reply& r : got)
            n += r.type == 0x81 && r.payload[0] == static_cast<uint8_t>(code);
        return n;
    }
    // Upload a table pipelined (BEGIN, all DATA, COMMIT back to back); true if every reply is ACK.
    bool upload(const std::vector<uint8_t>& t) {
        const size_t before = got.size();
        const uint8_t first = seq;
        std::vector<uint8_t> b(6);
        store_u16(&b[0], static_cast<uint16_t>(t.size()));
        const size_t n = t.size();
        store_u32(&b[2], static_cast<uint32_t>(t[n - 4]) | (t[n - 3] << 8) | (t[n - 2] << 16) |
                             (static_cast<uint32_t>(t[n - 1]) << 24));
        send(MsgType::UPLOAD_BEGIN, b);
        for (size_t off = 0; off < n; off += 58) {
            const size_t len = n - off < 58 ? n - off : 58;
            send(MsgType::UPLOAD_DATA,
                 std::vector<uint8_t>(t.begin() + off, t.begin() + off + len));
        }
        send(MsgType::UPLOAD_COMMIT);
        int acks = 0;
        for (int pass = 0; pass < 200000 && acks < static_cast<uint8_t>(seq - first); ++pass) {
            const size_t seen = got.size();
            pump(1);
            for (size_t i = seen; i < got.size(); ++i) {
                if (got[i].type == 0x41) return false;
                if (got[i].type == 0x40) ++acks;
            }
        }
        (void)before;
        return acks == static_cast<uint8_t>(seq - first);
    }
    uint8_t state() { return dev.state(); }
};

inline uint32_t crc_field(const std::vector<uint8_t>& t) {
    const size_t n = t.size();
    return static_cast<uint32_t>(t[n - 4]) | (t[n - 3] << 8) | (t[n - 2] << 16) |
           (static_cast<uint32_t>(t[n - 1]) << 24);
}

inline std::vector<uint8_t> crc_payload(uint32_t crc) {
    std::vector<uint8_t> p(4);
    store_u32(&p[0], crc);
    return p;
}

// 2 counts/tick on both wheels for `ticks`, from rest (a one-tick step), ending at rate 0.
inline std::vector<uint8_t> cruise_table(uint32_t ticks) {
    return test::build_table({{0, 1, 2, 0}, {0, ticks - 2, 0, 0}, {0, 1, -2, 0}},
                             {{0, 1, 2, 0}, {0, ticks - 2, 0, 0}, {0, 1, -2, 0}}, ticks, 32);
}

// cruise_table()'s motion with its cruise cut into 40 segments per wheel: a table of more than
// two 58-byte upload chunks (ticks >= 100).
inline std::vector<uint8_t> long_table(uint32_t ticks) {
    std::vector<Seg> left = {{0, 1, 2, 0}}, right = {{0, 1, 2, 0}};
    uint32_t used[2] = {1, 1};
    for (uint32_t i = 0; i < 39; ++i) {
        const uint32_t a = 1 + (i * 7) % 3, b = 1 + (i * 5) % 2;
        left.push_back({0, a, 0, 0});
        right.push_back({0, b, 0, 0});
        used[0] += a;
        used[1] += b;
    }
    left.push_back({0, ticks - 1 - used[0], 0, 0});
    right.push_back({0, ticks - 1 - used[1], 0, 0});
    left.push_back({0, 1, -2, 0});
    right.push_back({0, 1, -2, 0});
    return test::build_table(left, right, ticks, 32);
}

inline uint8_t err(proto::Error e) { return static_cast<uint8_t>(e); }

}  // namespace test

#endif  // UK_TEST_DEVICE_HARNESS_H
