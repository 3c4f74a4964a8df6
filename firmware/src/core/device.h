// The device: state machine and request dispatcher of protocol/spec.md, the control tick
// (executor -> controller -> motors), safety (STOP ramp, ESTOP, end of table, stall, link
// timeout, tick overrun, fault bits, events) and telemetry. Everything runs from the main loop;
// interrupts only count encoder edges, time the tick and move serial bytes.
#ifndef UK_DEVICE_H
#define UK_DEVICE_H

#include <stdint.h>

#include "controller.h"
#include "executor.h"
#include "fixed.h"
#include "frame.h"
#include "params.h"
#include "store.h"
#include "wheel.h"

namespace uk {

// Build-time identity reported by INFO.
struct Identity {
    uint8_t board;           // proto::Board value
    uint32_t mcu_signature;  // 0x00SSSSSS or 0
    uint32_t build_id;
    uint16_t rx_window_bytes;
};

class Device {
public:
    // After hal::init(): load parameters and the stored table, queue EVENT BOOT.
    void boot(const Identity& id);
    // One pass of the main loop: EEPROM writer, control tick when due, serial input, events.
    void loop_once();

    // Introspection for tests.
    uint8_t state() const { return state_; }
    uint16_t fault_bits() const { return faults_; }
    const Params& params() const { return params_; }
    const Store& store() const { return store_; }
    int16_t pwm(uint8_t wheel) const { return wheel_[wheel & 1u].pwm; }
    uint32_t run_tick() const { return run_tick_; }

private:
    enum Pending : uint8_t { P_NONE = 0, P_BEGIN, P_DATA, P_COMMIT, P_PARAM, P_SEND };
    struct Remembered {
        uint8_t type;
        uint8_t code;
        uint8_t param_id;
    };
    struct Event {
        uint8_t code;
        int32_t detail;
    };

    // Link layer and dispatch (device_link.cpp).
    void service_rx();
    void on_frame(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t len);
    void execute(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t len);
    void answer_duplicate(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t len);
    void serve_read_only(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t len);
    void service_pending();
    void finish(uint8_t code);
    void remember(uint8_t code);
    void reply(uint8_t type, const uint8_t* payload, uint8_t len);
    void reply_ack() { reply(static_cast<uint8_t>(0x40), nullptr, 0); }
    void reply_nak(uint8_t code, uint8_t next_seq);
    void reply_info(const uint8_t* hello, uint8_t len);
    void reply_status();
    void reply_param(uint8_t param_id);
    bool flush_reply();
    void upload_refused();
    uint8_t idle_state() const;
    bool run_start(const uint8_t* payload);

    // Control, safety and telemetry (device_control.cpp).
    UK_NOINLINE void control_tick(uint8_t missed);
    void start_wheel(uint8_t wheel, int32_t counts);
    void drive(uint8_t wheel, const WheelRun& s);
    void motors_off();
    void raise_fault(uint16_t bits);
    void estop();
    void queue_event(uint8_t code, int32_t detail);
    void flush_events();
    void send_telemetry(uint8_t flags);
    void end_run();

    Identity id_;
    Params params_;
    Store store_;
    Executor exec_;
    FrameParser parser_;

    // While a request waits: the ESTOP watch over the bytes behind it (device_link.cpp).
    void watch_rx();
    void settle(uint8_t state);
    EstopWatch watch_;

    // Link state.
    uint8_t session_;  // 0 none, 1 ok, 2 schema mismatch
    uint8_t next_seq_;
    bool gap_nak_sent_;
    Remembered results_[8];
    Pending pending_;
    bool remember_;
    uint8_t pending_seq_;
    uint8_t pending_type_;
    uint8_t pending_param_;
    uint8_t pending_len_;
    const uint8_t* pending_payload_;  // points into parser_ (not fed while a request is pending)
    uint8_t reply_seq_;
    uint8_t reply_buf_[FRAME_MAX_WIRE];
    uint8_t reply_len_;
    uint8_t async_seq_;
    Event events_[4];
    uint8_t event_count_;

    // Device state.
    uint8_t state_;
    uint16_t faults_;
    uint32_t uptime_ms_;
    uint16_t since_frame_ms_;
    uint16_t rx_bad_crc_;
    uint16_t rx_bad_frame_;
    uint16_t seq_gaps_;

    // Run state.
    uint32_t run_tick_;
    WheelRun wheel_[2];
    uint8_t telemetry_countdown_;
    bool telemetry_dropped_;
    bool telemetry_due_;
    uint8_t telemetry_flags_;
    bool table_end_;
};

}  // namespace uk

#endif  // UK_DEVICE_H
