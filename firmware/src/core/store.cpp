// Trajectory store and parameter block (layout and commit rule: see store.h).
#include "store.h"

#include "../hal/hal.h"
#include "crc.h"
#include "proto.h"

namespace uk {
namespace {

const uint8_t PARAMS_MAGIC0 = 'U';
const uint8_t PARAMS_MAGIC1 = 'P';
const uint8_t PARAMS_VERSION = 3;

// Error code as the byte carried by NAK.
inline uint8_t err(proto::Error e) { return static_cast<uint8_t>(e); }

// ByteSource read function over EEPROM; ctx holds the base address.
uint8_t eeprom_source_read(const void* ctx, uint16_t offset) {
    const uint16_t base = static_cast<uint16_t>(reinterpret_cast<uintptr_t>(ctx));
    return hal::eeprom_read(static_cast<uint16_t>(base + offset));
}

// A ByteSource over `len` EEPROM bytes from `addr`.
ByteSource eeprom_source(uint16_t addr, uint16_t len) {
    ByteSource s;
    s.read = eeprom_source_read;
    s.ctx = reinterpret_cast<const void*>(static_cast<uintptr_t>(addr));
    s.size = len;
    return s;
}

// CRC-16 of EEPROM bytes [addr, addr + len).
uint16_t eeprom_crc16(uint16_t addr, uint16_t len) {
    uint16_t crc = CRC16_INIT;
    for (uint16_t i = 0; i < len; ++i) crc = crc16_update(crc, hal::eeprom_read(addr + i));
    return crc;
}

// Where a slot's table starts for a given length (slot 0 bottom-anchored, slot 1 top-anchored).
uint16_t slot_address(uint8_t slot, uint16_t len) {
    return slot == 0 ? EE_DATA_ADDR : static_cast<uint16_t>(UK_EEPROM_BYTES - len);
}

// Bytes parameter `i` takes in a slot: its storage type's size (U8/I8 1, U16/I16 2, U32/I32 4).
uint8_t param_bytes(uint8_t i) {
    return static_cast<uint8_t>(1u << (UK_READ_U8(&proto::PARAM_TYPE[i]) >> 1));
}

// Bytes of a slot's head and values for `count` parameters (the CRC-16 follows).
uint16_t params_body(uint8_t count) {
    uint16_t n = 5;  // magic, version, count, sequence
    for (uint8_t i = 0; i < count && i < proto::PARAM_COUNT; ++i) n += param_bytes(i);
    return n;
}

// True when generation a is newer than b (serial-number arithmetic on 8 bits).
bool newer(uint8_t a, uint8_t b) { return static_cast<int8_t>(static_cast<uint8_t>(a - b)) > 0; }

}  // namespace

// Read and check one slot record (magic, CRC-16, address and length in range).
bool Store::read_record(uint8_t slot, uint16_t* addr, uint16_t* len, uint32_t* crc,
                        uint8_t* gen) const {
    const ByteSource rec = eeprom_source(EE_RECORD_ADDR[slot], EE_RECORD_BYTES);
    if (rec.at(0) != EE_RECORD_MAGIC) return false;
    if (eeprom_crc16(EE_RECORD_ADDR[slot], 10) != read_u16(rec, 10)) return false;
    *gen = rec.at(1);
    *addr = read_u16(rec, 2);
    *len = read_u16(rec, 4);
    *crc = read_u32(rec, 6);
    if (*len < MIN_TABLE_BYTES || *len > EE_DATA_BYTES) return false;
    return *addr == slot_address(slot, *len);
}

// See store.h.
bool Store::boot() {
    writer_.clear();
    latch_want_ = latch_have_ = false;  // latch_boot() reads the stored latch
    staging_ = false;
    commit_ = COMMIT_NONE;
    active_ = 2;
    bool record_ok[2];
    bool table_ok[2];
    for (uint8_t s = 0; s < 2; ++s) {
        record_ok[s] = read_record(s, &addr_[s], &len_[s], &crc_[s], &gen_[s]);
        table_ok[s] = false;
        if (record_ok[s]) {
            TableHeader h;
            const ByteSource src = eeprom_source(addr_[s], len_[s]);
            table_ok[s] = validate_table(src, &h) == TABLE_OK &&
                          read_u32(src, static_cast<uint16_t>(len_[s] - 4u)) == crc_[s];
        }
    }
    // The newest record with a CRC-valid header decides; if its table is bad, fall back.
    uint8_t newest = 2;
    if (record_ok[0] && record_ok[1]) {
        newest = newer(gen_[1], gen_[0]) ? 1 : 0;
    } else if (record_ok[0] || record_ok[1]) {
        newest = record_ok[0] ? 0 : 1;
    }
    if (newest == 2) return true;
    if (table_ok[newest]) {
        active_ = newest;
        return true;
    }
    const uint8_t other = static_cast<uint8_t>(1u - newest);
    if (table_ok[other]) active_ = other;
    return false;
}

// See store.h.
ByteSource Store::table_source() const {
    return eeprom_source(active_ < 2 ? addr_[active_] : EE_DATA_ADDR, table_len());
}

// See store.h.
uint8_t Store::upload_begin(uint16_t total_len, uint32_t crc32) {
    if (total_len == 0 || total_len > capacity()) return err(proto::Error::TOO_LARGE);
    const uint8_t spare = active_ == 0 ? 1 : 0;
    const uint8_t invalid = 0;
    if (!writer_.enqueue(EE_RECORD_ADDR[spare], &invalid, 1)) return STORE_BUSY;
    writer_.reset_errors();
    spare_ = spare;
    addr_[spare] = slot_address(spare, total_len);
    len_[spare] = 0;
    expect_crc_ = crc32;
    check_.begin(total_len);
    received_ = 0;
    staging_ = true;
    commit_ = COMMIT_NONE;
    return 0;
}

// See store.h.
uint8_t Store::upload_data(const uint8_t* data, uint8_t len) {
    if (static_cast<uint32_t>(received_) + len > check_.size()) return err(proto::Error::OVERFLOW);
    if (!writer_.enqueue(static_cast<uint16_t>(addr_[spare_] + received_), data, len))
        return STORE_BUSY;
    received_ = static_cast<uint16_t>(received_ + len);
    return 0;
}

// See store.h.
uint8_t Store::upload_commit(const TableRequirements& req) {
    if (received_ != check_.size()) return err(proto::Error::LENGTH_MISMATCH);
    req_ = req;
    commit_ = COMMIT_DRAINING;
    commit_error_ = 0;
    return 0;
}

// See store.h.
void Store::upload_abort() {
    staging_ = false;
    commit_ = COMMIT_NONE;
}

// See store.h.
void Store::upload_drop() {
    upload_abort();
    writer_.clear();
}

// All staged bytes are in EEPROM: take the verdict of the checks run as they arrived and queue
// the slot record (or fail the commit). The trailing CRC bytes must equal the body's CRC-32,
// which must equal UPLOAD_BEGIN's: then the record's CRC names the table.
void Store::finish_verify() {
    const uint16_t addr = addr_[spare_];
    const uint16_t total = check_.size();
    uint8_t e = 0;
    if (writer_.errors() != 0) {
        e = err(proto::Error::STORAGE_ERROR);
    } else if (check_.body_crc32() != expect_crc_) {
        e = err(proto::Error::CRC_MISMATCH);
    } else if (check_.finish(true) != TABLE_OK || check_.counts_per_rev() != req_.counts_per_rev) {
        e = err(proto::Error::TABLE_INVALID);
    } else if (check_.period_us() != req_.period_us) {
        e = err(proto::Error::PERIOD_MISMATCH);
    }
    if (e != 0) {
        commit_ = COMMIT_FAILED;
        commit_error_ = e;
        staging_ = false;
        return;
    }
    uint8_t rec[EE_RECORD_BYTES];
    rec[0] = EE_RECORD_MAGIC;
    rec[1] = active_ < 2 ? static_cast<uint8_t>(gen_[active_] + 1u) : 1;
    rec[2] = static_cast<uint8_t>(addr);
    rec[3] = static_cast<uint8_t>(addr >> 8);
    rec[4] = static_cast<uint8_t>(total);
    rec[5] = static_cast<uint8_t>(total >> 8);
    for (uint8_t i = 0; i < 4; ++i) rec[6 + i] = static_cast<uint8_t>(expect_crc_ >> (8u * i));
    const uint16_t c = crc16(rec, 10);
    rec[10] = static_cast<uint8_t>(c);
    rec[11] = static_cast<uint8_t>(c >> 8);
    gen_[spare_] = rec[1];
    // Fields first (the record's magic is still 0 from upload_begin), then the magic byte alone:
    // that single byte write is the switch. The ring is empty here, so both runs fit.
    writer_.enqueue(static_cast<uint16_t>(EE_RECORD_ADDR[spare_] + 1u), rec + 1,
                    EE_RECORD_BYTES - 1u);
    writer_.enqueue(EE_RECORD_ADDR[spare_], rec, 1);
    commit_ = COMMIT_RECORD;
}

// See store.h.
bool Store::latch_boot() {
    const uint8_t state = hal::eeprom_read(EE_LATCH_ADDR);
    const uint8_t mark = hal::eeprom_read(EE_LATCH_ADDR + 1u);
    const bool blank = state == 0xFF && mark == 0xFF;
    if (blank) {
        const uint8_t clear[2] = {LATCH_CLEAR, LATCH_MARK};
        writer_.enqueue(EE_LATCH_ADDR, clear, 2);  // the ring is empty after boot()
    }
    latch_have_ = !blank && !(state == LATCH_CLEAR && mark == LATCH_MARK);
    latch_want_ = latch_have_;
    return latch_have_;
}

// Queue the latch's state byte, then its mark, when the wanted value differs from the stored one
// (room allowing: else the next pass); the writer skips the mark when it holds LATCH_MARK
// already, so only a damaged mark costs a second write. Main loop only: an ESTOP turns the motors
// off before this runs.
void Store::poll_latch() {
    if (latch_want_ == latch_have_ || !writer_.has_runs(1) || writer_.free_bytes() < 2) return;
    const uint8_t bytes[2] = {latch_want_ ? LATCH_SET : LATCH_CLEAR, LATCH_MARK};
    writer_.enqueue(EE_LATCH_ADDR, bytes, 2);
    latch_have_ = latch_want_;
}

// Check the next staged bytes as the EEPROM holds them, once every queued write is done (an
// EEPROM read must not overlap a write) and while no control tick is near: UPLOAD_CHECK_BYTES at
// a time (one call of the validator each), at most UPLOAD_CHECK_BYTES_PER_POLL in all.
void Store::check_written() {
    if (!staging_ || writer_.busy()) return;
    for (uint8_t n = 0; n < UPLOAD_CHECK_BYTES_PER_POLL;
         n = static_cast<uint8_t>(n + UPLOAD_CHECK_BYTES)) {
        const uint16_t at = check_.fed();
        const uint16_t rest = static_cast<uint16_t>(received_ - at);
        if (rest == 0 || hal::tick_near()) return;
        const uint8_t len =
            rest < UPLOAD_CHECK_BYTES ? static_cast<uint8_t>(rest) : UPLOAD_CHECK_BYTES;
        uint8_t buf[UPLOAD_CHECK_BYTES];
        const uint16_t addr = static_cast<uint16_t>(addr_[spare_] + at);
        for (uint8_t i = 0; i < len; ++i)
            buf[i] = hal::eeprom_read(static_cast<uint16_t>(addr + i));
        check_.feed(buf, len);
    }
}

// See store.h.
void Store::poll() {
    poll_latch();
    const bool writing = writer_.busy();
    writer_.poll();
    // Writes that end here may complete a request: its answer goes out (service_pending) before
    // the next checks, which resume on the next pass.
    if (!writing) check_written();
    if (commit_ == COMMIT_DRAINING && !writer_.busy() && check_.fed() == received_) {
        finish_verify();
    } else if (commit_ == COMMIT_RECORD && !writer_.busy()) {
        if (writer_.errors() != 0) {
            commit_ = COMMIT_FAILED;
            commit_error_ = err(proto::Error::STORAGE_ERROR);
        } else {
            len_[spare_] = check_.size();
            crc_[spare_] = expect_crc_;
            active_ = spare_;
            commit_ = COMMIT_DONE;
        }
        staging_ = false;
    }
}

// True when parameter slot `slot` holds a block of `count` values that passes its checks.
bool Store::params_slot_ok(uint8_t slot, uint8_t count) const {
    const ByteSource blk = eeprom_source(EE_PARAMS_ADDR[slot], EE_PARAMS_BYTES);
    if (blk.at(0) != PARAMS_MAGIC0 || blk.at(1) != PARAMS_MAGIC1) return false;
    if (blk.at(2) != PARAMS_VERSION || blk.at(3) != count || count > proto::PARAM_COUNT)
        return false;
    const uint16_t body = params_body(count);
    if (body + 2u > EE_PARAMS_SAVE_BYTES) return false;
    return eeprom_crc16(EE_PARAMS_ADDR[slot], body) == read_u16(blk, body);
}

// See store.h.
ParamsLoad Store::params_load(int32_t* values, uint8_t count) {
    params_slot_ = 2;
    params_seq_ = 0;
    bool any_magic = false;
    for (uint8_t s = 0; s < 2; ++s) {
        const uint16_t a = EE_PARAMS_ADDR[s];
        if (hal::eeprom_read(a) == PARAMS_MAGIC0 || hal::eeprom_read(a + 1u) == PARAMS_MAGIC1)
            any_magic = true;
        if (!params_slot_ok(s, count)) continue;
        const uint8_t seq = hal::eeprom_read(a + 4u);
        if (params_slot_ == 2 || newer(seq, params_seq_)) {
            params_slot_ = s;
            params_seq_ = seq;
        }
    }
    if (params_slot_ == 2) return any_magic ? PARAMS_BAD : PARAMS_ABSENT;
    uint16_t at = static_cast<uint16_t>(EE_PARAMS_ADDR[params_slot_] + 5u);
    for (uint8_t i = 0; i < count; ++i) {
        const uint8_t n = param_bytes(i);
        uint32_t v = 0;
        for (uint8_t b = 0; b < n; ++b)
            v |= static_cast<uint32_t>(hal::eeprom_read(at++)) << (8u * b);
        // Signed types (odd codes) narrower than 32 bits: extend the sign.
        if ((UK_READ_U8(&proto::PARAM_TYPE[i]) & 1u) && n < 4 && (v >> (8u * n - 1u)) & 1u)
            v |= ~((1ul << (8u * n)) - 1u);
        values[i] = static_cast<int32_t>(v);
    }
    return PARAMS_LOADED;
}

// See store.h. The target slot's 'U' goes first (as 0: the slot is invalid from the first byte
// written on), then the block, then the 'U' alone: the switch is that last byte.
bool Store::params_save(const int32_t* values, uint8_t count) {
    uint8_t blk[EE_PARAMS_BYTES];
    if (count > proto::PARAM_COUNT) return false;
    const uint16_t body = params_body(count);
    if (body + 2u > EE_PARAMS_SAVE_BYTES) return false;  // slot B's last bytes hold the latch
    if (writer_.free_bytes() < body + 3u || !writer_.has_runs(2)) return false;
    const uint8_t target = params_slot_ == 0 ? 1 : 0;
    blk[0] = 0;
    blk[1] = PARAMS_MAGIC1;
    blk[2] = PARAMS_VERSION;
    blk[3] = count;
    blk[4] = static_cast<uint8_t>(params_seq_ + 1u);
    uint16_t at = 5;
    for (uint8_t i = 0; i < count; ++i) {
        const uint32_t v = static_cast<uint32_t>(values[i]);
        for (uint8_t b = 0; b < param_bytes(i); ++b)
            blk[at++] = static_cast<uint8_t>(v >> (8u * b));
    }
    blk[0] = PARAMS_MAGIC0;  // the CRC covers the valid magic
    const uint16_t c = crc16(blk, body);
    blk[0] = 0;
    blk[body] = static_cast<uint8_t>(c);
    blk[body + 1u] = static_cast<uint8_t>(c >> 8);
    const uint16_t a = EE_PARAMS_ADDR[target];
    writer_.enqueue(a, blk, static_cast<uint16_t>(body + 2u));
    const uint8_t magic = PARAMS_MAGIC0;
    writer_.enqueue(a, &magic, 1);
    return true;
}

// See store.h.
void Store::params_written(bool ok) {
    if (!ok) return;  // the current slot was not touched: it stays the current one
    params_slot_ = params_slot_ == 0 ? 1 : 0;  // the slot params_save wrote (0 after none)
    params_seq_ = static_cast<uint8_t>(params_seq_ + 1u);
}

}  // namespace uk
