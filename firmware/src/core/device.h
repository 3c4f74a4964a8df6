// The device of protocol/spec.md, in five units that each keep their own state:
//   link       (device_link.cpp)      sequence numbers, duplicates, gaps, sessions, replies;
//   dispatch   (device_dispatch.cpp)  legality, lengths, the requests, EEPROM waits;
//   control    (device_control.cpp)   the control tick (executor -> controller -> motors) and
//                                     safety (STOP ramp, ESTOP, end of table, stall, link
//                                     timeout, tick overrun, fault bits);
//   telemetry  (device_telemetry.cpp) TELEMETRY frames and the EVENT queue;
//   stream     (device_stream.cpp)    streamed runs: a table's bytes queued and checked as they
//                                     arrive, the executor fed from the queue, underruns.
// device.cpp boots them and runs the main-loop pass. Everything runs from the main loop;
// interrupts only count encoder edges, time the tick and move serial bytes.
#ifndef UK_DEVICE_H
#define UK_DEVICE_H

#include <stdint.h>

#include "controller.h"
#include "executor.h"
#include "fixed.h"
#include "frame.h"
#include "params.h"
#include "proto.h"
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

// Link: whether a HELLO opened a session, and whether its version and schema hash matched.
enum class Session : uint8_t { NONE = 0, OK = 1, SCHEMA_MISMATCH = 2 };

// Link: remembered results, one per seq of the host's window (slot = seq mod RESULT_SLOTS).
static const uint8_t RESULT_SLOTS = proto::LINK_MAX_WINDOW_FRAMES;
static_assert((RESULT_SLOTS & (RESULT_SLOTS - 1u)) == 0, "result slots: a power of two");

// Link: the outcome of an executed request, for answering its duplicates.
struct Remembered {
    uint8_t type;  // UNKNOWN_TYPE: nothing remembered in this slot
    uint8_t code;
    uint8_t param_id;
};

// Link state (device_link.cpp).
struct LinkState {
    Session session;
    uint8_t next_seq;
    bool gap_nak_sent;  // one SEQ_GAP NAK per gap
    bool remember;      // the request being executed is new in a session: remember its result
    Remembered results[RESULT_SLOTS];
    uint8_t reply_seq;  // seq the next reply carries
    uint8_t reply_len;  // encoded reply waiting for room in the TX ring (0: none)
    uint8_t reply_buf[FRAME_MAX_WIRE];
    uint16_t since_frame_ms;  // since the last valid frame (link timeout)
    uint16_t rx_bad_crc;
    uint16_t rx_bad_frame;
    uint16_t seq_gaps;
};

// Dispatch: what the request being executed waits for.
enum Pending : uint8_t {
    P_NONE = 0,
    P_BEGIN,
    P_DATA,
    P_COMMIT,
    P_PARAM,
    P_LATCH,
    P_SEND,
    P_STREAM,
    P_STREAM_DATA
};

// Dispatch state (device_dispatch.cpp): the request being executed.
struct RequestState {
    Pending pending;
    bool queued;  // its EEPROM writes are queued (UPLOAD_DATA, PARAM_SET, PARAM_DEFAULTS)
                  // or, for ESTOP_CLEAR, an ESTOP came while it waited
    uint8_t seq;
    uint8_t type;
    uint8_t param_id;
    uint8_t len;
    const uint8_t* payload;  // points into the parser (not fed while a request is pending)
};

// Control state: the streamed setpoints of DRIVING (on_drive sets them, the tick follows them).
struct DriveState {
    uint8_t mode;       // proto::DriveMode
    int32_t target[2];  // RATE: Q16.16 counts/tick; PWM: PWM_FULL_SCALE units, within pwm_limit
    int16_t duty[2];    // PWM: the commands in timer counts, motor polarity applied
    int8_t sat[2];      // PWM: +1 / -1 where the setpoint was clamped to pwm_limit, else 0
    uint16_t hold_ms;   // the last DRIVE's hold_ms
    uint16_t since_ms;  // whole ticks since the last DRIVE, in ms (saturating)
    bool timed_out;     // RATE: the tick just run expired the hold (after_tick stops)
};

// Control state (device_control.cpp): the run (a table's, or a drive's).
struct RunState {
    uint32_t tick;  // ticks since RUN (or the DRIVE that began DRIVING), the current one included
    WheelRun wheel[2];
    bool table_end;        // the executor is past the table's last tick
    bool table_done;       // the tick just run ran the table's last tick (after_tick ends it)
    int32_t stop_step[2];  // STOPPING: each wheel's ramp step, Q16.16 counts/tick per tick
    uint8_t stop_ticks;    // STOPPING: ticks since the ramp began (deadline)
    DriveState drive;
};

// Stream state (device_stream.cpp): a streamed run's table, whose bytes wait in the stream queue
// (the EEPROM writer's ring, idle during a run) and are checked by the upload's validator.
struct StreamState {
    uint16_t total;     // the table's size; 0: no stream open
    uint16_t received;  // bytes taken (STREAM_DATA acknowledged)
    uint16_t freed;     // bytes before the executor's read position: out of the queue
    uint16_t base;      // table offset of ring byte 0: a multiple of the ring's size <= freed
    uint32_t crc;       // STREAM_BEGIN's crc32
    uint8_t lowest;     // fewest bytes queued since the run started, while bytes were missing
    uint8_t fed;        // bytes of the STREAM_DATA being checked that the validator has taken
    uint8_t flags;      // SF_* (device_stream.cpp)
};

// Telemetry: an EVENT waiting to be sent, stamped with the run tick it happened in (state and
// faults are taken when it is sent).
struct Event {
    uint8_t code;
    int32_t detail;
    uint32_t tick;
};

// Telemetry: EVENTs the queue holds; further ones are dropped (STATUS keeps the faults).
static const uint8_t EVENT_SLOTS = 4;

// Telemetry state (device_telemetry.cpp).
struct TelemetryState {
    uint8_t async_seq;  // seq of the next TELEMETRY or EVENT
    uint8_t event_count;
    Event events[EVENT_SLOTS];
    uint8_t countdown;  // ticks to the next TELEMETRY of the divider
    bool dropped;       // a TELEMETRY did not fit the TX ring since the last one sent
    bool due;           // the tick just run asks for a TELEMETRY
    uint8_t flags;      // its flags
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
    int16_t pwm(uint8_t wheel) const { return run_.wheel[wheel & 1u].pwm; }
    uint32_t run_tick() const { return run_.tick; }

private:
    // Boot and the main loop (device.cpp).
    void load_params();
    void run_due_tick();
    void watch_upload();

    // Link (device_link.cpp).
    void link_reset();
    void service_rx();
    void watch_rx();
    void on_frame(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t len);
    void on_hello(uint8_t seq, const uint8_t* payload, uint8_t len);
    void on_sessionless(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t len);
    void on_sequenced(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t len);
    void answer_duplicate(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t len);
    void remember(uint8_t code);
    void reply(uint8_t type, const uint8_t* payload, uint8_t len);
    bool flush_reply();
    void reply_ack();
    void reply_nak(uint8_t code, uint8_t next_seq);
    void reply_info(const uint8_t* hello);
    void reply_status();
    void reply_param(uint8_t param_id);

    // Dispatch (device_dispatch.cpp).
    void execute(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t len);
    void handle(uint8_t type, const uint8_t* payload, uint8_t len);
    void wait_for(Pending pending, const uint8_t* payload, uint8_t len);
    void on_param_set(const uint8_t* payload);
    void on_upload_commit();
    void on_upload_abort();
    void on_run(const uint8_t* payload);
    void on_drive(const uint8_t* payload);
    uint8_t drive_refusal(const uint8_t* payload) const;
    void on_stop();
    void on_clear_fault();
    void on_estop_clear();
    void leave_fault(uint8_t event);
    void on_param_get(const uint8_t* payload);
    void on_param_defaults();
    uint8_t run_refusal(TableHeader& h, uint32_t crc);
    UK_NOINLINE void run_start(const ByteSource& src, const TableHeader& h, uint32_t crc,
                               uint16_t limit);
    void motion_start(uint8_t state);
    void apply_wiring();
    void service_pending();
    void poll_begin();
    void poll_data();
    void poll_commit();
    void poll_params();
    void poll_latch();
    void finish(uint8_t code);
    void settle(uint8_t state);
    uint8_t idle_state() const;

    // Streamed runs (device_stream.cpp).
    void on_stream_begin(const uint8_t* payload);
    void poll_stream();
    void on_stream_data(const uint8_t* payload, uint8_t len);
    void poll_stream_data();
    uint8_t stream_checks();
    void stream_start();
    void stream_refuse(uint8_t code);
    void stream_close();
    uint16_t stream_room() const;
    uint16_t stream_readable() const;
    bool filling() const;
    void prefetch();
    uint8_t* stream_slot(uint16_t offset);
    static uint8_t stream_read(const void* device, uint16_t offset);
    UK_NOINLINE void underrun();
    void underrun_fault();

    // Control and safety (device_control.cpp).
    UK_NOINLINE void control_tick(uint8_t missed);
    void run_step(uint8_t missed);
    void begin_stop();
    bool stop_ramp_step();
    bool drive_references();
    bool drive_step();
    void open_loop_step();
    void open_loop_setpoints();
    bool drive_hold_expired();
    bool open_loop() const;
    void write_motors();
    uint16_t stall_faults();
    uint16_t following_error_faults();
    uint16_t link_timeout_faults();
    void conclude_tick(uint16_t fault_bits, bool ramp_done, bool table_done_now, bool expired);
    void after_tick();
    void start_wheel(uint8_t wheel, int32_t counts);
    void motors_off();
    void raise_fault(uint16_t bits);
    void estop();
    void end_run(uint8_t event);

    // Telemetry and events (device_telemetry.cpp).
    void telemetry_reset();
    void schedule_telemetry(bool last_tick);
    void send_telemetry(uint8_t flags);
    void queue_event(uint8_t code, int32_t detail);
    void flush_events();
    bool tx_room(uint8_t wire_len, bool reply) const;

    Identity id_;
    Params params_;
    Store store_;
    Executor exec_;
    FrameParser parser_;
    EstopWatch watch_;  // while a request waits: the ESTOP watch over the bytes behind it

    // Device state, shared by the units.
    uint8_t state_;  // proto::State
    uint16_t faults_;
    uint32_t uptime_ms_;
    uint16_t upload_heard_ms_;  // low 16 bits of the uptime the upload was last heard from

    LinkState link_;
    RequestState req_;
    RunState run_;
    TelemetryState tel_;
    StreamState stream_;
};

}  // namespace uk

#endif  // UK_DEVICE_H
