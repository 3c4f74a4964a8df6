// Device dispatcher: the legality table, the length limits and the requests of protocol/spec.md
// section 4, each beside its handler; requests that wait on the EEPROM writer are polled here
// and answered once their bytes are written and read back.
#include "../hal/hal.h"
#include "config.h"
#include "device.h"
#include "device_util.h"
#include "proto.h"

namespace uk {
namespace {

using proto::Error;
using proto::MsgType;
namespace msg = proto::msg;

// Whether a payload length is within the generated limits of the request in row `row`.
bool length_ok(uint8_t row, uint8_t len) {
    return len >= UK_READ_U8(&proto::REQUEST_LEN_MIN[row]) &&
           len <= UK_READ_U8(&proto::REQUEST_LEN_MAX[row]);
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

// Execute a new request (or a read-only duplicate): legality, length, then the request itself.
void Device::execute(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t len) {
    req_.seq = seq;
    req_.type = type;
    req_.param_id = NO_PARAM;
    const uint8_t row = proto::request_index(type);
    if (row == proto::REQUEST_COUNT) return finish(v(Error::UNKNOWN_MESSAGE));
    const uint8_t outcome = UK_READ_U8(&proto::LEGALITY[row][state_]);
    if (outcome == proto::OUTCOME_NOOP) return finish(0);
    if (outcome != proto::OUTCOME_OK) return finish(outcome);
    if (!length_ok(row, len)) return finish(v(Error::BAD_LENGTH));
    handle(type, payload, len);
}

// A legal request of a valid length: its handler.
void Device::handle(uint8_t type, const uint8_t* payload, uint8_t len) {
    switch (static_cast<MsgType>(type)) {
        case MsgType::PING:
        case MsgType::ESTOP:  // already acted on in on_frame
            return finish(0);
        case MsgType::STATUS_GET:
            remember(0);
            return reply_status();
        case MsgType::UPLOAD_BEGIN:
            return wait_for(P_BEGIN, payload, len);
        case MsgType::UPLOAD_DATA:
            return wait_for(P_DATA, payload, len);
        case MsgType::UPLOAD_COMMIT:
            return on_upload_commit();
        case MsgType::UPLOAD_ABORT:
            return on_upload_abort();
        case MsgType::STREAM_BEGIN:
            return on_stream_begin(payload);
        case MsgType::STREAM_DATA:
            return on_stream_data(payload, len);
        case MsgType::RUN:
            return on_run(payload);
        case MsgType::STOP:
            return on_stop();
        case MsgType::DRIVE:
            return on_drive(payload);
        case MsgType::CLEAR_FAULT:
            return on_clear_fault();
        case MsgType::ESTOP_CLEAR:
            return on_estop_clear();
        case MsgType::PARAM_GET:
            return on_param_get(payload);
        case MsgType::PARAM_SET:
            return on_param_set(payload);
        case MsgType::PARAM_DEFAULTS:
            return on_param_defaults();
        default:
            return finish(v(Error::UNKNOWN_MESSAGE));
    }
}

// Let the request wait on the EEPROM writer (its payload stays in the parser meanwhile).
void Device::wait_for(Pending pending, const uint8_t* payload, uint8_t len) {
    req_.payload = payload;
    req_.len = len;
    req_.queued = false;
    req_.pending = pending;
    service_pending();
}

// PARAM_SET: id and range checked, the value set in RAM, then saved with all the others.
void Device::on_param_set(const uint8_t* payload) {
    req_.param_id = payload[msg::param_set::OFF_PARAM_ID];
    const int8_t idx = Params::index_of(req_.param_id);
    if (idx < 0) return finish(v(Error::BAD_PARAM_ID));
    const int32_t value = proto::get_i32(payload + msg::param_set::OFF_VALUE);
    if (!Params::in_range(static_cast<uint8_t>(idx), value)) return finish(v(Error::OUT_OF_RANGE));
    params_.set(static_cast<uint8_t>(idx), value);
    apply_wiring();
    store_.reset_write_errors();
    wait_for(P_PARAM, payload, 0);
}

// The `driver` parameter and the encoder swap (polarity bit 5) to the HAL, at boot and whenever
// parameters change (the motors are off in every state that allows that).
void Device::apply_wiring() {
    hal::motor_driver(static_cast<uint8_t>(params_.get(proto::param::DRIVER)));
    hal::encoder_swap((params_.get(proto::param::POLARITY) & POLARITY_SWAP_ENCODERS) != 0);
}

// UPLOAD_COMMIT: the staged table's checks, then the slot record (written while polled).
void Device::on_upload_commit() {
    TableRequirements req;
    req.period_us = CONTROL_PERIOD_US;
    req.counts_per_rev = static_cast<uint16_t>(params_.get(proto::param::COUNTS_PER_REV));
    const uint8_t code = store_.upload_commit(req);
    if (code != 0) return finish(code);
    wait_for(P_COMMIT, nullptr, 0);
}

// UPLOAD_ABORT: drop the staged bytes.
void Device::on_upload_abort() {
    store_.upload_abort();
    state_ = idle_state();
    finish(0);
}

// RUN: check the named table against the stored one and the device, then start it.
void Device::on_run(const uint8_t* payload) {
    const uint32_t crc = proto::get_u32(payload + msg::run::OFF_TABLE_CRC32);
    TableHeader h;
    const uint8_t code = run_refusal(h, crc);
    if (code != 0) return finish(code);
    stream_close();  // a stored table's run
    const ByteSource src = store_.table_source();
    run_start(src, h, crc, src.size);
    finish(0);
}

// Why RUN is refused (0: it is not), with the stored table's header in h once there is one.
uint8_t Device::run_refusal(TableHeader& h, uint32_t crc) {
    if (store_.table_len() == 0) return v(Error::NO_TABLE);
    if (crc != store_.table_crc32()) return v(Error::TABLE_MISMATCH);
    parse_header(store_.table_source(), &h);
    if (h.counts_per_rev != params_.get(proto::param::COUNTS_PER_REV)) {
        return v(Error::TABLE_INVALID);
    }
    if (h.period_us != CONTROL_PERIOD_US) return v(Error::PERIOD_MISMATCH);
    return 0;
}

// Start the executor (bytes [0, limit) readable), the controllers and the run's telemetry:
// RUNNING, EVENT RUN_STARTED.
void Device::run_start(const ByteSource& src, const TableHeader& h, uint32_t crc, uint16_t limit) {
    exec_.start(src, h);
    exec_.set_limit(limit);
    exec_.prefetch();
    motion_start(v(proto::State::RUNNING));
    queue_event(v(proto::Event::RUN_STARTED), static_cast<int32_t>(crc));
}

// The start of a run or a drive: controllers from rest at the current counts, ticks, telemetry
// and link timer from 0, motors enabled, `state`.
void Device::motion_start(uint8_t state) {
    int32_t counts[2];
    hal::tick_counts(counts);  // also forgets encoder overruns from before the run
    for (uint8_t w = 0; w < 2; ++w) start_wheel(w, counts[w]);
    run_.tick = 0;
    link_.since_frame_ms = 0;
    tel_.countdown = 1;
    tel_.dropped = false;
    run_.table_end = false;
    run_.table_done = false;
    run_.drive.timed_out = false;
    state_ = state;
    hal::driver_enable(true);
    hal::led(true);
}

// DRIVE: bounds and mode checked, then DRIVING from IDLE or READY (no table: the executor only
// integrates the references), or the new setpoints; either way the hold restarts.
void Device::on_drive(const uint8_t* payload) {
    const uint8_t code = drive_refusal(payload);
    if (code != 0) return finish(code);
    if (state_ != v(proto::State::DRIVING)) {
        exec_.clear();
        run_.drive.mode = payload[msg::drive::OFF_MODE];
        motion_start(v(proto::State::DRIVING));
    }
    run_.drive.target[0] = proto::get_i32(payload + msg::drive::OFF_LEFT);
    run_.drive.target[1] = proto::get_i32(payload + msg::drive::OFF_RIGHT);
    run_.drive.hold_ms = proto::get_u16(payload + msg::drive::OFF_HOLD_MS);
    run_.drive.since_ms = 0;
    if (open_loop()) open_loop_setpoints();
    finish(0);
}

// Why a DRIVE is refused (0: it is not): a mode, hold_ms or setpoint out of its bounds
// (OUT_OF_RANGE), or the other mode while DRIVING (ILLEGAL_STATE: STOP first).
uint8_t Device::drive_refusal(const uint8_t* payload) const {
    const uint8_t mode = payload[msg::drive::OFF_MODE];
    int32_t limit = proto::PWM_FULL_SCALE;
    if (mode == v(proto::DriveMode::RATE)) {
        limit = proto::DRIVE_RATE_MAX_Q16;
    } else if (mode != v(proto::DriveMode::PWM)) {
        return v(Error::OUT_OF_RANGE);
    }
    const uint16_t hold = proto::get_u16(payload + msg::drive::OFF_HOLD_MS);
    if (hold == 0 || hold > proto::DRIVE_HOLD_MS_MAX) return v(Error::OUT_OF_RANGE);
    const uint8_t at[2] = {msg::drive::OFF_LEFT, msg::drive::OFF_RIGHT};
    for (uint8_t w = 0; w < 2; ++w) {
        const int32_t value = proto::get_i32(payload + at[w]);
        if (value > limit || value < -limit) return v(Error::OUT_OF_RANGE);
    }
    if (state_ == v(proto::State::DRIVING) && mode != run_.drive.mode) {
        return v(Error::ILLEGAL_STATE);
    }
    return 0;
}

// STOP (legal while RUNNING or DRIVING): the ramp to zero; an open-loop drive stops at once.
void Device::on_stop() {
    if (open_loop() || filling()) {  // (a stream still filling: nothing moved yet)
        end_run(v(proto::Event::STOPPED));
        return finish(0);
    }
    begin_stop();
    finish(0);
}

// CLEAR_FAULT: refused while the ESTOP is latched (that takes ESTOP_CLEAR), else out of FAULT.
void Device::on_clear_fault() {
    if (faults_ & proto::fault_bit::ESTOP) return finish(v(Error::FAULT_ACTIVE));
    leave_fault(v(proto::Event::FAULT_CLEARED));
    finish(0);
}

// The fault bits go, the state returns to idle, `event` with the old bits.
void Device::leave_fault(uint8_t event) {
    const uint16_t cleared = faults_;
    faults_ = 0;
    state_ = idle_state();
    queue_event(event, cleared);
}

// ESTOP_CLEAR: release the latch in EEPROM, then (poll_latch) leave FAULT.
void Device::on_estop_clear() {
    store_.reset_write_errors();
    store_.latch_request(false);
    wait_for(P_LATCH, nullptr, 0);
}

// PARAM_GET: PARAM_VALUE of a known id.
void Device::on_param_get(const uint8_t* payload) {
    const uint8_t id = payload[msg::param_get::OFF_PARAM_ID];
    if (Params::index_of(id) < 0) return finish(v(Error::BAD_PARAM_ID));
    remember(0);
    reply_param(id);
}

// PARAM_DEFAULTS: every parameter to its default, then saved.
void Device::on_param_defaults() {
    params_.set_defaults();
    apply_wiring();
    store_.reset_write_errors();
    wait_for(P_PARAM, nullptr, 0);
}

// Advance a request that waits on the EEPROM writer (or on room in the TX ring).
void Device::service_pending() {
    switch (req_.pending) {
        case P_NONE:
            return;
        case P_SEND:
            if (flush_reply()) req_.pending = P_NONE;
            return;
        case P_BEGIN:
            return poll_begin();
        case P_DATA:
            return poll_data();
        case P_COMMIT:
            return poll_commit();
        case P_PARAM:
            return poll_params();
        case P_LATCH:
            return poll_latch();
        case P_STREAM:
            return poll_stream();
        case P_STREAM_DATA:
            return poll_stream_data();
    }
}

// UPLOAD_BEGIN: invalidate the spare slot's record once the writer has room; RECEIVING.
void Device::poll_begin() {
    const uint8_t code =
        store_.upload_begin(proto::get_u16(req_.payload + msg::upload_begin::OFF_TOTAL_LEN),
                            proto::get_u32(req_.payload + msg::upload_begin::OFF_CRC32));
    if (code == STORE_BUSY) return;
    req_.pending = P_NONE;
    if (code == 0) settle(v(proto::State::RECEIVING));
    finish(code);
}

// UPLOAD_DATA: queue the chunk once the writer has room, answer once it is written.
void Device::poll_data() {
    if (!req_.queued) {
        const uint8_t code =
            store_.upload_data(req_.payload + msg::upload_data::OFF_DATA, req_.len);
        if (code == STORE_BUSY) return;
        if (code != 0) {
            req_.pending = P_NONE;
            return finish(code);
        }
        req_.queued = true;
    }
    if (store_.busy()) return;
    req_.pending = P_NONE;
    finish(store_.write_errors() ? v(Error::STORAGE_ERROR) : 0);
}

// UPLOAD_COMMIT: answer once the slot record is written (or the commit failed).
void Device::poll_commit() {
    if (store_.commit_state() == COMMIT_DONE) {
        req_.pending = P_NONE;
        settle(v(proto::State::READY));
        return finish(0);
    }
    if (store_.commit_state() == COMMIT_FAILED) {
        req_.pending = P_NONE;
        return finish(store_.commit_error());
    }
}

// PARAM_SET / PARAM_DEFAULTS: queue the parameter block once the writer has room, answer once
// it is written.
void Device::poll_params() {
    if (!req_.queued) {
        if (!store_.params_save(params_.values(), Params::count())) return;
        req_.queued = true;
    }
    if (store_.busy()) return;
    req_.pending = P_NONE;
    const bool ok = store_.write_errors() == 0;
    store_.params_written(ok);
    // The EEPROM holds parameters the host wrote again: no longer the defaults of a bad block.
    if (ok) faults_ &= static_cast<uint16_t>(~proto::fault_bit::PARAMS_CORRUPT);
    finish(ok ? 0 : v(Error::STORAGE_ERROR));
}

// ESTOP_CLEAR: answer once the released latch is written and read back. An ESTOP that came
// meanwhile wins (as if it came right after): FAULT and the latch stay, the ACK changes nothing.
void Device::poll_latch() {
    if (store_.latch_wanted()) req_.queued = true;
    if (!store_.latch_settled()) return;
    req_.pending = P_NONE;
    if (store_.write_errors() != 0) {
        store_.latch_request(true);  // not released: the latch is written again, still latched
        return finish(v(Error::STORAGE_ERROR));
    }
    if (!req_.queued) leave_fault(v(proto::Event::ESTOP_CLEARED));
    finish(0);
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

// Complete the current request with result `code`: remember it, apply the upload-refusal rule
// (a refused upload message discards the staged bytes, spec section 3), and send ACK,
// PARAM_VALUE or NAK.
void Device::finish(uint8_t code) {
    remember(code);
    link_.reply_seq = req_.seq;
    if (code != 0) {
        if (upload_request(req_.type) && state_ == v(proto::State::RECEIVING)) {
            store_.upload_abort();
            state_ = idle_state();
        }
        return reply_nak(code, link_.next_seq);
    }
    if (req_.type == v(MsgType::PARAM_SET)) return reply_param(req_.param_id);
    reply_ack();
}

}  // namespace uk
