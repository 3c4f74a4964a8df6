// Device link layer: sequence numbers, duplicates, gaps, sessions and the replies
// (protocol/spec.md sections 3 and 4). The requests themselves are device_dispatch.cpp's.
#include "../hal/hal.h"
#include "config.h"
#include "device.h"
#include "device_util.h"
#include "fixed.h"
#include "proto.h"

namespace uk {
namespace {

using proto::Error;
using proto::MsgType;
namespace msg = proto::msg;

const uint8_t FW_MAJOR = 0;
const uint8_t FW_MINOR = 1;
const uint8_t FW_PATCH = 0;
const uint16_t ACK_DELAY_MAX_MS = 300;  // a 58-byte chunk x 3.4 ms + margin (params: <= 48)
// seq - next_seq (mod 256) at or above this: one of the RESULT_SLOTS seqs before next_seq.
const uint8_t DUPLICATE_DISTANCE_MIN = static_cast<uint8_t>(256u - RESULT_SLOTS);

// Result slot of a seq.
inline uint8_t slot(uint8_t seq) { return static_cast<uint8_t>(seq & (RESULT_SLOTS - 1u)); }

}  // namespace

// At boot: no session, nothing remembered, no reply waiting, counters at 0.
void Device::link_reset() {
    link_.session = Session::NONE;
    link_.next_seq = 0;
    link_.gap_nak_sent = false;
    for (uint8_t i = 0; i < RESULT_SLOTS; ++i) link_.results[i].type = UNKNOWN_TYPE;
    link_.remember = false;
    link_.reply_len = 0;
    link_.since_frame_ms = 0;
    link_.rx_bad_crc = link_.rx_bad_frame = link_.seq_gaps = 0;
}

// Read serial bytes into the frame parser; while a request waits, only watch them for an ESTOP.
void Device::service_rx() {
    if (req_.pending != P_NONE) return watch_rx();
    watch_.push(0);  // the parser is at a frame boundary whenever a request starts to wait
    for (uint8_t n = 0; n < FRAME_MAX_WIRE && req_.pending == P_NONE; ++n) {
        if (hal::tick_near()) return;  // the rest after the tick
        const int16_t byte = hal::serial_read();
        if (byte < 0) return;
        const FrameEvent ev = parser_.push(static_cast<uint8_t>(byte));
        if (ev == FRAME_BAD || ev == FRAME_BAD_CRC) {
            sat_inc(ev == FRAME_BAD ? link_.rx_bad_frame : link_.rx_bad_crc);
            // A damaged frame may be a resent upload frame: the host is alive (watch_upload).
            upload_heard_ms_ = static_cast<uint16_t>(uptime_ms_);
        } else if (ev == FRAME_OK) {
            link_.since_frame_ms = 0;
            on_frame(parser_.type(), parser_.seq(), parser_.payload(), parser_.payload_len());
        }
    }
}

// An ESTOP frame among the bytes behind a waiting request acts at once; the bytes stay unread,
// so that frame is parsed and answered in order later (its second estop() changes nothing).
void Device::watch_rx() {
    for (uint8_t n = 0; n < FRAME_MAX_WIRE; ++n) {
        if (hal::tick_near()) return;  // the rest after the tick
        const int16_t byte = hal::serial_peek();
        if (byte < 0) return;
        if (!watch_.push(static_cast<uint8_t>(byte))) continue;
        // A commit under way completes (its slot record may already be going to EEPROM).
        if (req_.pending == P_COMMIT) state_ = v(proto::State::FAULT);
        estop();
    }
}

// A valid frame: ESTOP first, then HELLO, the session rule and the sequence rule.
void Device::on_frame(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t len) {
    if (type == v(MsgType::ESTOP)) estop();
    // Any upload frame, a duplicate too, shows the uploading host is alive (watch_upload).
    if (type >= v(MsgType::UPLOAD_BEGIN) && type <= v(MsgType::UPLOAD_ABORT)) {
        upload_heard_ms_ = static_cast<uint16_t>(uptime_ms_);
    }
    link_.reply_seq = seq;
    if (type == v(MsgType::HELLO)) return on_hello(seq, payload, len);
    if (link_.session != Session::OK) return on_sessionless(type, seq, payload, len);
    on_sequenced(type, seq, payload, len);
}

// HELLO (any seq): restart the sequence at seq + 1, forget the results, answer INFO.
void Device::on_hello(uint8_t seq, const uint8_t* payload, uint8_t len) {
    if (len < msg::hello::LEN_MIN || len > msg::hello::LEN_MAX) {
        return reply_nak(v(Error::BAD_LENGTH), link_.next_seq);
    }
    link_.next_seq = static_cast<uint8_t>(seq + 1u);
    link_.gap_nak_sent = false;
    for (uint8_t i = 0; i < RESULT_SLOTS; ++i) link_.results[i].type = UNKNOWN_TYPE;
    reply_info(payload);
}

// Outside a session only the sessionless requests run (no sequence check, nothing remembered).
void Device::on_sessionless(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t len) {
    if (proto::is_sessionless(type)) {
        link_.remember = false;
        return execute(type, seq, payload, len);
    }
    const Error e = link_.session == Session::NONE ? Error::NO_SESSION : Error::SCHEMA_MISMATCH;
    reply_nak(v(e), link_.next_seq);
}

// In a session: the expected seq runs, a recent one is a duplicate, any other one is a gap.
void Device::on_sequenced(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t len) {
    const uint8_t d = static_cast<uint8_t>(seq - link_.next_seq);
    if (d == 0) {
        link_.next_seq = static_cast<uint8_t>(link_.next_seq + 1u);
        link_.gap_nak_sent = false;
        link_.remember = true;
        execute(type, seq, payload, len);
    } else if (d >= DUPLICATE_DISTANCE_MIN && link_.results[slot(seq)].type != UNKNOWN_TYPE) {
        answer_duplicate(type, seq, payload, len);
    } else if (!link_.gap_nak_sent) {
        link_.gap_nak_sent = true;
        sat_inc(link_.seq_gaps);
        reply_nak(v(Error::SEQ_GAP), link_.next_seq);
    }
}

// A retransmitted request: read-only ones run again, others repeat their remembered outcome.
void Device::answer_duplicate(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t len) {
    if (proto::is_read_only(type)) {
        link_.remember = false;
        return execute(type, seq, payload, len);
    }
    const Remembered& r = link_.results[slot(seq)];
    if (r.code != 0) {
        reply_nak(r.code, link_.next_seq);
    } else if (r.type == v(MsgType::PARAM_SET)) {
        reply_param(r.param_id);
    } else {
        reply_ack();
    }
}

// Remember a request's result for duplicate detection (new requests in a session only).
void Device::remember(uint8_t code) {
    if (!link_.remember) return;
    Remembered& r = link_.results[slot(req_.seq)];
    r.type = req_.type;
    r.code = code;
    r.param_id = req_.param_id;
}

// Encode a reply frame with the current reply seq and try to send it (after the tick if one is
// due: the main loop's steps stay short).
void Device::reply(uint8_t type, const uint8_t* payload, uint8_t len) {
    link_.reply_len = encode_frame(type, link_.reply_seq, payload, len, link_.reply_buf);
    if (hal::tick_near() || !flush_reply()) req_.pending = P_SEND;
}

// Move the encoded reply into the TX ring if it fits whole (with the room tx_room keeps).
bool Device::flush_reply() {
    if (link_.reply_len == 0) return true;
    if (!tx_room(link_.reply_len, true)) return false;
    hal::serial_write(link_.reply_buf, link_.reply_len);
    link_.reply_len = 0;
    return true;
}

// ACK: the request (and every earlier one) was executed.
void Device::reply_ack() { reply(v(MsgType::ACK), nullptr, 0); }

// NAK with an error code and the seq the device expects next.
void Device::reply_nak(uint8_t code, uint8_t next_seq) {
    uint8_t p[msg::nak::LEN_MAX];
    p[msg::nak::OFF_ERROR] = code;
    p[msg::nak::OFF_NEXT_SEQ] = next_seq;
    reply(v(MsgType::NAK), p, sizeof p);
}

// INFO: identity, capacities and whether the host's version and schema hash match ours.
void Device::reply_info(const uint8_t* hello) {
    const bool match = hello[msg::hello::OFF_PROTOCOL_VERSION] == proto::PROTOCOL_VERSION &&
                       proto::get_u32(hello + msg::hello::OFF_SCHEMA_HASH) == proto::SCHEMA_HASH;
    link_.session = match ? Session::OK : Session::SCHEMA_MISMATCH;
    uint8_t p[msg::info::LEN_MAX];
    p[msg::info::OFF_PROTOCOL_VERSION] = proto::PROTOCOL_VERSION;
    store_u32(p + msg::info::OFF_SCHEMA_HASH, proto::SCHEMA_HASH);
    p[msg::info::OFF_FW_MAJOR] = FW_MAJOR;
    p[msg::info::OFF_FW_MINOR] = FW_MINOR;
    p[msg::info::OFF_FW_PATCH] = FW_PATCH;
    store_u32(p + msg::info::OFF_BUILD_ID, id_.build_id);
    p[msg::info::OFF_BOARD] = id_.board;
    store_u32(p + msg::info::OFF_MCU_SIGNATURE, id_.mcu_signature);
    store_u32(p + msg::info::OFF_CONTROL_PERIOD_US, CONTROL_PERIOD_US);
    store_u16(p + msg::info::OFF_TABLE_CAPACITY_BYTES, store_.capacity());
    store_u16(p + msg::info::OFF_RX_WINDOW_BYTES, id_.rx_window_bytes);
    p[msg::info::OFF_MAX_FRAME_BYTES] = proto::MAX_FRAME_BYTES;
    store_u16(p + msg::info::OFF_ACK_DELAY_MAX_MS, ACK_DELAY_MAX_MS);
    p[msg::info::OFF_PARAM_COUNT] = Params::count();
    p[msg::info::OFF_SESSION_OK] = match ? 1 : 0;
    reply(v(MsgType::INFO), p, sizeof p);
}

// STATUS: state, faults, stored table, run tick, uptime and link counters.
void Device::reply_status() {
    uint8_t p[msg::status::LEN_MAX];
    p[msg::status::OFF_STATE] = state_;
    store_u16(p + msg::status::OFF_FAULT_BITS, faults_);
    store_u16(p + msg::status::OFF_TABLE_LEN, store_.table_len());
    store_u32(p + msg::status::OFF_TABLE_CRC32, store_.table_crc32());
    store_u32(p + msg::status::OFF_RUN_TICK, run_.tick);
    store_u32(p + msg::status::OFF_UPTIME_MS, uptime_ms_);
    store_u16(p + msg::status::OFF_RX_BAD_CRC, link_.rx_bad_crc);
    store_u16(p + msg::status::OFF_RX_BAD_FRAME, link_.rx_bad_frame);
    store_u16(p + msg::status::OFF_RX_OVERFLOW, hal::serial_rx_overruns());
    store_u16(p + msg::status::OFF_SEQ_GAPS, link_.seq_gaps);
    reply(v(MsgType::STATUS), p, sizeof p);
}

// PARAM_VALUE with the current value of a (valid) parameter id.
void Device::reply_param(uint8_t param_id) {
    uint8_t p[msg::param_value::LEN_MAX];
    p[msg::param_value::OFF_PARAM_ID] = param_id;
    const int8_t idx = Params::index_of(param_id);
    const int32_t value = idx < 0 ? 0 : params_.at(static_cast<uint8_t>(idx));
    store_u32(p + msg::param_value::OFF_VALUE, static_cast<uint32_t>(value));
    reply(v(MsgType::PARAM_VALUE), p, sizeof p);
}

}  // namespace uk
