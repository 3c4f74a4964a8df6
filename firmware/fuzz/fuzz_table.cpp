// libFuzzer target: arbitrary bytes as a trajectory table. Validation must never read out of
// bounds; a table that validates is replayed (bounded) and uploaded through the store and must
// be committed and read back identically.
#include <stddef.h>
#include <stdint.h>

#include "core/executor.h"
#include "core/store.h"
#include "core/table.h"
#include "hal/native/hal_native.h"

// One input: validate, replay, store.
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size > 0xFFFF) return 0;
    const uk::ByteSource src = uk::ram_source(data, static_cast<uint16_t>(size));
    uk::TableHeader h;
    if (uk::validate_table(src, &h) != uk::TABLE_OK) return 0;
    uk::Executor e;
    e.start(src, h);
    uk::Setpoint sp[2];
    for (uint32_t k = 0; k < h.total_ticks && k < 20000; ++k) e.step(sp);
    // Store round trip (only for tables that fit the data region).
    uk::native::reset_all();
    uk::Store store;
    store.boot();
    const uint32_t crc = uk::read_u32(src, static_cast<uint16_t>(size - 4));
    if (store.upload_begin(static_cast<uint16_t>(size), crc) != 0) return 0;
    for (size_t off = 0; off < size; off += 58) {
        const uint8_t n = static_cast<uint8_t>(size - off < 58 ? size - off : 58);
        uint8_t code;
        while ((code = store.upload_data(data + off, n)) == 0xFF) store.poll();
        if (code != 0) __builtin_trap();
    }
    const uk::TableRequirements req = {h.period_us, h.counts_per_rev};
    if (store.upload_commit(req) != 0) __builtin_trap();
    for (int i = 0; i < 1000000 && store.commit_state() != uk::COMMIT_DONE; ++i) store.poll();
    if (store.commit_state() != uk::COMMIT_DONE || store.table_crc32() != crc) __builtin_trap();
    uk::Store again;
    again.boot();
    const uk::ByteSource stored = again.table_source();
    if (again.table_len() != size) __builtin_trap();
    for (uint16_t i = 0; i < size; ++i) {
        if (stored.at(i) != data[i]) __builtin_trap();
    }
    return 0;
}
