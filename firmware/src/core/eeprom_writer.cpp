// EEPROM writer: ring of bytes plus a small queue of address runs.
#include "eeprom_writer.h"

#include "../hal/hal.h"

namespace uk {

// See eeprom_writer.h.
void EepromWriter::clear() {
    head_ = 0;
    used_ = 0;
    run_head_ = 0;
    run_count_ = 0;
    verify_pending_ = false;
    errors_ = 0;
}

// See eeprom_writer.h.
bool EepromWriter::enqueue(uint16_t addr, const uint8_t* data, uint16_t len) {
    if (len == 0) return true;
    if (len > free_bytes()) return false;
    Run* last = run_count_ ? &runs_[(run_head_ + run_count_ - 1u) % MAX_RUNS] : nullptr;
    if (last && static_cast<uint16_t>(last->addr + last->len) == addr) {
        last->len = static_cast<uint16_t>(last->len + len);
    } else {
        if (run_count_ == MAX_RUNS) return false;
        Run& r = runs_[(run_head_ + run_count_) % MAX_RUNS];
        r.addr = addr;
        r.len = len;
        ++run_count_;
    }
    uint16_t tail = static_cast<uint16_t>(head_ + used_);
    if (tail >= RING_BYTES) tail = static_cast<uint16_t>(tail - RING_BYTES);
    for (uint16_t i = 0; i < len; ++i) {
        ring_[tail] = data[i];
        tail = static_cast<uint16_t>(tail + 1u == RING_BYTES ? 0 : tail + 1u);
    }
    used_ = static_cast<uint16_t>(used_ + len);
    return true;
}

// Take queued bytes until one differs from what the EEPROM holds and start writing it; false
// when the queue ran empty without a write (bytes that already hold the value are skipped: that
// saves ~3.3 ms and wear each).
bool EepromWriter::start_next() {
    while (run_count_ != 0) {
        Run& r = runs_[run_head_];
        const uint16_t addr = r.addr;
        const uint8_t value = ring_[head_];
        head_ = static_cast<uint16_t>(head_ + 1u == RING_BYTES ? 0 : head_ + 1u);
        --used_;
        ++r.addr;
        if (--r.len == 0) {
            run_head_ = static_cast<uint8_t>((run_head_ + 1u) % MAX_RUNS);
            --run_count_;
        }
        if (hal::eeprom_read(addr) != value) {
            hal::eeprom_write(addr, value);
            last_addr_ = addr;
            last_value_ = value;
            verify_pending_ = true;
            return true;
        }
    }
    return false;
}

// See eeprom_writer.h. On an ATmega a write keeps the EEPROM busy for ~3.3 ms, so this starts one
// write per call; where it is ready at once (simulators) it goes on, up to WRITES_PER_POLL.
void EepromWriter::poll() {
    for (uint8_t n = 0; n < WRITES_PER_POLL && hal::eeprom_ready(); ++n) {
        if (verify_pending_) {
            if (hal::eeprom_read(last_addr_) != last_value_) ++errors_;
            verify_pending_ = false;
        }
        if (!start_next()) return;
    }
}

}  // namespace uk
