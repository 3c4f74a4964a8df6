// Device control: the control tick (measure, executor, STOP ramp or DRIVE setpoints, controllers,
// motors) and the safety rules around it (stall, link timeout, tick overrun, end of table, DRIVE
// hold, faults, ESTOP).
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

// Move a Q16 rate towards `target` by at most `step` (RATE-mode DRIVE), never past it.
inline int32_t slew_toward(int32_t rate, int32_t target, int32_t step) {
    if (rate < target) return target - rate > step ? rate + step : target;
    if (rate > target) return rate - target > step ? rate - step : target;
    return rate;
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
    stream_close();
    if (state_ == v(State::RECEIVING)) store_.upload_drop();  // the ESTOP latch goes next
    state_ = v(State::FAULT);
    if (fresh) queue_event(v(proto::Event::FAULT_RAISED), fresh);
}

// ESTOP: motors off at once, in every state; the main loop then latches it in EEPROM (store_).
void Device::estop() {
    raise_fault(fault_bit::ESTOP);
    store_.latch_request(true);
}

// The run is over (a ramp reached zero: STOPPED; an open-loop drive stopped or its hold ran out:
// STOPPED, DRIVE_TIMEOUT): motors off, READY or IDLE, the EVENT with the ticks run.
void Device::end_run(uint8_t event) {
    motors_off();
    stream_close();
    state_ = idle_state();
    queue_event(event, static_cast<int32_t>(run_.tick));
}

// True while PWM-mode DRIVE setpoints drive the motors open loop.
bool Device::open_loop() const {
    return state_ == v(State::DRIVING) && run_.drive.mode == v(proto::DriveMode::PWM);
}

// Each wheel's duty to its driver channel (polarity bit 4: the left wheel's to the right one).
// Constant channels in each call, which the AVR's motor_write is specialised for.
UK_ALWAYS_INLINE void Device::write_motors() {
    const int16_t left = run_.wheel[0].duty;
    const int16_t right = run_.wheel[1].duty;
    if (static_cast<uint8_t>(params_.get(proto::param::POLARITY)) & POLARITY_SWAP_MOTORS) {
        hal::motor_write(hal::RIGHT, left);
        hal::motor_write(hal::LEFT, right);
    } else {
        hal::motor_write(hal::LEFT, left);
        hal::motor_write(hal::RIGHT, right);
    }
}

// One control tick: the uptime, and in a run the run's step; the scope pin frames it. The serial
// interrupts wait until it is done (they would add up to ~300 cycles under a flood of requests).
void Device::control_tick(uint8_t missed) {
    hal::serial_hold(true);
    hal::scope_pin(true);
    for (uint8_t i = 0; i <= missed; ++i) uptime_ms_ += TICK_MS;  // no multiply routine
    // (a streamed run still filling its queue has not started: no tick runs)
    if ((state_ == v(State::RUNNING) && !filling()) || state_ == v(State::STOPPING) ||
        state_ == v(State::DRIVING))
        run_step(missed);
    hal::scope_pin(false);
    hal::serial_hold(false);
}

// A tick of a run: measure, executor, STOP ramp or DRIVE setpoints, controllers (open loop:
// the PWM setpoints instead), safety checks, telemetry, then the motors driven or the run ended.
// A missed tick is an overrun.
UK_ALWAYS_INLINE void Device::run_step(uint8_t missed) {
    int32_t counts[2];
    const uint8_t overrun = hal::tick_counts(counts);  // by wheel (polarity bit 5: apply_wiring)
    if (missed) return raise_fault(fault_bit::TICK_OVERRUN);
    const bool running = state_ == v(State::RUNNING);
    const bool driving = state_ == v(State::DRIVING);
    ++run_.tick;
    // Without the executor's wheels the references are the STOP ramp's or the DRIVE's (RUNNING
    // never outlives the table: the tick that runs its last tick stops it). A starved executor
    // (a segment not decoded in time: prefetch() runs before every tick, so a stored table never
    // starves; a streamed one whose bytes did not arrive does) stops the run with the STOP ramp
    // from this tick on, and FAULT with UNDERRUN at standstill.
    const Executor::Tick step = running ? exec_.begin_tick() : Executor::TICK_ENDED;
    if (step == Executor::TICK_STARVED) underrun();
    WheelExecutor* ex = step == Executor::TICK_RUN ? exec_.wheels() : nullptr;
    const bool ramp_done = ex ? false : driving ? drive_references() : stop_ramp_step();
    tick_wheels(run_.wheel, ex, counts);
    const bool expired = driving && drive_step();
    uint16_t fault_bits = stall_faults();
    if (overrun) fault_bits |= fault_bit::ENCODER_OVERRUN;
    // The ramp ends within STOP_RAMP_TICKS by construction; should it not, the deadline does.
    if (!running && !driving && ++run_.stop_ticks > proto::STOP_DEADLINE_TICKS)
        fault_bits |= fault_bit::STOP_TIMEOUT;
    fault_bits |= following_error_faults();
    fault_bits |= link_timeout_faults();
    const bool table_done_now = running && exec_.finished();
    if (table_done_now) run_.table_end = true;
    // The last tick of a run (or of a drive) always reports.
    schedule_telemetry(ramp_done || fault_bits != 0 || expired);
    conclude_tick(fault_bits, ramp_done, table_done_now, expired);
}

// DRIVING references: RATE slews each reference rate toward its setpoint by stop_ramp and the
// position integrates it; PWM has none (rate 0, the position stays 0). False: no ramp ends.
UK_NOINLINE bool Device::drive_references() {
    const bool rate = run_.drive.mode == v(proto::DriveMode::RATE);
    const int32_t step = params_.get(proto::param::STOP_RAMP);
    for (uint8_t w = 0; w < 2; ++w) {
        ControllerInput& in = run_.wheel[w].in;
        in.ref_rate_q16 = rate ? slew_toward(in.ref_rate_q16, run_.drive.target[w], step) : 0;
        in.ref_pos_q8 = exec_.coast(w, in.ref_rate_q16);
    }
    return false;
}

// PWM-mode setpoints as the tick uses them, computed when a DRIVE arrives (not in the tick):
// each clamped to pwm_limit (the saturation telemetry reports), in timer counts with the motor
// polarity applied.
void Device::open_loop_setpoints() {
    DriveState& d = run_.drive;
    for (uint8_t w = 0; w < 2; ++w) {
        const WheelRun& s = run_.wheel[w];
        const int32_t limit = s.gains.pwm_limit;
        d.sat[w] = 0;
        if (d.target[w] > limit) {
            d.target[w] = limit;
            d.sat[w] = 1;
        } else if (d.target[w] < -limit) {
            d.target[w] = -limit;
            d.sat[w] = -1;
        }
        d.duty[w] = duty_of(static_cast<int16_t>(d.target[w]), s.invert);
    }
}

// DRIVING after the controllers ran: the open-loop commands (PWM mode), then the hold timer;
// true once the last DRIVE's hold has expired. Out of line: a table's ticks do not pay for it.
UK_NOINLINE bool Device::drive_step() {
    if (run_.drive.mode == v(proto::DriveMode::PWM)) open_loop_step();
    return drive_hold_expired();
}

// PWM-mode DRIVING after the controllers ran (they only measured): each wheel's command is its
// setpoint (open_loop_setpoints); no position reference, so no following error.
UK_ALWAYS_INLINE void Device::open_loop_step() {
    for (uint8_t w = 0; w < 2; ++w) {
        WheelRun& s = run_.wheel[w];
        s.pwm = static_cast<int16_t>(run_.drive.target[w]);
        s.duty = run_.drive.duty[w];
        s.ctl.sat_dir = run_.drive.sat[w];
        s.follow_over = 0;
    }
}

// DRIVING: true once the last DRIVE's hold_ms has surely passed: since_ms counts whole ticks from
// the one after the DRIVE, which came up to a tick before that (as for the link timeout).
UK_ALWAYS_INLINE bool Device::drive_hold_expired() {
    uint16_t& since = run_.drive.since_ms;
    if (since < COUNTER_MAX - TICK_MS) since = static_cast<uint16_t>(since + TICK_MS);
    return since >= static_cast<uint32_t>(run_.drive.hold_ms) + TICK_MS;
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

// The end of a tick: a fault, the end of the ramp or an open-loop drive's expired hold turns the
// motors off instead of driving them; the tick that runs the table's last tick (or expires a
// RATE drive's hold) leaves the start of the ramp to after_tick.
UK_ALWAYS_INLINE void Device::conclude_tick(uint16_t fault_bits, bool ramp_done,
                                            bool table_done_now, bool expired) {
    if (fault_bits) return raise_fault(fault_bits);
    if (ramp_done && (stream_.flags & SF_UNDERRUN)) return underrun_fault();
    if (ramp_done) return end_run(v(proto::Event::STOPPED));
    if (expired && open_loop()) return end_run(v(proto::Event::DRIVE_TIMEOUT));
    write_motors();
    if (table_done_now) run_.table_done = true;
    if (expired) run_.drive.timed_out = true;
}

// Right after a tick (before its TELEMETRY): the end of the table (EVENT TABLE_DONE) or of a RATE
// drive's hold (EVENT DRIVE_TIMEOUT), and the STOP ramp from the next tick. Outside the tick's
// span: it changes none of this tick's outputs.
void Device::after_tick() {
    if (run_.drive.timed_out) {
        run_.drive.timed_out = false;
        queue_event(v(proto::Event::DRIVE_TIMEOUT), static_cast<int32_t>(run_.tick));
        return begin_stop();
    }
    if (!run_.table_done) return;
    run_.table_done = false;
    queue_event(v(proto::Event::TABLE_DONE), static_cast<int32_t>(run_.tick));
    begin_stop();
}

}  // namespace uk
