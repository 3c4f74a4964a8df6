// Non-blocking EEPROM writer: queued runs of bytes drained while the EEPROM is ready (one byte
// per poll on an ATmega, whose writes take ~3.3 ms; up to WRITES_PER_POLL where writes complete
// at once), so the main loop (and the serial link) keeps flowing during the writes.
#ifndef UK_EEPROM_WRITER_H
#define UK_EEPROM_WRITER_H

#include <stdint.h>

#ifndef UK_WRITE_RING_BYTES
#define UK_WRITE_RING_BYTES 80  // >= a parameter slot save (48) and a full chunk (58)
#endif

namespace uk {

class EepromWriter {
public:
    static const uint16_t RING_BYTES = UK_WRITE_RING_BYTES;
    static const uint8_t MAX_RUNS = 4;
    // Bound of the writes one poll starts when the EEPROM is ready at once: a whole chunk (58)
    // drains and is verified in one main-loop pass (~60 cycles a byte, under 0.3 ms).
    static const uint8_t WRITES_PER_POLL = 64;

    // Forget everything queued (a write already started completes on its own).
    void clear();
    // Queue `len` bytes for addresses addr..addr+len-1; false (nothing queued) if they do not fit.
    bool enqueue(uint16_t addr, const uint8_t* data, uint16_t len);
    // True when `n` more runs (non-contiguous writes) can be queued.
    bool has_runs(uint8_t n) const { return run_count_ + n <= MAX_RUNS; }
    // Free bytes in the ring.
    uint16_t free_bytes() const { return static_cast<uint16_t>(RING_BYTES - used_); }
    // True while bytes are queued or the last write has not been verified yet.
    bool busy() const { return used_ != 0 || verify_pending_; }
    // Verify the previous byte and start the next write when the EEPROM is ready.
    void poll();
    // Bytes whose read-back differed from what was written since the last clear().
    uint16_t errors() const { return errors_; }
    // Forget the read-back error count.
    void reset_errors() { errors_ = 0; }
    // The ring's bytes, lent to a streamed run while nothing is queued (nothing writes EEPROM
    // during a run: device_stream.cpp); whatever they hold afterwards is never written.
    uint8_t* ring() { return ring_; }

private:
    bool start_next();

    struct Run {
        uint16_t addr;
        uint16_t len;
    };
    uint8_t ring_[RING_BYTES];
    Run runs_[MAX_RUNS];
    uint16_t head_;  // index of the next byte to write
    uint16_t used_;  // bytes queued
    uint8_t run_head_;
    uint8_t run_count_;
    bool verify_pending_;
    uint8_t last_value_;
    uint16_t last_addr_;
    uint16_t errors_;
};

}  // namespace uk

#endif  // UK_EEPROM_WRITER_H
