// Device boot and the main-loop pass that runs its units in turn.
#include "../hal/hal.h"
#include "device.h"
#include "device_util.h"
#include "proto.h"

namespace uk {
namespace {

const uint8_t MCUSR_WATCHDOG = 0x08;  // WDRF: the reset cause bit of a watchdog reset

}  // namespace

// See device.h.
void Device::boot(const Identity& id) {
    id_ = id;
    parser_.reset();
    link_reset();
    req_.pending = P_NONE;
    telemetry_reset();
    faults_ = 0;
    uptime_ms_ = 0;
    upload_heard_ms_ = 0;
    run_.tick = 0;
    run_.table_done = false;
    stream_.total = 0;
    stream_.flags = 0;
    motors_off();
    run_.drive.timed_out = false;
    load_params();
    // The serial port starts at the stored rate (the default 115200 after corrupt parameters).
    hal::serial_begin(static_cast<uint32_t>(params_.get(proto::param::BAUD)));
    apply_wiring();
    for (uint8_t w = 0; w < 2; ++w) start_wheel(w, 0);  // with the parameters just loaded
    if (!store_.boot()) faults_ |= proto::fault_bit::TABLE_CORRUPT;
    const uint8_t cause = hal::reset_cause();
    if (cause & MCUSR_WATCHDOG) faults_ |= proto::fault_bit::WATCHDOG_RESET;
    state_ = idle_state();
    // An ESTOP latched before the reset or power cycle: FAULT until ESTOP_CLEAR.
    if (store_.latch_boot()) {
        faults_ |= proto::fault_bit::ESTOP;
        state_ = v(proto::State::FAULT);
    }
    // A lone delimiter first: it ends any half frame a reset cut short in the host's receiver
    // (protocol/spec.md section 2), so the EVENT BOOT that follows is received intact.
    const uint8_t delimiter = proto::DELIMITER;
    hal::serial_write(&delimiter, 1);
    queue_event(v(proto::Event::BOOT), cause);
    // Out before any reply: a HELLO that reached the receive ring while the stored table and
    // parameters were being checked must not be answered ahead of the BOOT it follows.
    flush_events();
}

// The stored parameters, or the defaults (PARAMS_CORRUPT unless the block is simply absent).
void Device::load_params() {
    int32_t stored[PARAMS_MAX];
    const ParamsLoad loaded = store_.params_load(stored, Params::count());
    if (loaded == PARAMS_LOADED && params_.assign(stored)) return;
    params_.set_defaults();
    // A blank block (new board, magic absent) is not corrupt: defaults, silently.
    if (loaded != PARAMS_ABSENT) faults_ |= proto::fault_bit::PARAMS_CORRUPT;
}

// See device.h. A due tick runs between every two steps, and the steps that can take long
// (receiving, events) yield to it between frames, so that it starts within one step of its time.
void Device::loop_once() {
    hal::watchdog_kick();
    run_due_tick();
    store_.poll();
    prefetch();
    run_due_tick();
    service_pending();
    run_due_tick();
    service_rx();
    watch_upload();
    run_due_tick();
    flush_events();
}

// An upload that has gone quiet (no upload frame for UPLOAD_IDLE_TIMEOUT_MS while no upload
// request waits on the EEPROM) is dropped as UPLOAD_ABORT would drop it, with EVENT
// UPLOAD_TIMEOUT (protocol/spec.md section 3). Main loop only: it reads the uptime the tick
// keeps, in 16 bits (the timeout is shorter than their wrap).
void Device::watch_upload() {
    const uint16_t now = static_cast<uint16_t>(uptime_ms_);
    const bool writing = req_.pending >= P_BEGIN && req_.pending <= P_COMMIT;  // EEPROM waits
    if (state_ != v(proto::State::RECEIVING) || writing) {
        upload_heard_ms_ = now;  // not uploading, or busy writing the upload: not quiet
        return;
    }
    if (static_cast<uint16_t>(now - upload_heard_ms_) <= proto::UPLOAD_IDLE_TIMEOUT_MS) return;
    const int32_t received = store_.upload_received();
    store_.upload_abort();
    state_ = idle_state();
    queue_event(v(proto::Event::UPLOAD_TIMEOUT), received);
}

// The control tick when one is due, then the TELEMETRY it asks for. One due within the guard
// time is waited for (hal::await_tick), so that it starts a fixed time after its interrupt: the
// loop's phase (set by when the host's last bytes arrived) does not move it.
void Device::run_due_tick() {
    hal::await_tick();
    uint8_t missed = 0;
    if (!hal::take_tick(&missed)) return;
    // The tick never decodes the table: whatever the loop's last prefetch left is decoded now
    // (nothing, unless a step since took a whole tick period).
    prefetch();
    control_tick(missed);
    after_tick();
    if (!tel_.due) return;
    tel_.due = false;
    send_telemetry(tel_.flags);
}

}  // namespace uk
