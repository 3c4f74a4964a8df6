// Device control: the control tick (measure, executor or STOP ramp, controllers, motors) and the
// safety rules around it (stall, link timeout, tick overrun, end of table, faults, ESTOP).
#include "../hal/hal.h"
#include "config.h"
#include "device.h"
#include "device_util.h"
#include "fixed.h"
#include "proto.h"

namespace uk {
namespace {

using proto::State;
namespace fault_bit = proto::fault_bit;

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

// The polarity bits of one wheel (parameter POLARITY: bit w its encoder, bit w + 2 its motor)
// as WheelRun::invert has them (bit 0 encoder, bit 1 motor).
inline uint8_t wheel_invert(int32_t polarity, uint8_t wheel) {
    const uint8_t encoder = static_cast<uint8_t>((polarity >> wheel) & 1u);
    const uint8_t motor = static_cast<uint8_t>((polarity >> (wheel + 2u)) & 1u);
    return static_cast<uint8_t>(encoder | (motor << 1));
}

}  // namespace

// A wheel's run state at RUN (or boot): controller reset, gains and polarity taken from params_.
void Device::start_wheel(uint8_t wheel, int32_t counts) {
    WheelRun& s = run_.wheel[wheel];
    s.in = ControllerInput{0, 0, 0, 0};
    s.ctl.reset();
    s.gains = params_.gains(wheel);
    s.counts_prev = counts;
    s.pwm = s.duty = 0;
    s.moved = 0;
    s.stall_ms = 0;
    s.invert = wheel_invert(params_.get(proto::param::POLARITY), wheel);
    s.follow_limit_q4 = params_.get(proto::param::FOLLOWING_ERROR_MAX) * 16;
    s.follow_over = 0;
}

// Both motors off and the driver in standby.
void Device::motors_off() {
    run_.wheel[0].pwm = run_.wheel[1].pwm = 0;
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
void Device::estop() { raise_fault(fault_bit::ESTOP); }

// The run is over (STOP ramp or end-of-table ramp reached zero): motors off, READY, EVENT.
void Device::end_run() {
    motors_off();
    state_ = idle_state();
    queue_event(v(proto::Event::STOPPED), static_cast<int32_t>(run_.tick));
}

// One control tick: the uptime, and in a run the run's step; the scope pin frames it. The serial
// interrupts wait until it is done (they would add up to ~300 cycles under a flood of requests).
void Device::control_tick(uint8_t missed) {
    hal::serial_hold(true);
    hal::scope_pin(true);
    for (uint8_t i = 0; i <= missed; ++i) uptime_ms_ += TICK_MS;  // no multiply routine
    if (state_ == v(State::RUNNING) || state_ == v(State::STOPPING)) run_step(missed);
    hal::scope_pin(false);
    hal::serial_hold(false);
}

// A tick of a run: measure, executor or STOP ramp, controllers, safety checks, telemetry, then
// the motors driven or the run ended. A missed tick is an overrun.
UK_ALWAYS_INLINE void Device::run_step(uint8_t missed) {
    int32_t counts[2];
    const uint8_t overrun = hal::tick_counts(counts);
    if (missed) return raise_fault(fault_bit::TICK_OVERRUN);
    const bool running = state_ == v(State::RUNNING);
    ++run_.tick;
    // Without the executor's wheels the references are the STOP ramp's (RUNNING never outlives
    // the table: the tick that runs its last tick stops it).
    WheelExecutor* ex = running && exec_.begin_tick() ? exec_.wheels() : nullptr;
    const bool ramp_done = ex ? false : stop_ramp_step();
    tick_wheels(run_.wheel, ex, counts);
    uint16_t fault_bits = stall_faults();
    if (overrun) fault_bits |= fault_bit::ENCODER_OVERRUN;
    // The ramp ends within STOP_RAMP_TICKS by construction; should it not, the deadline does.
    if (!running && ++run_.stop_ticks > proto::STOP_DEADLINE_TICKS)
        fault_bits |= fault_bit::STOP_TIMEOUT;
    fault_bits |= following_error_faults();
    fault_bits |= link_timeout_faults();
    const bool table_done_now = running && exec_.finished();
    if (table_done_now) run_.table_end = true;
    schedule_telemetry(ramp_done || fault_bits != 0);  // the last tick of a run always reports
    conclude_tick(fault_bits, ramp_done, table_done_now);
}

// STOPPING from the next tick: each wheel's ramp step is stop_ramp, or 4 ((|rate| >> 8) + 1)
// (more than |rate| / 64) when that is more, so that any rate reaches 0 within STOP_RAMP_TICKS:
// byte moves and two shifts, no division (this runs in the tick that ends a table).
void Device::begin_stop() {
    static_assert(proto::STOP_RAMP_TICKS == 64, "the shift below");
    state_ = v(State::STOPPING);
    run_.stop_ticks = 0;
    const int32_t ramp = params_.get(proto::param::STOP_RAMP);
    for (uint8_t w = 0; w < 2; ++w) {
        const int32_t r = run_.wheel[w].in.ref_rate_q16;
        const uint32_t mag = r < 0 ? 0u - static_cast<uint32_t>(r) : static_cast<uint32_t>(r);
        const int32_t fast = static_cast<int32_t>(((mag >> 8) + 1u) << 2);
        run_.stop_step[w] = fast > ramp ? fast : ramp;
    }
}

// STOP ramp: each reference rate one step closer to 0, the positions integrate it; true once
// both rates are 0.
UK_ALWAYS_INLINE bool Device::stop_ramp_step() {
    for (uint8_t w = 0; w < 2; ++w) {
        ControllerInput& in = run_.wheel[w].in;
        in.ref_rate_q16 = ramp_to_zero(in.ref_rate_q16, run_.stop_step[w]);
        in.ref_pos_q8 = exec_.coast(w, in.ref_rate_q16);
    }
    return run_.wheel[0].in.ref_rate_q16 == 0 && run_.wheel[1].in.ref_rate_q16 == 0;
}

// Stall bits of this tick (stall_time_ms 0: the check is off).
UK_ALWAYS_INLINE uint16_t Device::stall_faults() {
    WheelRun* const wheel = run_.wheel;
    const uint16_t stall_time_ms = static_cast<uint16_t>(params_.get(proto::param::STALL_TIME_MS));
    if (stall_time_ms == 0) {
        wheel[0].stall_ms = wheel[1].stall_ms = 0;
        return 0;
    }
    const int16_t stall_pwm = static_cast<int16_t>(params_.get(proto::param::STALL_PWM));
    uint16_t bits = 0;
    if (stall_step(wheel[0], stall_time_ms, stall_pwm)) bits = fault_bit::STALL_LEFT;
    if (stall_step(wheel[1], stall_time_ms, stall_pwm)) bits |= fault_bit::STALL_RIGHT;
    return bits;
}

// FOLLOWING_ERROR once a wheel's position error (the controller's, Q4) is beyond
// following_error_max counts: the control tick flags it in WheelRun::follow_over.
UK_ALWAYS_INLINE uint16_t Device::following_error_faults() {
    return (run_.wheel[0].follow_over | run_.wheel[1].follow_over) != 0 ? fault_bit::FOLLOWING_ERROR
                                                                        : 0;
}

// LINK_TIMEOUT once no valid frame came for link_timeout_ms (0: the check is off).
UK_ALWAYS_INLINE uint16_t Device::link_timeout_faults() {
    const uint16_t timeout = static_cast<uint16_t>(params_.get(proto::param::LINK_TIMEOUT_MS));
    if (timeout == 0) return 0;
    uint16_t& since = link_.since_frame_ms;
    if (since < COUNTER_MAX - TICK_MS) since = static_cast<uint16_t>(since + TICK_MS);
    // since_frame_ms counts whole ticks from the one after the frame; the frame arrived up to a
    // tick before that, so at least link_timeout_ms has passed once it exceeds the timeout by a
    // tick (spec section 8: "for that long").
    return since >= static_cast<uint32_t>(timeout) + TICK_MS ? fault_bit::LINK_TIMEOUT : 0;
}

// The end of a tick: a fault or the end of the ramp turns the motors off instead of driving
// them; the tick that runs the table's last tick leaves the start of the ramp to after_tick.
UK_ALWAYS_INLINE void Device::conclude_tick(uint16_t fault_bits, bool ramp_done,
                                            bool table_done_now) {
    if (fault_bits) return raise_fault(fault_bits);
    if (ramp_done) return end_run();
    hal::motor_write(0, run_.wheel[0].duty);
    hal::motor_write(1, run_.wheel[1].duty);
    if (table_done_now) run_.table_done = true;
}

// Right after a tick (before its TELEMETRY): the end of the table, EVENT TABLE_DONE and the STOP
// ramp from the next tick. Outside the tick's span: it changes none of this tick's outputs.
void Device::after_tick() {
    if (!run_.table_done) return;
    run_.table_done = false;
    queue_event(v(proto::Event::TABLE_DONE), static_cast<int32_t>(run_.tick));
    begin_stop();
}

}  // namespace uk
