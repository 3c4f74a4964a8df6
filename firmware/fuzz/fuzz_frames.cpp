// libFuzzer target: arbitrary bytes into the device's serial input (frame parser, ESTOP watch,
// link layer, dispatcher, store, executor) with control ticks interleaved. Traps if the motors
// run outside RUNNING/STOPPING, a reply frame breaks the framing rules, or the ESTOP watch and
// the frame parser disagree about an ESTOP frame.
#include <stddef.h>
#include <stdint.h>

#include "core/device.h"
#include "core/proto.h"
#include "hal/hal.h"
#include "hal/native/hal_native.h"

namespace {

uk::Device g_device;

// The device's output must always be well-formed frames of at most 64 bytes.
void check_output(uk::FrameParser& out) {
    uint8_t buf[256];
    size_t n;
    while ((n = uk::native::tx_take(buf, sizeof buf)) != 0) {
        for (size_t i = 0; i < n; ++i) {
            const uk::FrameEvent ev = out.push(buf[i]);
            if (ev == uk::FRAME_BAD || ev == uk::FRAME_BAD_CRC) __builtin_trap();
        }
    }
}

// Motors may only be driven while a run is active.
void check_motors() {
    const uint8_t s = g_device.state();
    const bool active = s == static_cast<uint8_t>(uk::proto::State::RUNNING) ||
                        s == static_cast<uint8_t>(uk::proto::State::STOPPING);
    if (!active && (uk::native::motor(0) != 0 || uk::native::motor(1) != 0)) __builtin_trap();
}

// The ESTOP watch must flag exactly the frames the parser accepts as ESTOP, byte for byte.
void check_estop_watch(const uint8_t* data, size_t size) {
    uk::FrameParser parser;
    parser.reset();
    uk::EstopWatch watch;
    watch.push(0);
    for (size_t i = 0; i < size; ++i) {
        const bool parsed = parser.push(data[i]) == uk::FRAME_OK &&
                            parser.type() == static_cast<uint8_t>(uk::proto::MsgType::ESTOP);
        if (watch.push(data[i]) != parsed) __builtin_trap();
    }
}

}  // namespace

// One input: the ESTOP watch against the parser, then a fresh device, then the bytes in slices of
// up to 32 with a control tick between.
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    check_estop_watch(data, size);
    uk::native::reset_all();
    uk::hal::init();
    uk::Identity id = {static_cast<uint8_t>(uk::proto::Board::NATIVE), 0, 0, 256};
    g_device.boot(id);
    uk::FrameParser out;
    out.reset();
    size_t pos = 0;
    int32_t counts = 0;
    while (pos < size) {
        const size_t n = size - pos < 32 ? size - pos : 32;
        uk::native::rx_push(data + pos, n);
        pos += n;
        for (int pass = 0; pass < 12; ++pass) {
            g_device.loop_once();
            check_output(out);
        }
        counts += uk::native::motor(0) / 64;
        uk::native::set_counts(0, counts);
        uk::native::set_counts(1, counts / 2);
        uk::native::tick();
        g_device.loop_once();
        check_output(out);
        check_motors();
    }
    return 0;
}
