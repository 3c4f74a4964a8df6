// libFuzzer target: arbitrary bytes as a trajectory table (format 3). Validation must never read
// out of bounds and must agree with the plain whole-table reference of the format's validation
// section however the bytes are chunked; every input that fits is uploaded through the store in
// chunks and must be answered as the reference says, and once committed must be read back
// identically. Every input is also executed (bounded) with the bytes readable a few at a time:
// the executor must never read at or past the limit, and on a valid table must give the ticks of
// the table executed whole.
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
    test::RefTable d;
    if (test::reference_check(data, size, true, &d) != uk::TABLE_OK ||
        d.field[1] != req.counts_per_rev) {
        return static_cast<uint8_t>(uk::proto::Error::TABLE_INVALID);
    }
    if (d.field[0] != req.period_us) return static_cast<uint8_t>(uk::proto::Error::PERIOD_MISMATCH);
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

// A RAM source that traps on a read at or past *limit (the executor's streaming hook).
struct Limited {
    const uint8_t* data;
    const uint16_t* limit;
};

// ByteSource read function of Limited.
uint8_t limited_read(const void* ctx, uint16_t offset) {
    const Limited* l = static_cast<const Limited*>(ctx);
    if (offset >= *l->limit) __builtin_trap();
    return l->data[offset];
}

// Execute `data` (header as parse_header reads it) with the readable limit growing by `step`
// bytes whenever the executor starves; on a valid table compare each tick with `whole`.
void replay_limited(const uint8_t* data, size_t size, const uk::TableHeader& h, uint16_t step,
                    uk::Executor* whole) {
    uint16_t limit = h.header_bytes;
    const Limited l = {data, &limit};
    uk::ByteSource src;
    src.read = limited_read;
    src.ctx = &l;
    src.size = static_cast<uint16_t>(size);
    uk::Executor e;
    e.start(src, h);
    e.set_limit(limit);
    for (uint32_t k = 0, passes = 0; k < 3000 && passes < 6000; ++passes) {
        e.prefetch();
        const uk::Executor::Tick t = e.begin_tick();
        if (t == uk::Executor::TICK_ENDED) break;
        if (t == uk::Executor::TICK_STARVED) {
            if (limit >= size) break;
            limit = static_cast<uint16_t>(limit + step > size ? size : limit + step);
            e.set_limit(limit);
            continue;
        }
        ++k;
        uk::integrate(e.wheels()[0]);
        uk::integrate(e.wheels()[1]);
        if (whole) {
            uk::Setpoint sp[2];
            whole->prefetch();
            whole->step(sp);
            for (uint8_t w = 0; w < 2; ++w) {
                if (uk::setpoint(e.wheels()[w]).position_q16 != sp[w].position_q16 ||
                    uk::setpoint(e.wheels()[w]).rate_q16 != sp[w].rate_q16)
                    __builtin_trap();
            }
        }
    }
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
            h.period_us ? h.period_us : 10000,
            static_cast<uint16_t>(h.counts_per_rev ? h.counts_per_rev : 1440)};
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
    // Any bytes whose header parses are executed (an unchecked stream is what a streamed run
    // sees before its CRC): bounded, never past the limit.
    if (h.header_bytes == 0 || h.header_bytes > size) return 0;
    const uint16_t step = static_cast<uint16_t>(1 + (size ? data[0] % 7 : 0));
    if (check != uk::TABLE_OK) {
        replay_limited(data, size, h, step, nullptr);
        return 0;
    }
    uk::Executor whole;
    whole.start(src, h);
    replay_limited(data, size, h, step, &whole);
    return 0;
}
