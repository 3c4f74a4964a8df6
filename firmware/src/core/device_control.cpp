// Device boot, main-loop pass, control tick, safety and telemetry.
#include "config.h"
#include "../hal/hal.h"
#include "device.h"
#include "fixed.h"
#include "proto.h"

namespace uk {
namespace {

using proto::MsgType;
using proto::State;
namespace msg = proto::msg;

const uint8_t MCUSR_WATCHDOG = 0x08;                                          // WDRF

// Numeric value of a state or event.
inline uint8_t v(State s) { return static_cast<uint8_t>(s); }
inline uint8_t v(proto::Event e) { return static_cast<uint8_t>(e); }

// Move a Q16 rate towards zero by `step` (STOP ramp), never past zero.
inline int32_t ramp_to_zero(int32_t rate, int32_t step) {
    if (rate > 0) return rate > step ? rate - step : 0;
    if (rate < 0) return rate < -step ? rate + step : 0;
    return 0;
}

// One wheel's stall timer after its controller ran: counts the time it is driven at stall_pwm or
// more without moving; true once that reaches stall_time_ms.
inline bool stall_step(WheelRun& s, uint16_t stall_time_ms, int16_t stall_pwm) {
    const int16_t mag = s.pwm < 0 ? static_cast<int16_t>(-s.pwm) : s.pwm;
    if (s.moved != 0 || s.pwm == 0 || mag < stall_pwm) {
        s.stall_ms = 0;
        return false;
    }
    s.stall_ms = static_cast<uint16_t>(s.stall_ms + TICK_MS);
    return s.stall_ms >= stall_time_ms;
}

// Bits 32..63 as int32: the integer counts of a 2^-32 count position.
inline int32_t counts_of(const U64& p) { return static_cast<int32_t>(p.hi); }

}  // namespace

// See device.h.
void Device::boot(const Identity& id) {
    id_ = id;
    parser_.reset();
    session_ = 0;
    next_seq_ = 0;
    gap_nak_sent_ = false;
    for (uint8_t i = 0; i < 8; ++i) results_[i].type = 0xFF;
    pending_ = P_NONE;
    remember_ = false;
    reply_len_ = 0;
    async_seq_ = 0;
    event_count_ = 0;
    faults_ = 0;
    uptime_ms_ = 0;
    since_frame_ms_ = 0;
    rx_bad_crc_ = rx_bad_frame_ = seq_gaps_ = 0;
    run_tick_ = 0;
    telemetry_due_ = false;
    motors_off();
    int32_t stored[PARAMS_MAX];
    const ParamsLoad loaded = store_.params_load(stored, Params::count());
    if (loaded != PARAMS_LOADED || !params_.assign(stored)) {
        params_.set_defaults();
        // A blank block (new board, magic absent) is not corrupt: defaults, silently.
        if (loaded != PARAMS_ABSENT) faults_ |= proto::fault_bit::PARAMS_CORRUPT;
    }
    for (uint8_t w = 0; w < 2; ++w) start_wheel(w, 0);  // with the parameters just loaded
    if (!store_.boot()) faults_ |= proto::fault_bit::TABLE_CORRUPT;
    const uint8_t cause = hal::reset_cause();
    if (cause & MCUSR_WATCHDOG) faults_ |= proto::fault_bit::WATCHDOG_RESET;
    state_ = idle_state();
    // A lone delimiter first: it ends any half frame a reset cut short in the host's receiver
    // (protocol/spec.md section 2), so the EVENT BOOT that follows is received intact.
    hal::serial_write(0);
    queue_event(v(proto::Event::BOOT), cause);
}

// See device.h.
void Device::loop_once() {
    hal::watchdog_kick();
    store_.poll();
    uint8_t missed = 0;
    if (hal::take_tick(&missed)) control_tick(missed);
    if (telemetry_due_) {
        telemetry_due_ = false;
        send_telemetry(telemetry_flags_);
    }
    if (state_ == static_cast<uint8_t>(State::RUNNING)) exec_.prefetch();
    service_pending();
    service_rx();
    flush_events();
}

// A wheel's run state at RUN (or boot): controller reset, gains and polarity taken from params_.
void Device::start_wheel(uint8_t wheel, int32_t counts) {
    WheelRun& s = wheel_[wheel];
    s.in = ControllerInput{0, 0, 0, 0};
    s.ctl.reset();
    s.gains = params_.gains(wheel);
    s.counts_prev = counts;
    s.pwm = s.duty = 0;
    s.moved = 0;
    s.stall_ms = 0;
    const int32_t polarity = params_.get(proto::param::POLARITY);
    s.invert = static_cast<uint8_t>((polarity >> wheel) & 1u) | static_cast<uint8_t>(((polarity >> (wheel + 2u)) & 1u) << 1);
}

// Write one wheel's command (the duty its control tick computed) to the motor driver.
void Device::drive(uint8_t wheel, const WheelRun& s) { hal::motor_write(wheel, s.duty); }

// Both motors off and the driver in standby.
void Device::motors_off() {
    wheel_[0].pwm = wheel_[1].pwm = 0;
    hal::driver_enable(false);
    hal::led(false);
}

// Latch fault bits: motors off, FAULT, EVENT FAULT_RAISED with the new bits.
void Device::raise_fault(uint16_t bits) {
    const uint16_t fresh = static_cast<uint16_t>(bits & ~faults_);
    faults_ |= bits;
    motors_off();
    if (state_ == v(State::RECEIVING)) store_.upload_abort();
    state_ = v(State::FAULT);
    if (fresh) queue_event(v(proto::Event::FAULT_RAISED), fresh);
}

// ESTOP: motors off at once, in every state.
void Device::estop() { raise_fault(proto::fault_bit::ESTOP); }

// Queue an EVENT (state and faults are taken when it is sent); drops it if the queue is full.
void Device::queue_event(uint8_t code, int32_t detail) {
    if (event_count_ == 4) return;
    events_[event_count_].code = code;
    events_[event_count_].detail = detail;
    ++event_count_;
}

// Send queued EVENTs while the TX ring has room for a whole frame.
void Device::flush_events() {
    while (event_count_ != 0 && hal::serial_tx_free() >= FRAME_MAX_WIRE) {
        uint8_t p[msg::event::LEN_MAX];
        p[msg::event::OFF_CODE] = events_[0].code;
        p[msg::event::OFF_STATE] = state_;
        store_u16(p + msg::event::OFF_FAULT_BITS, faults_);
        store_u32(p + msg::event::OFF_TICK, run_tick_);
        store_u32(p + msg::event::OFF_DETAIL, static_cast<uint32_t>(events_[0].detail));
        uint8_t wire[FRAME_MAX_WIRE];
        const uint8_t n = encode_frame(static_cast<uint8_t>(MsgType::EVENT), async_seq_++, p, sizeof p, wire);
        for (uint8_t i = 0; i < n; ++i) hal::serial_write(wire[i]);
        for (uint8_t i = 1; i < event_count_; ++i) events_[i - 1] = events_[i];
        --event_count_;
    }
}

// TELEMETRY of this tick, skipped (and flagged in the next one) when the TX ring is too full.
void Device::send_telemetry(uint8_t flags) {
    uint8_t p[msg::telemetry::LEN_MAX];
    if (telemetry_dropped_) flags |= proto::telemetry_bit::TX_DROPPED;
    store_u32(p + msg::telemetry::OFF_TICK, run_tick_);
    p[msg::telemetry::OFF_STATE] = state_;
    p[msg::telemetry::OFF_FLAGS] = flags;
    const uint8_t base[2] = {msg::telemetry::OFF_LEFT_REF_COUNTS, msg::telemetry::OFF_RIGHT_REF_COUNTS};
    for (uint8_t w = 0; w < 2; ++w) {
        uint8_t* q = p + base[w];
        const WheelRun& s = wheel_[w];
        store_u32(q + 0, static_cast<uint32_t>(counts_of(exec_.raw_position(w))));
        store_u32(q + 4, static_cast<uint32_t>(s.in.meas_counts));
        store_u32(q + 8, static_cast<uint32_t>(s.in.ref_rate_q16));
        store_u32(q + 12, static_cast<uint32_t>(s.in.meas_rate_q16));
        store_u16(q + 16, static_cast<uint16_t>(s.pwm));
    }
    uint8_t wire[FRAME_MAX_WIRE];
    const uint8_t n = encode_frame(static_cast<uint8_t>(MsgType::TELEMETRY), async_seq_, p, sizeof p, wire);
    if (hal::serial_tx_free() < static_cast<uint16_t>(n + reply_len_)) {
        telemetry_dropped_ = true;
        return;
    }
    ++async_seq_;
    telemetry_dropped_ = false;
    for (uint8_t i = 0; i < n; ++i) hal::serial_write(wire[i]);
}

// The run is over (STOP ramp or end-of-table ramp reached zero): motors off, READY, EVENT.
void Device::end_run() {
    motors_off();
    state_ = idle_state();
    queue_event(v(proto::Event::STOPPED), static_cast<int32_t>(run_tick_));
}

// One control tick: measure, advance the executor or the STOP ramp, control, check safety.
void Device::control_tick(uint8_t missed) {
    hal::scope_pin(true);
    for (uint8_t i = 0; i <= missed; ++i) uptime_ms_ += TICK_MS;  // no multiply routine
    const bool running = state_ == v(State::RUNNING);
    const bool stopping = state_ == v(State::STOPPING);
    if (!running && !stopping) {
        hal::scope_pin(false);
        return;
    }
    int32_t counts[2];
    hal::tick_counts(counts);
    if (missed) {
        raise_fault(proto::fault_bit::TICK_OVERRUN);
        hal::scope_pin(false);
        return;
    }
    ++run_tick_;
    bool ramp_done = false;
    WheelExecutor* ex = nullptr;  // without it, the references are set here: the STOP ramp
    if (running && exec_.begin_tick()) {
        ex = exec_.wheels();
    } else {  // (RUNNING never outlives the table: the tick that runs its last tick stops it)
        const int32_t step = params_.get(proto::param::STOP_RAMP);
        for (uint8_t w = 0; w < 2; ++w) {
            ControllerInput& in = wheel_[w].in;
            in.ref_rate_q16 = ramp_to_zero(in.ref_rate_q16, step);
            in.ref_pos_q16 = exec_.coast(w, in.ref_rate_q16);
        }
        ramp_done = wheel_[0].in.ref_rate_q16 == 0 && wheel_[1].in.ref_rate_q16 == 0;
    }
    tick_wheels(wheel_, ex, counts);
    uint16_t fault_bits = 0;
    const uint16_t stall_time_ms = static_cast<uint16_t>(params_.get(proto::param::STALL_TIME_MS));
    if (stall_time_ms != 0) {
        const int16_t stall_pwm = static_cast<int16_t>(params_.get(proto::param::STALL_PWM));
        if (stall_step(wheel_[0], stall_time_ms, stall_pwm)) fault_bits = proto::fault_bit::STALL_LEFT;
        if (stall_step(wheel_[1], stall_time_ms, stall_pwm)) fault_bits |= proto::fault_bit::STALL_RIGHT;
    } else {
        wheel_[0].stall_ms = wheel_[1].stall_ms = 0;
    }
    const uint16_t link_timeout = static_cast<uint16_t>(params_.get(proto::param::LINK_TIMEOUT_MS));
    if (link_timeout != 0) {
        if (since_frame_ms_ < 0xFFFF - TICK_MS) since_frame_ms_ = static_cast<uint16_t>(since_frame_ms_ + TICK_MS);
        // since_frame_ms_ counts whole ticks from the one after the frame; the frame arrived up
        // to a tick before that, so at least link_timeout_ms has passed once it exceeds the
        // timeout by a tick (spec section 8: "for that long").
        if (since_frame_ms_ >= static_cast<uint32_t>(link_timeout) + TICK_MS) fault_bits |= proto::fault_bit::LINK_TIMEOUT;
    }
    uint8_t flags = static_cast<uint8_t>((wheel_[0].ctl.sat_dir != 0 ? proto::telemetry_bit::SAT_LEFT : 0u) |
                                         (wheel_[1].ctl.sat_dir != 0 ? proto::telemetry_bit::SAT_RIGHT : 0u));
    const bool table_done_now = running && exec_.finished();
    if (table_done_now) table_end_ = true;
    if (table_end_) flags |= proto::telemetry_bit::TABLE_END;
    bool send = ramp_done || fault_bits != 0;  // the last tick of a run always reports
    const uint8_t divider = static_cast<uint8_t>(params_.get(proto::param::TELEMETRY_DIVIDER));
    if (divider != 0 && --telemetry_countdown_ == 0) {
        telemetry_countdown_ = divider;
        send = true;
    }
    // A run that ends this tick turns the motors off instead of driving them.
    if (fault_bits) {
        raise_fault(fault_bits);
    } else if (ramp_done) {
        end_run();
    } else {
        drive(0, wheel_[0]);
        drive(1, wheel_[1]);
        if (table_done_now) {
            queue_event(v(proto::Event::TABLE_DONE), static_cast<int32_t>(run_tick_));
            state_ = v(State::STOPPING);
        }
    }
    // Formatting and queueing TELEMETRY is I/O, done by loop_once() right after the tick.
    if (send) {
        telemetry_flags_ = flags;
        telemetry_due_ = true;
    }
    hal::scope_pin(false);
}

}  // namespace uk
