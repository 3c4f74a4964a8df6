// libFuzzer target: arbitrary bytes as a trajectory table. Validation must never read out of
// bounds and must agree with the plain whole-table reference of trajectory.md section 8 however
// the bytes are chunked; every input that fits is uploaded through the store in chunks and must
// be answered as the reference says; a table that validates is replayed (bounded), and once
// committed must be read back identically.
#include <stddef.h>
#include <stdint.h>

#include "../tests/table_reference.h"
#include "core/executor.h"
#include "core/proto.h"
#include "core/store.h"
#include "core/table.h"
#include "hal/native/hal_native.h"

namespace {

// What UPLOAD_COMMIT must answer for `data` uploaded with its trailing CRC field as BEGIN's CRC.
uint8_t expected_commit(const uint8_t* data, size_t size, const uk::TableRequirements& req) {
    const uint32_t begin_crc = size >= 4 ? test::ref_le(data, size - 4, 4) : 0;
    const uint32_t body_crc = size > 4 ? uk::crc32(data, static_cast<uint16_t>(size - 4)) : 0;
    if (body_crc != begin_crc) return static_cast<uint8_t>(uk::proto::Error::CRC_MISMATCH);
    if (test::reference_check(data, size) != uk::TABLE_OK ||
        test::ref_le(data, 12, 2) != req.counts_per_rev) {
        return static_cast<uint8_t>(uk::proto::Error::TABLE_INVALID);
    }
    if (test::ref_le(data, 8, 4) != req.period_us)
        return static_cast<uint8_t>(uk::proto::Error::PERIOD_MISMATCH);
    return 0;
}

// Upload `data` in chunks of `chunk` bytes into a fresh store; returns the commit's answer.
uint8_t upload(uk::Store& store, const uint8_t* data, size_t size, size_t chunk,
               const uk::TableRequirements& req) {
    const uint32_t crc = size >= 4 ? test::ref_le(data, size - 4, 4) : 0;
    if (store.upload_begin(static_cast<uint16_t>(size), crc) != 0) __builtin_trap();
    for (size_t off = 0; off < size; off += chunk) {
        const uint8_t n = static_cast<uint8_t>(size - off < chunk ? size - off : chunk);
        uint8_t code;
        while ((code = store.upload_data(data + off, n)) == 0xFF) store.poll();
        if (code != 0) __builtin_trap();
    }
    if (store.upload_commit(req) != 0) __builtin_trap();
    for (int i = 0; i < 1000000 && store.commit_state() != uk::COMMIT_DONE &&
                    store.commit_state() != uk::COMMIT_FAILED;
         ++i) {
        store.poll();
    }
    if (store.commit_state() == uk::COMMIT_DONE) return 0;
    if (store.commit_state() != uk::COMMIT_FAILED) __builtin_trap();
    return store.commit_error();
}

}  // namespace

// One input: validate whole and chunked, upload, replay, read back.
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size > 0xFFFF) return 0;
    const uk::ByteSource src = uk::ram_source(data, static_cast<uint16_t>(size));
    uk::TableHeader h;
    const uk::TableCheck check = uk::validate_table(src, &h);
    if (check != test::reference_check(data, size)) __builtin_trap();
    if (test::reference_check(data, size, false) != uk::validate_table(src, &h, false))
        __builtin_trap();
    const size_t chunk = 1 + (size ? data[size / 2] % 58 : 0);
    if (test::chunked_check(data, size, chunk) != check) __builtin_trap();
    // Store round trip for everything that fits the data region (the device's own limits).
    if (size >= 1 && size <= uk::MAX_TABLE_BYTES) {
        const uk::TableRequirements req = {
            size >= 12 ? test::ref_le(data, 8, 4) : 10000,
            static_cast<uint16_t>(size >= 14 ? test::ref_le(data, 12, 2) : 1440)};
        uk::native::reset_all();
        uk::Store store;
        store.boot();
        const uint8_t answer = upload(store, data, size, chunk, req);
        if (answer != expected_commit(data, size, req)) __builtin_trap();
        if (answer == 0) {
            if (store.table_crc32() != test::ref_le(data, size - 4, 4)) __builtin_trap();
            uk::Store again;
            again.boot();
            const uk::ByteSource stored = again.table_source();
            if (again.table_len() != size) __builtin_trap();
            for (uint16_t i = 0; i < size; ++i) {
                if (stored.at(i) != data[i]) __builtin_trap();
            }
        }
    }
    if (check != uk::TABLE_OK) return 0;
    uk::Executor e;
    e.start(src, h);
    uk::Setpoint sp[2];
    for (uint32_t k = 0; k < h.total_ticks && k < 20000; ++k) e.step(sp);
    return 0;
}
