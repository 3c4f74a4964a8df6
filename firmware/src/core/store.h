// Trajectory store: two table slots in EEPROM with an atomic commit, staging while an upload
// streams, validation at boot; and the parameters in two slots of their own.
//
// EEPROM layout (E = UK_EEPROM_BYTES):
//   [0, 56)    parameter slot A (a save writes its first EE_PARAMS_SAVE_BYTES)
//   [56, 110)  parameter slot B (the same)
//   [110, 112) ESTOP latch: state byte, mark byte (in slot B's two spare bytes)
//   [112, 124) table slot record A (table anchored at the bottom of the data region)
//   [124, 136) table slot record B (table anchored at the top of the data region)
//   [136, E)   data region shared by the two table slots
// Parameter slot: 'U' 'P' version(3) count sequence-u8, each value LE in its storage type's size
// (proto::PARAM_TYPE: 1, 2 or 4 bytes), CRC-16 of all before it (54 bytes for the 18
// parameters, two spare). A block of another version or count (an older firmware's, 16
// parameters in 52-byte slots) fails the check: defaults and PARAMS_CORRUPT, never a misread. The
// valid slot with the newest sequence (serial-number order) holds the parameters. A save writes the
// other slot: its 'U' is cleared first, then the rest is written, then the 'U' alone, so a power
// loss at any byte leaves the old slot (or the new one) valid and the parameters are never lost.
// Table slot record: 0x5A, generation u8, address u16, length u16, crc32 u32, CRC-16 of bytes
// 0..9. The newest valid record (serial-number order of generation) names the stored table. An
// upload goes into the other slot (whose record is invalidated first); COMMIT writes that slot's
// record last, with its magic byte written after all the others: the switch is a single byte
// write, and a power loss at any byte leaves either the old or the new table valid.
// ESTOP latch: (0xFF, 0xFF) = blank (a new board, or one an older firmware used: not latched; boot
// writes the clear pattern once); (LATCH_CLEAR, LATCH_MARK) = not latched; anything else, a torn
// or worn byte included, reads as latched: the safe reading. Latching and releasing write the
// state byte, and the mark only where it is damaged, only when the latch changes; a write cut
// short leaves neither 0xFF-0xFF nor the clear pattern, so a power loss while releasing keeps the
// latch and one while latching sets it (unless the byte's write had not begun).
#ifndef UK_STORE_H
#define UK_STORE_H

#include <stdint.h>

#include "config.h"
#include "eeprom_writer.h"
#include "table.h"

namespace uk {

static const uint16_t EE_PARAMS_ADDR[2] = {0, 56};
static const uint16_t EE_PARAMS_BYTES = 56;
static const uint16_t EE_RECORD_ADDR[2] = {112, 124};
static const uint16_t EE_RECORD_BYTES = 12;
static const uint16_t EE_DATA_ADDR = 136;
static const uint16_t EE_DATA_BYTES = UK_EEPROM_BYTES - EE_DATA_ADDR;
static const uint8_t EE_RECORD_MAGIC = 0x5A;
static const uint16_t EE_PARAMS_SAVE_BYTES = 54;
static const uint16_t EE_LATCH_ADDR = 110;
static const uint8_t LATCH_CLEAR = 0xA5;
static const uint8_t LATCH_SET = 0x00;
static const uint8_t LATCH_MARK = 0x5A;

// The smallest valid table (format 3): a 15-byte header, one stream byte and the CRC-32.
static const uint16_t MIN_TABLE_BYTES = TABLE_MIN_BYTES;
// Room the largest table leaves beside it (as with format 2's smallest table): enough for a short
// table with any device's header (a 37-byte header, one stream byte, the CRC-32).
static const uint16_t SPARE_TABLE_BYTES = 42;
// The largest table the device stores: always leaves room to upload a short table beside it, so
// a full device can replace its table by a small one first (and then by another big one).
static const uint16_t MAX_TABLE_BYTES = EE_DATA_BYTES - SPARE_TABLE_BYTES;

// upload_begin() / upload_data(): no room in the EEPROM write ring yet, retry.
static const uint8_t STORE_BUSY = 0xFF;

// Staged bytes poll() reads back and checks per call, and per call of the validator (one step
// the tick cannot interrupt: at most ~3 x 0.6k cycles on an ATmega, under the tick's guard time).
static const uint8_t UPLOAD_CHECK_BYTES_PER_POLL = 12;
static const uint8_t UPLOAD_CHECK_BYTES = 3;

// What params_load found: a valid slot, no slot at all (blank EEPROM), or only bad ones.
enum ParamsLoad : uint8_t { PARAMS_LOADED = 0, PARAMS_ABSENT, PARAMS_BAD };

// Where the commit of a staged upload stands.
enum CommitState : uint8_t {
    COMMIT_NONE = 0,
    COMMIT_DRAINING,
    COMMIT_RECORD,
    COMMIT_DONE,
    COMMIT_FAILED
};

// Table checks the device adds to the format's own (period and encoder resolution must match).
struct TableRequirements {
    uint32_t period_us;
    uint16_t counts_per_rev;
};

class Store {
public:
    // Read both slot records and keep the newest one whose table validates (CRC and format).
    // Returns false when a record was present but its table failed (TABLE_CORRUPT).
    bool boot();
    // The stored table: length 0 when there is none.
    uint16_t table_len() const { return active_ < 2 ? len_[active_] : 0; }
    uint32_t table_crc32() const { return active_ < 2 ? crc_[active_] : 0; }
    // Byte source over the stored table (EEPROM reads).
    ByteSource table_source() const;
    // Largest table an upload may have now: min(data region - stored table, MAX_TABLE_BYTES).
    uint16_t capacity() const {
        const uint16_t free_bytes = static_cast<uint16_t>(EE_DATA_BYTES - table_len());
        return free_bytes < MAX_TABLE_BYTES ? free_bytes : MAX_TABLE_BYTES;
    }

    // Upload: stage `total_len` bytes with CRC-32 `crc32` into the spare slot. Returns a
    // proto::Error value (0 = OK) or STORE_BUSY.
    uint8_t upload_begin(uint16_t total_len, uint32_t crc32);
    // Append the next chunk; 0 = OK, OVERFLOW, or STORE_BUSY (no room in the write ring yet:
    // retry). poll() checks and CRC-folds the staged bytes as read back from the EEPROM once
    // written, UPLOAD_CHECK_BYTES_PER_POLL at a time, so no request waits for a chunk's checks
    // (~0.7k cycles a byte) and the commit's verdict is that of the bytes stored.
    uint8_t upload_data(const uint8_t* data, uint8_t len);
    // Bytes received since upload_begin.
    uint16_t upload_received() const { return received_; }
    // True while the chunk of `len` bytes cannot be queued yet.
    bool upload_would_block(uint8_t len) const { return len > writer_.free_bytes(); }
    // Ask for the commit; progress with poll(), result with commit_state()/commit_error().
    uint8_t upload_commit(const TableRequirements& req);
    CommitState commit_state() const { return commit_; }
    uint8_t commit_error() const { return commit_error_; }
    // Drop the staged upload (the stored table stays).
    void upload_abort();
    // Drop it and its bytes still queued for the EEPROM, so that the ESTOP latch is written next
    // (the spare slot's record is invalidated before any of its bytes is written: a slot whose
    // invalidation was dropped was not touched). Only while nothing else is queued (RECEIVING).
    void upload_drop();
    // True while an upload is staged or committing.
    bool uploading() const { return staging_; }

    // Parameters: load count values from the newest valid slot (absent = no magic in either
    // slot, bad = a magic but no slot passes its checks) and remember which slot that was.
    ParamsLoad params_load(int32_t* values, uint8_t count);
    // Queue a save of all of them into the other slot; false (nothing queued) if the writer has
    // no room yet.
    bool params_save(const int32_t* values, uint8_t count);
    // The queued save is written (ok: read back without error): its slot becomes the current one.
    void params_written(bool ok);

    // ESTOP latch: read it at boot (true = latched; a blank latch gets its clear pattern queued).
    bool latch_boot();
    // Ask for the latch to be set or released; poll() queues the byte when it changes.
    void latch_request(bool set) { latch_want_ = set; }
    bool latch_wanted() const { return latch_want_; }
    // True once the wanted latch value is queued (or was there) and every write is verified.
    bool latch_settled() const { return latch_want_ == latch_have_ && !busy(); }

    // Drive the EEPROM writer, the latch and the commit state machine; call every main-loop pass.
    void poll();
    // EEPROM bytes whose read-back failed since the last reset_write_errors()/upload_begin().
    uint16_t write_errors() const { return writer_.errors(); }
    void reset_write_errors() { writer_.reset_errors(); }
    // True while EEPROM writes are queued or in progress.
    bool busy() const { return writer_.busy(); }
    // A streamed run's queue and checks (device_stream.cpp): the writer's ring and the upload's
    // validator, both idle while a run goes on (nothing is uploaded or written then).
    uint8_t* stream_ring() { return writer_.ring(); }
    TableValidator& stream_check() { return check_; }
    static const uint16_t STREAM_RING_BYTES = EepromWriter::RING_BYTES;

private:
    bool read_record(uint8_t slot, uint16_t* addr, uint16_t* len, uint32_t* crc,
                     uint8_t* gen) const;
    bool params_slot_ok(uint8_t slot, uint8_t count) const;
    void finish_verify();
    void poll_latch();
    void check_written();

    EepromWriter writer_;
    TableRequirements req_;
    uint16_t addr_[2];
    uint16_t len_[2];
    uint32_t crc_[2];
    uint8_t gen_[2];
    uint8_t active_;  // 0, 1, or 2 = none
    uint8_t spare_;
    bool staging_;
    CommitState commit_;
    uint8_t commit_error_;
    uint32_t expect_crc_;
    TableValidator check_;  // the staged bytes, checked and CRC-folded once written
    uint16_t received_;     // bytes of the staged upload queued so far
    uint8_t params_slot_;   // parameter slot holding the current block: 0, 1, or 2 = none
    uint8_t params_seq_;    // its sequence number
    bool latch_want_;       // the ESTOP latch as the device wants it
    bool latch_have_;       // the ESTOP latch as the EEPROM holds it (or will, once written)
};

}  // namespace uk

#endif  // UK_STORE_H
