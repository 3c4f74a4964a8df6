// The one Device instance and the identity this build reports in INFO.
#include "app.h"

#include "core/proto.h"
#include "hal/hal.h"

#if defined(__AVR__)
#include <avr/io.h>
#endif

// The Makefile writes build_id.h (first 8 hex digits of the commit); other builds report 0.
#if defined(__has_include)
#if __has_include("build_id.h")
#include "build_id.h"
#endif
#endif
#ifndef UK_BUILD_ID
#define UK_BUILD_ID 0
#endif
#ifndef UK_RX_WINDOW_BYTES
#define UK_RX_WINDOW_BYTES 192  // the AVR HAL's receive ring (hal/avr/serial.cpp)
#endif

namespace uk {
namespace {

Device device;

// Board id and MCU signature of this build.
Identity identity() {
    Identity id;
#if defined(__AVR__)
    id.mcu_signature = (static_cast<uint32_t>(SIGNATURE_0) << 16) |
                       (static_cast<uint32_t>(SIGNATURE_1) << 8) | SIGNATURE_2;
#if defined(__AVR_ATmega2560__)
    id.board = static_cast<uint8_t>(proto::Board::MEGA2560);
#elif defined(ARDUINO_AVR_NANO)
    id.board = static_cast<uint8_t>(proto::Board::NANO);
#else
    id.board = static_cast<uint8_t>(proto::Board::UNO);
#endif
#else
    id.mcu_signature = 0;
    id.board = static_cast<uint8_t>(proto::Board::NATIVE);
#endif
    id.build_id = UK_BUILD_ID;
    id.rx_window_bytes = UK_RX_WINDOW_BYTES;
    return id;
}

}  // namespace

// See app.h.
void app_setup() {
    hal::init();
    device.boot(identity());
}

// See app.h.
void app_loop() { device.loop_once(); }

// See app.h.
Device& app_device() { return device; }

}  // namespace uk
