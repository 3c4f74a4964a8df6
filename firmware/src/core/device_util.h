// Small helpers shared by the device's units (device_*.cpp); not part of the device's interface.
#ifndef UK_DEVICE_UTIL_H
#define UK_DEVICE_UTIL_H

#include <stdint.h>

#include "proto.h"

namespace uk {

// Remembered::type of a result slot that holds nothing.
static const uint8_t UNKNOWN_TYPE = 0xFF;
// RequestState::param_id of a request that names no parameter.
static const uint8_t NO_PARAM = 0;
// Parameter `polarity`: bit 4 swaps the motor outputs, bit 5 the encoder inputs (bits 0-3 are
// each wheel's, WheelRun::invert).
static const uint8_t POLARITY_SWAP_MOTORS = 0x10;
static const uint8_t POLARITY_SWAP_ENCODERS = 0x20;
// StreamState::flags: the run has not started (the queue fills), every byte arrived and the
// whole table passed its checks, the executor starved (the STOP ramp runs, then FAULT), the
// header was checked against the device.
static const uint8_t SF_FILLING = 0x01;
static const uint8_t SF_CHECKED = 0x02;
static const uint8_t SF_UNDERRUN = 0x04;
static const uint8_t SF_HEADER = 0x08;
// Where the saturating 16-bit counters stop.
static const uint16_t COUNTER_MAX = 0xFFFF;

// Numeric value of a message type.
inline uint8_t v(proto::MsgType t) { return static_cast<uint8_t>(t); }
// Numeric value of an error code.
inline uint8_t v(proto::Error e) { return static_cast<uint8_t>(e); }
// Numeric value of a state.
inline uint8_t v(proto::State s) { return static_cast<uint8_t>(s); }
// Numeric value of an event code.
inline uint8_t v(proto::Event e) { return static_cast<uint8_t>(e); }
// Numeric value of a drive mode.
inline uint8_t v(proto::DriveMode m) { return static_cast<uint8_t>(m); }

// Increment a saturating 16-bit counter.
inline void sat_inc(uint16_t& c) {
    if (c != COUNTER_MAX) ++c;
}

}  // namespace uk

#endif  // UK_DEVICE_UTIL_H
