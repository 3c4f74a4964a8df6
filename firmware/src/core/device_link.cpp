// Device link layer and dispatcher: sequence numbers, duplicates, gaps, sessions, the legality
// table, deferred replies for requests that wait on EEPROM (protocol/spec.md sections 3 and 4).
#include "config.h"
#include "../hal/hal.h"
#include "device.h"
#include "fixed.h"
#include "proto.h"

namespace uk {
namespace {

using proto::Error;
using proto::MsgType;
namespace msg = proto::msg;

const uint8_t STORE_BUSY = 0xFF;
const uint8_t NO_PARAM = 0;
const uint8_t UNKNOWN_TYPE = 0xFF;  // marks a forgotten result slot
const uint8_t FW_MAJOR = 0;
const uint8_t FW_MINOR = 1;
const uint8_t FW_PATCH = 0;
const uint16_t ACK_DELAY_MAX_MS = 300;  // 66 EEPROM bytes (PARAM_DEFAULTS) x 3.4 ms + margin

// Numeric value of a message type or error code.
inline uint8_t v(MsgType t) { return static_cast<uint8_t>(t); }
inline uint8_t v(Error e) { return static_cast<uint8_t>(e); }
inline uint8_t v(proto::State s) { return static_cast<uint8_t>(s); }

// Increment a saturating 16-bit counter.
inline void sat_inc(uint16_t& c) {
    if (c != 0xFFFF) ++c;
}

// Row of a request type in the generated legality table, or -1 for a non-request.
int8_t request_row(uint8_t type) {
    for (uint8_t i = 0; i < proto::REQUEST_COUNT; ++i) {
        if (UK_READ_U8(&proto::REQUEST_TYPES[i]) == type) return static_cast<int8_t>(i);
    }
    return -1;
}

// Payload length limits of each request, in the row order of proto::REQUEST_TYPES.
const uint8_t REQUEST_LEN[proto::REQUEST_COUNT][2] UK_PROGMEM = {
    {msg::hello::LEN_MIN, msg::hello::LEN_MAX},
    {msg::ping::LEN_MIN, msg::ping::LEN_MAX},
    {msg::status_get::LEN_MIN, msg::status_get::LEN_MAX},
    {msg::upload_begin::LEN_MIN, msg::upload_begin::LEN_MAX},
    {msg::upload_data::LEN_MIN, msg::upload_data::LEN_MAX},
    {msg::upload_commit::LEN_MIN, msg::upload_commit::LEN_MAX},
    {msg::upload_abort::LEN_MIN, msg::upload_abort::LEN_MAX},
    {msg::run::LEN_MIN, msg::run::LEN_MAX},
    {msg::stop::LEN_MIN, msg::stop::LEN_MAX},
    {msg::estop::LEN_MIN, msg::estop::LEN_MAX},
    {msg::clear_fault::LEN_MIN, msg::clear_fault::LEN_MAX},
    {msg::param_get::LEN_MIN, msg::param_get::LEN_MAX},
    {msg::param_set::LEN_MIN, msg::param_set::LEN_MAX},
    {msg::param_defaults::LEN_MIN, msg::param_defaults::LEN_MAX},
};

// Whether a payload length is within the limits of request row `row`.
bool length_ok(int8_t row, uint8_t len) {
    return len >= UK_READ_U8(&REQUEST_LEN[row][0]) && len <= UK_READ_U8(&REQUEST_LEN[row][1]);
}

// Requests that are executed again when they arrive as duplicates.
bool read_only(uint8_t type) {
    return type == v(MsgType::PING) || type == v(MsgType::STATUS_GET) ||
           type == v(MsgType::PARAM_GET);
}

// Requests served before a matching HELLO (without sequence checks).
bool sessionless(uint8_t type) {
    return type == v(MsgType::PING) || type == v(MsgType::STATUS_GET) ||
           type == v(MsgType::STOP) || type == v(MsgType::ESTOP);
}

// Upload requests: an error NAK on one of them discards the staged upload.
bool upload_request(uint8_t type) {
    return type >= v(MsgType::UPLOAD_BEGIN) && type <= v(MsgType::UPLOAD_ABORT);
}

}  // namespace

// State to return to when no upload or run is active.
uint8_t Device::idle_state() const {
    return store_.table_len() ? v(proto::State::READY) : v(proto::State::IDLE);
}

// Read serial bytes into the frame parser; while a request waits, only watch them for an ESTOP.
void Device::service_rx() {
    if (pending_ != P_NONE) return watch_rx();
    watch_.push(0);  // the parser is at a frame boundary whenever a request starts to wait
    for (uint8_t n = 0; n < FRAME_MAX_WIRE && pending_ == P_NONE; ++n) {
        const int16_t byte = hal::serial_read();
        if (byte < 0) return;
        const FrameEvent ev = parser_.push(static_cast<uint8_t>(byte));
        if (ev == FRAME_BAD) {
            sat_inc(rx_bad_frame_);
        } else if (ev == FRAME_BAD_CRC) {
            sat_inc(rx_bad_crc_);
        } else if (ev == FRAME_OK) {
            since_frame_ms_ = 0;
            on_frame(parser_.type(), parser_.seq(), parser_.payload(), parser_.payload_len());
        }
    }
}

// An ESTOP frame among the bytes behind a waiting request acts at once; the bytes stay unread,
// so that frame is parsed and answered in order later (its second estop() changes nothing).
void Device::watch_rx() {
    for (uint8_t n = 0; n < FRAME_MAX_WIRE; ++n) {
        const int16_t byte = hal::serial_peek();
        if (byte < 0) return;
        if (!watch_.push(static_cast<uint8_t>(byte))) continue;
        // A commit under way completes (its slot record may already be going to EEPROM).
        if (pending_ == P_COMMIT) state_ = v(proto::State::FAULT);
        estop();
    }
}

// A waiting request completes into `state`; after an ESTOP that came while it waited FAULT
// stays and what it staged is dropped, as if the ESTOP had come right after it.
UK_NOINLINE void Device::settle(uint8_t state) {
    if (state_ != v(proto::State::FAULT)) {
        state_ = state;
    } else {
        store_.upload_abort();
    }
}

// A valid frame: ESTOP first, then HELLO, the session rule and the sequence rule.
void Device::on_frame(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t len) {
    if (type == v(MsgType::ESTOP)) estop();
    reply_seq_ = seq;
    if (type == v(MsgType::HELLO)) {
        if (len < msg::hello::LEN_MIN || len > msg::hello::LEN_MAX) {
            reply_nak(v(Error::BAD_LENGTH), next_seq_);
            return;
        }
        next_seq_ = static_cast<uint8_t>(seq + 1u);
        gap_nak_sent_ = false;
        for (uint8_t i = 0; i < 8; ++i) results_[i].type = UNKNOWN_TYPE;
        reply_info(payload, len);
        return;
    }
    if (session_ != 1) {
        if (sessionless(type)) {
            remember_ = false;
            execute(type, seq, payload, len);
        } else {
            reply_nak(session_ == 0 ? v(Error::NO_SESSION) : v(Error::SCHEMA_MISMATCH), next_seq_);
        }
        return;
    }
    const uint8_t d = static_cast<uint8_t>(seq - next_seq_);
    if (d == 0) {
        next_seq_ = static_cast<uint8_t>(next_seq_ + 1u);
        gap_nak_sent_ = false;
        remember_ = true;
        execute(type, seq, payload, len);
    } else if (d >= 248 && results_[seq & 7u].type != UNKNOWN_TYPE) {
        answer_duplicate(type, seq, payload, len);
    } else if (!gap_nak_sent_) {
        gap_nak_sent_ = true;
        sat_inc(seq_gaps_);
        reply_nak(v(Error::SEQ_GAP), next_seq_);
    }
}

// A retransmitted request: read-only ones run again, others repeat their remembered outcome.
void Device::answer_duplicate(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t len) {
    if (read_only(type)) {
        remember_ = false;
        execute(type, seq, payload, len);
        return;
    }
    const Remembered& r = results_[seq & 7u];
    if (r.code != 0) {
        reply_nak(r.code, next_seq_);
    } else if (r.type == v(MsgType::PARAM_SET)) {
        reply_param(r.param_id);
    } else {
        reply_ack();
    }
}

// Execute a new request (or a read-only duplicate): legality, length, then the request itself.
void Device::execute(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t len) {
    pending_seq_ = seq;
    pending_type_ = type;
    pending_param_ = NO_PARAM;
    const int8_t row = request_row(type);
    if (row < 0) return finish(v(Error::UNKNOWN_MESSAGE));
    const uint8_t outcome = UK_READ_U8(&proto::LEGALITY[row][state_]);
    if (outcome == proto::OUTCOME_NOOP) return finish(0);
    if (outcome != proto::OUTCOME_OK) return finish(outcome);
    if (!length_ok(row, len)) return finish(v(Error::BAD_LENGTH));

    switch (static_cast<MsgType>(type)) {
        case MsgType::PING:
        case MsgType::ESTOP:  // already acted on in on_frame
            return finish(0);
        case MsgType::STATUS_GET:
            remember(0);
            return reply_status();
        case MsgType::UPLOAD_BEGIN:
        case MsgType::UPLOAD_DATA:
        case MsgType::PARAM_SET:
            pending_payload_ = payload;
            pending_len_ = len;
            if (type == v(MsgType::PARAM_SET)) {
                const int8_t idx = Params::index_of(payload[msg::param_set::OFF_PARAM_ID]);
                pending_param_ = payload[msg::param_set::OFF_PARAM_ID];
                if (idx < 0) return finish(v(Error::BAD_PARAM_ID));
                const int32_t value = proto::get_i32(payload + msg::param_set::OFF_VALUE);
                if (!Params::in_range(static_cast<uint8_t>(idx), value)) {
                    return finish(v(Error::OUT_OF_RANGE));
                }
                params_.set(static_cast<uint8_t>(idx), value);
                store_.reset_write_errors();
                pending_ = P_PARAM;
            } else {
                pending_ = type == v(MsgType::UPLOAD_BEGIN) ? P_BEGIN : P_DATA;
            }
            return service_pending();
        case MsgType::UPLOAD_COMMIT: {
            TableRequirements req;
            req.period_us = CONTROL_PERIOD_US;
            req.counts_per_rev = static_cast<uint16_t>(params_.get(proto::param::COUNTS_PER_REV));
            const uint8_t code = store_.upload_commit(req);
            if (code != 0) return finish(code);
            pending_ = P_COMMIT;
            return service_pending();
        }
        case MsgType::UPLOAD_ABORT:
            store_.upload_abort();
            state_ = idle_state();
            return finish(0);
        case MsgType::RUN:
            if (!run_start(payload)) return;
            return finish(0);
        case MsgType::STOP:
            state_ = v(proto::State::STOPPING);
            return finish(0);
        case MsgType::CLEAR_FAULT: {
            const uint16_t cleared = faults_;
            faults_ = 0;
            state_ = idle_state();
            queue_event(static_cast<uint8_t>(proto::Event::FAULT_CLEARED), cleared);
            return finish(0);
        }
        case MsgType::PARAM_GET: {
            const uint8_t id = payload[msg::param_get::OFF_PARAM_ID];
            if (Params::index_of(id) < 0) return finish(v(Error::BAD_PARAM_ID));
            remember(0);
            return reply_param(id);
        }
        case MsgType::PARAM_DEFAULTS:
            params_.set_defaults();
            store_.reset_write_errors();
            pending_len_ = 0;
            pending_ = P_PARAM;
            return service_pending();
        default:
            return finish(v(Error::UNKNOWN_MESSAGE));
    }
}

// Advance a request that waits on the EEPROM writer (or on room in the TX ring).
void Device::service_pending() {
    switch (pending_) {
        case P_NONE:
            return;
        case P_SEND:
            if (flush_reply()) pending_ = P_NONE;
            return;
        case P_BEGIN: {
            const uint8_t code = store_.upload_begin(proto::get_u16(pending_payload_),
                                                     proto::get_u32(pending_payload_ + 2));
            if (code == STORE_BUSY) return;
            pending_ = P_NONE;
            if (code == 0) settle(v(proto::State::RECEIVING));
            return finish(code);
        }
        case P_DATA:
            if (pending_len_ != 0) {
                const uint8_t code = store_.upload_data(pending_payload_, pending_len_);
                if (code == STORE_BUSY) return;
                if (code != 0) {
                    pending_ = P_NONE;
                    return finish(code);
                }
                pending_len_ = 0;
            }
            if (store_.busy()) return;
            pending_ = P_NONE;
            return finish(store_.write_errors() ? v(Error::STORAGE_ERROR) : 0);
        case P_COMMIT:
            if (store_.commit_state() == COMMIT_DONE) {
                pending_ = P_NONE;
                settle(v(proto::State::READY));
                return finish(0);
            }
            if (store_.commit_state() == COMMIT_FAILED) {
                pending_ = P_NONE;
                return finish(store_.commit_error());
            }
            return;
        case P_PARAM:
            if (pending_len_ != 0xFF) {
                if (!store_.params_save(params_.values(), Params::count())) return;
                pending_len_ = 0xFF;
            }
            if (store_.busy()) return;
            pending_ = P_NONE;
            return finish(store_.write_errors() ? v(Error::STORAGE_ERROR) : 0);
    }
}

// Remember a request's result for duplicate detection (new requests in a session only).
void Device::remember(uint8_t code) {
    if (!remember_) return;
    Remembered& r = results_[pending_seq_ & 7u];
    r.type = pending_type_;
    r.code = code;
    r.param_id = pending_param_;
}

// Complete the current request with result `code`: remember it, apply the upload-refusal rule,
// and send ACK, PARAM_VALUE or NAK.
void Device::finish(uint8_t code) {
    remember(code);
    reply_seq_ = pending_seq_;
    if (code != 0) {
        if (upload_request(pending_type_) && state_ == v(proto::State::RECEIVING)) upload_refused();
        return reply_nak(code, next_seq_);
    }
    if (pending_type_ == v(MsgType::PARAM_SET)) return reply_param(pending_param_);
    reply_ack();
}

// A refused upload message discards the staged bytes (protocol/spec.md section 3).
void Device::upload_refused() {
    store_.upload_abort();
    state_ = idle_state();
}

// RUN: check the named table, start the executor and the controllers; false after a NAK.
bool Device::run_start(const uint8_t* payload) {
    const uint32_t crc = proto::get_u32(payload + msg::run::OFF_TABLE_CRC32);
    if (store_.table_len() == 0) {
        finish(v(Error::NO_TABLE));
        return false;
    }
    if (crc != store_.table_crc32()) {
        finish(v(Error::TABLE_MISMATCH));
        return false;
    }
    const ByteSource src = store_.table_source();
    TableHeader h;
    parse_header(src, &h);
    if (h.counts_per_rev != params_.get(proto::param::COUNTS_PER_REV)) {
        finish(v(Error::TABLE_INVALID));
        return false;
    }
    if (h.period_us != CONTROL_PERIOD_US) {
        finish(v(Error::PERIOD_MISMATCH));
        return false;
    }
    exec_.start(src, h);
    exec_.prefetch();
    int32_t counts[2];
    hal::tick_counts(counts);
    for (uint8_t w = 0; w < 2; ++w) start_wheel(w, counts[w]);
    run_tick_ = 0;
    since_frame_ms_ = 0;
    telemetry_countdown_ = 1;
    telemetry_dropped_ = false;
    table_end_ = false;
    state_ = v(proto::State::RUNNING);
    hal::driver_enable(true);
    hal::led(true);
    queue_event(static_cast<uint8_t>(proto::Event::RUN_STARTED), static_cast<int32_t>(crc));
    return true;
}

// Encode a reply frame with the current reply seq and try to send it.
void Device::reply(uint8_t type, const uint8_t* payload, uint8_t len) {
    reply_len_ = encode_frame(type, reply_seq_, payload, len, reply_buf_);
    if (!flush_reply()) pending_ = P_SEND;
}

// Move the encoded reply into the TX ring if it fits whole.
bool Device::flush_reply() {
    if (reply_len_ == 0) return true;
    if (hal::serial_tx_free() < reply_len_) return false;
    for (uint8_t i = 0; i < reply_len_; ++i) hal::serial_write(reply_buf_[i]);
    reply_len_ = 0;
    return true;
}

// NAK with an error code and the seq the device expects next.
void Device::reply_nak(uint8_t code, uint8_t next_seq) {
    uint8_t p[msg::nak::LEN_MAX];
    p[msg::nak::OFF_ERROR] = code;
    p[msg::nak::OFF_NEXT_SEQ] = next_seq;
    reply(v(MsgType::NAK), p, sizeof p);
}

// INFO: identity, capacities and whether the host's version and schema hash match ours.
void Device::reply_info(const uint8_t* hello, uint8_t len) {
    (void)len;
    const bool match = hello[msg::hello::OFF_PROTOCOL_VERSION] == proto::PROTOCOL_VERSION &&
                       proto::get_u32(hello + msg::hello::OFF_SCHEMA_HASH) == proto::SCHEMA_HASH;
    session_ = match ? 1 : 2;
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
    store_u32(p + msg::status::OFF_RUN_TICK, run_tick_);
    store_u32(p + msg::status::OFF_UPTIME_MS, uptime_ms_);
    store_u16(p + msg::status::OFF_RX_BAD_CRC, rx_bad_crc_);
    store_u16(p + msg::status::OFF_RX_BAD_FRAME, rx_bad_frame_);
    store_u16(p + msg::status::OFF_RX_OVERFLOW, hal::serial_rx_overruns());
    store_u16(p + msg::status::OFF_SEQ_GAPS, seq_gaps_);
    reply(v(MsgType::STATUS), p, sizeof p);
}

// PARAM_VALUE with the current value of a (valid) parameter id.
void Device::reply_param(uint8_t param_id) {
    uint8_t p[msg::param_value::LEN_MAX];
    p[msg::param_value::OFF_PARAM_ID] = param_id;
    const int8_t idx = Params::index_of(param_id);
    store_u32(p + msg::param_value::OFF_VALUE, static_cast<uint32_t>(idx < 0 ? 0 : params_.at(static_cast<uint8_t>(idx))));
    reply(v(MsgType::PARAM_VALUE), p, sizeof p);
}

}  // namespace uk
