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
    run_.tick = 0;
    motors_off();
    load_params();
    for (uint8_t w = 0; w < 2; ++w) start_wheel(w, 0);  // with the parameters just loaded
    if (!store_.boot()) faults_ |= proto::fault_bit::TABLE_CORRUPT;
    const uint8_t cause = hal::reset_cause();
    if (cause & MCUSR_WATCHDOG) faults_ |= proto::fault_bit::WATCHDOG_RESET;
    state_ = idle_state();
    // A lone delimiter first: it ends any half frame a reset cut short in the host's receiver
    // (protocol/spec.md section 2), so the EVENT BOOT that follows is received intact.
    hal::serial_write(proto::DELIMITER);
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

// See device.h.
void Device::loop_once() {
    hal::watchdog_kick();
    store_.poll();
    uint8_t missed = 0;
    if (hal::take_tick(&missed)) control_tick(missed);
    if (tel_.due) {
        tel_.due = false;
        send_telemetry(tel_.flags);
    }
    if (state_ == v(proto::State::RUNNING)) exec_.prefetch();
    service_pending();
    service_rx();
    flush_events();
}

}  // namespace uk
