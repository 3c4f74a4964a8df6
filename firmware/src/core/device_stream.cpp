// Streamed runs (protocol/spec.md section 3, "Streamed runs"): a table too large to store runs
// while its bytes arrive. They wait in the stream queue, the EEPROM writer's ring (nothing writes
// EEPROM during a run), and the upload's TableValidator (idle too) checks each STREAM_DATA chunk
// before the executor may read any of it; the executor reads the queue through a ByteSource that
// maps table offsets onto the ring, up to the readable limit, and the bytes before its read
// position leave the queue. A segment needed before its bytes arrived starves the executor: the
// STOP ramp, then FAULT with UNDERRUN.
#include "../hal/hal.h"
#include "config.h"
#include "device.h"
#include "device_util.h"
#include "proto.h"

namespace uk {
namespace {

using proto::Error;
namespace msg = proto::msg;

static_assert(Store::STREAM_RING_BYTES == proto::STREAM_QUEUE_BYTES,
              "the stream queue is the EEPROM writer's ring");
static const uint16_t QUEUE = proto::STREAM_QUEUE_BYTES;
static const uint8_t STREAM_DATA_FIXED = msg::stream_data::OFF_DATA;  // the offset field

}  // namespace

// The ring byte that holds table offset `offset`, one in [freed, freed + the ring's size): the
// queue's window, which `base` (a multiple of the ring's size) starts at most one ring before.
uint8_t* Device::stream_slot(uint16_t offset) {
    uint16_t i = static_cast<uint16_t>(offset - stream_.base);
    if (i >= QUEUE) i = static_cast<uint16_t>(i - QUEUE);
    return store_.stream_ring() + i;
}

// ByteSource::read over the queue (ctx: the device).
uint8_t Device::stream_read(const void* device, uint16_t offset) {
    return *const_cast<Device*>(static_cast<const Device*>(device))->stream_slot(offset);
}

// True while a streamed run fills its queue before the run starts (no tick, no prefetch).
bool Device::filling() const { return (stream_.flags & SF_FILLING) != 0; }

// Free bytes in the stream queue.
uint16_t Device::stream_room() const {
    return static_cast<uint16_t>(QUEUE - (stream_.received - stream_.freed));
}

// Bytes the executor may read: those taken, the last stream byte only once the whole table
// passed its checks (so a table whose CRC fails never runs its last segment).
uint16_t Device::stream_readable() const {
    if (stream_.flags & SF_CHECKED) return stream_.total;
    // the last stream byte: the table less its 4-byte CRC-32, less one
    const uint16_t hold = static_cast<uint16_t>(stream_.total - 5u);
    return stream_.received < hold ? stream_.received : hold;
}

// No stream any more (the run ended, faulted, or a stored table runs).
void Device::stream_close() {
    stream_.total = 0;
    stream_.flags = 0;
}

// STREAM_BEGIN: the length checked, then (poll_stream) the stream opened once no EEPROM write is
// in progress (the queue is the writer's ring).
void Device::on_stream_begin(const uint8_t* payload) {
    const uint32_t total = proto::get_u32(payload + msg::stream_begin::OFF_TOTAL_LEN);
    if (total < TABLE_MIN_BYTES || total > static_cast<uint32_t>(proto::STREAM_MAX_BYTES)) {
        return finish(v(Error::TOO_LARGE));
    }
    wait_for(P_STREAM, payload, 0);
}

// STREAM_BEGIN once the EEPROM writer is idle: an empty queue, RUNNING with the motors off.
void Device::poll_stream() {
    if (store_.busy()) return;
    req_.pending = P_NONE;
    if (state_ != v(proto::State::FAULT)) {  // (an ESTOP that came meanwhile wins)
        stream_.total =
            static_cast<uint16_t>(proto::get_u32(req_.payload + msg::stream_begin::OFF_TOTAL_LEN));
        stream_.crc = proto::get_u32(req_.payload + msg::stream_begin::OFF_CRC32);
        stream_.received = stream_.freed = stream_.base = 0;
        stream_.flags = SF_FILLING;
        store_.stream_check().begin(stream_.total);
        run_.tick = 0;
        state_ = v(proto::State::RUNNING);
    }
    finish(0);
}

// STREAM_DATA: taken whole, or refused STREAM_FULL changing nothing (not the next offset, or no
// room yet). The chunk goes into the queue at once and is checked a few bytes per main-loop pass
// (poll_stream_data: the validator takes ~45 us a byte, and a tick must not wait for a whole
// chunk); a chunk that fails a check ends the stream.
void Device::on_stream_data(const uint8_t* payload, uint8_t len) {
    if (stream_.total == 0 || (stream_.flags & SF_UNDERRUN)) {
        return finish(v(Error::ILLEGAL_STATE));  // a stored table's run
    }
    const uint8_t n = static_cast<uint8_t>(len - STREAM_DATA_FIXED);
    const uint32_t offset = proto::get_u32(payload + msg::stream_data::OFF_OFFSET);
    if (offset != stream_.received || n > stream_room()) return finish(v(Error::STREAM_FULL));
    if (n > stream_.total - stream_.received) return stream_refuse(v(Error::OVERFLOW));
    const uint8_t* data = payload + msg::stream_data::OFF_DATA;
    for (uint8_t i = 0; i < n; ++i) {
        *stream_slot(static_cast<uint16_t>(stream_.received + i)) = data[i];  // not readable yet
    }
    stream_.fed = 0;
    wait_for(P_STREAM_DATA, payload, n);
}

// STREAM_DATA being checked: the validator takes its bytes from the queue while no tick is near;
// once all are in, the chunk is taken (the one that fills the queue, or completes the table,
// starts the run) or refused. After an ESTOP (or an underrun) meanwhile it is acknowledged and
// changes nothing more, as if that had come right after it.
void Device::poll_stream_data() {
    TableValidator& check = store_.stream_check();
    while (stream_.fed < req_.len) {
        if (hal::tick_near()) return;  // the rest after the tick
        check.feed(*stream_slot(static_cast<uint16_t>(stream_.received + stream_.fed)));
        ++stream_.fed;
    }
    req_.pending = P_NONE;
    if (stream_.total == 0 || (stream_.flags & SF_UNDERRUN)) return finish(0);
    const uint8_t code = stream_checks();
    if (code != 0) return stream_refuse(code);
    if (stream_.flags & SF_CHECKED) {
        const int32_t lowest = filling() ? stream_.total : stream_.lowest;
        queue_event(v(proto::Event::STREAM_DONE), lowest);
    }
    if (filling() && (stream_room() == 0 || (stream_.flags & SF_CHECKED))) stream_start();
    finish(0);
}

// The checks of a chunk the validator has taken (0, or the refusal that ends the stream): the
// table's own so far, the header against the device once it is in, the CRC-32s at the end.
uint8_t Device::stream_checks() {
    const TableValidator& check = store_.stream_check();
    if (check.error() != TABLE_OK) return v(Error::TABLE_INVALID);
    if (check.header_done() && !(stream_.flags & SF_HEADER)) {
        stream_.flags |= SF_HEADER;
        if (check.counts_per_rev() != params_.get(proto::param::COUNTS_PER_REV)) {
            return v(Error::TABLE_INVALID);
        }
        if (check.period_us() != CONTROL_PERIOD_US) return v(Error::PERIOD_MISMATCH);
    }
    stream_.received = static_cast<uint16_t>(stream_.received + req_.len);
    if (stream_.received != stream_.total) return 0;
    const TableCheck result = check.finish(true);
    if (result == TABLE_CRC || check.body_crc32() != stream_.crc) return v(Error::CRC_MISMATCH);
    if (result != TABLE_OK) return v(Error::TABLE_INVALID);
    stream_.flags |= SF_CHECKED;
    return 0;
}

// A chunk failed its checks: before the run started the stream is dropped (nothing moved),
// after it the STOP ramp runs as for STOP; the chunk is refused with `code`.
void Device::stream_refuse(uint8_t code) {
    if (filling()) {
        stream_close();
        state_ = idle_state();
    } else {
        stream_close();
        begin_stop();
    }
    finish(code);
}

// The queue is full (or holds the whole table): the run starts as RUN starts a stored table.
void Device::stream_start() {
    ByteSource src;
    src.read = stream_read;
    src.ctx = this;
    src.size = stream_.total;
    TableHeader h;
    parse_header(src, &h);  // checked already, and still in the queue
    stream_.flags &= static_cast<uint8_t>(~SF_FILLING);
    run_start(src, h, stream_.crc, stream_readable());
    stream_.freed = exec_.read_offset();  // within the first ring: base stays 0
    stream_.lowest = static_cast<uint8_t>(stream_.received - stream_.freed);
}

// Between ticks while RUNNING: the executor decodes ahead; a stream's readable limit first, and
// afterwards what left its queue and the queue's low-water mark.
void Device::prefetch() {
    if (state_ != v(proto::State::RUNNING) || filling()) return;
    if (stream_.total == 0) return exec_.prefetch();
    exec_.set_limit(stream_readable());
    exec_.prefetch();
    stream_.freed = exec_.read_offset();
    if (static_cast<uint16_t>(stream_.freed - stream_.base) >= QUEUE) stream_.base += QUEUE;
    if (stream_.flags & SF_CHECKED) return;
    const uint8_t fill = static_cast<uint8_t>(stream_.received - stream_.freed);
    if (fill < stream_.lowest) stream_.lowest = fill;
}

// In the tick: the executor starved (its bytes did not arrive in time). UNDERRUN is latched at
// once (STATUS), EVENT STREAM_UNDERRUN, and the STOP ramp runs from this tick; FAULT follows at
// standstill (underrun_fault). Out of line: it runs once.
void Device::underrun() {
    faults_ |= proto::fault_bit::UNDERRUN;
    stream_.flags |= SF_UNDERRUN;
    queue_event(v(proto::Event::STREAM_UNDERRUN), stream_.received);
    begin_stop();
}

// The ramp after an underrun reached standstill: motors off, FAULT, EVENT FAULT_RAISED.
void Device::underrun_fault() {
    motors_off();
    stream_close();
    state_ = v(proto::State::FAULT);
    queue_event(v(proto::Event::FAULT_RAISED), proto::fault_bit::UNDERRUN);
}

}  // namespace uk
