// Store tests: upload and commit into the spare slot, slot alternation, refusals, and a power cut
// at every EEPROM byte of an upload and commit (clean and torn) leaving the old or the new table.
#include <string.h>

#include <vector>

#include "check.h"
#include "core/proto.h"
#include "core/store.h"
#include "golden.h"
#include "hal/native/hal_native.h"
#include "table_builder.h"
#include "table_reference.h"

using namespace uk;

namespace {

const TableRequirements REQ = {10000, 1440};

// A valid table whose size grows with `segments` (distinct content per `seed`).
std::vector<uint8_t> table_of(int segments, int seed) {
    std::vector<test::Seg> left, right;
    for (int i = 0; i < segments; ++i) left.push_back(test::Seg{0, 5, (seed + 1) * 1000 + i, 0});
    right.push_back(test::Seg{2, static_cast<uint32_t>(5 * segments), 0, 0});
    return test::build_table(left, right, static_cast<uint32_t>(5 * segments));
}

// The table's trailing CRC-32 field (0 for a table too short to hold one).
uint32_t crc_field(const std::vector<uint8_t>& t) {
    const size_t n = t.size();
    if (n < 4) return 0;
    return static_cast<uint32_t>(t[n - 4]) | (static_cast<uint32_t>(t[n - 3]) << 8) |
           (static_cast<uint32_t>(t[n - 2]) << 16) | (static_cast<uint32_t>(t[n - 1]) << 24);
}

// Drive the store until its writer is idle (bounded).
void drain(Store& s) {
    for (int i = 0; i < 200000 && s.busy(); ++i) s.poll();
}

// Upload and commit a whole table; returns the commit result (0 = OK).
uint8_t upload(Store& s, const std::vector<uint8_t>& t, size_t chunk = 58) {
    uint8_t code = s.upload_begin(static_cast<uint16_t>(t.size()), crc_field(t));
    if (code != 0) return code;
    for (size_t off = 0; off < t.size(); off += chunk) {
        const uint8_t n = static_cast<uint8_t>(t.size() - off < chunk ? t.size() - off : chunk);
        for (int tries = 0; (code = s.upload_data(&t[off], n)) == 0xFF && tries < 100000; ++tries)
            s.poll();
        if (code != 0) return code;
        drain(s);
    }
    code = s.upload_commit(REQ);
    if (code != 0) return code;
    for (int i = 0;
         i < 200000 && s.commit_state() != COMMIT_DONE && s.commit_state() != COMMIT_FAILED; ++i) {
        s.poll();
    }
    return s.commit_state() == COMMIT_DONE ? 0 : s.commit_error();
}

// After a reboot the store holds exactly `a` or `b` (or nothing when a is empty), validly.
bool holds_one_of(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b, bool* got_b) {
    Store s;
    s.boot();
    if (s.table_len() == 0) {
        *got_b = false;
        return a.empty();
    }
    const ByteSource src = s.table_source();
    TableHeader h;
    if (validate_table(src, &h) != TABLE_OK) return false;
    std::vector<uint8_t> bytes(s.table_len());
    for (uint16_t i = 0; i < s.table_len(); ++i) bytes[i] = src.at(i);
    *got_b = bytes == b;
    return bytes == a || bytes == b;
}

}  // namespace

TEST(store_commits_and_alternates_slots) {
    native::reset_all();
    Store s;
    CHECK(s.boot());
    CHECK_EQ(s.table_len(), 0);
    CHECK_EQ(s.capacity(), EE_DATA_BYTES - SPARE_TABLE_BYTES);  // 846 on an Uno
    CHECK_EQ(s.capacity(), MAX_TABLE_BYTES);
    const std::vector<uint8_t> a = table_of(20, 1), b = table_of(30, 2), c = table_of(10, 3);
    CHECK_EQ(upload(s, a), 0);
    CHECK_EQ(s.table_len(), a.size());
    CHECK_EQ(s.table_crc32(), crc_field(a));
    CHECK_EQ(s.capacity(), EE_DATA_BYTES - a.size());
    CHECK_EQ(upload(s, b), 0);
    CHECK_EQ(s.table_crc32(), crc_field(b));
    CHECK_EQ(upload(s, c), 0);
    Store again;
    CHECK(again.boot());
    CHECK_EQ(again.table_crc32(), crc_field(c));
    CHECK_EQ(again.table_len(), c.size());
}

TEST(store_never_fills_up_so_a_big_table_can_be_replaced) {
    native::reset_all();
    Store s;
    s.boot();
    int k = 1;
    while (table_of(k + 1, 1).size() <= MAX_TABLE_BYTES) ++k;
    const std::vector<uint8_t> big = table_of(k, 1), too_big = table_of(k + 1, 2);
    CHECK(big.size() > MAX_TABLE_BYTES - 8);
    CHECK_EQ(upload(s, too_big), static_cast<uint8_t>(proto::Error::TOO_LARGE));
    CHECK_EQ(upload(s, big), 0);
    // Room is left beside the big table for a short table.
    CHECK(s.capacity() >= SPARE_TABLE_BYTES);
    CHECK_EQ(s.capacity(), EE_DATA_BYTES - big.size());
    std::vector<test::Seg> one(1, test::Seg{2, 5, 0, 0});
    const std::vector<uint8_t> tiny = test::build_table(one, one, 5);
    CHECK(tiny.size() <= SPARE_TABLE_BYTES);
    CHECK_EQ(upload(s, tiny), 0);
    CHECK_EQ(s.capacity(), MAX_TABLE_BYTES);
    int k3 = 1;
    while (table_of(k3 + 1, 3).size() <= MAX_TABLE_BYTES) ++k3;
    const std::vector<uint8_t> big2 = table_of(k3, 3);
    CHECK(big2.size() > MAX_TABLE_BYTES - 8);
    CHECK_EQ(upload(s, big2), 0);
    Store again;
    CHECK(again.boot());
    CHECK_EQ(again.table_crc32(), crc_field(big2));
}

TEST(store_refusals_keep_the_old_table) {
    native::reset_all();
    Store s;
    s.boot();
    const std::vector<uint8_t> a = table_of(10, 1);
    CHECK_EQ(upload(s, a), 0);
    CHECK_EQ(s.upload_begin(0, 0), static_cast<uint8_t>(proto::Error::TOO_LARGE));
    CHECK_EQ(s.upload_begin(static_cast<uint16_t>(s.capacity() + 1), 0),
             static_cast<uint8_t>(proto::Error::TOO_LARGE));
    std::vector<uint8_t> bad = table_of(30, 2);
    CHECK(bad.size() > 58);
    const uint32_t right_crc = crc_field(bad);
    bad[40] ^= 0x01;  // payload corrupted in transit; the host's CRC no longer matches
    CHECK_EQ(s.upload_begin(static_cast<uint16_t>(bad.size()), right_crc), 0);
    CHECK_EQ(s.upload_data(bad.data(), 58), 0);
    drain(s);
    CHECK_EQ(s.upload_commit(REQ), static_cast<uint8_t>(proto::Error::LENGTH_MISMATCH));
    s.upload_abort();
    std::vector<uint8_t> t = table_of(30, 2);
    t[40] ^= 1;
    // Upload with the CRC of the original bytes: CRC_MISMATCH.
    const std::vector<uint8_t> orig = table_of(30, 2);
    {
        uint8_t code = s.upload_begin(static_cast<uint16_t>(t.size()), crc_field(orig));
        CHECK_EQ(code, 0);
        for (size_t off = 0; off < t.size(); off += 58) {
            const uint8_t n = static_cast<uint8_t>(t.size() - off < 58 ? t.size() - off : 58);
            CHECK_EQ(s.upload_data(&t[off], n), 0);
            drain(s);
        }
        CHECK_EQ(s.upload_data(t.data(), 1), static_cast<uint8_t>(proto::Error::OVERFLOW));
        CHECK_EQ(s.upload_commit(REQ), 0);
        for (int i = 0; i < 1000 && s.commit_state() == COMMIT_DRAINING; ++i) s.poll();
        CHECK_EQ(s.commit_state(), COMMIT_FAILED);
        CHECK_EQ(s.commit_error(), static_cast<uint8_t>(proto::Error::CRC_MISMATCH));
    }
    // A table for another control period or encoder: PERIOD_MISMATCH / TABLE_INVALID.
    const std::vector<uint8_t> p5 =
        test::build_table({{2, 5, 0, 0}}, {{2, 5, 0, 0}}, 5, 0, 0, 5000, 1440);
    CHECK_EQ(upload(s, p5), static_cast<uint8_t>(proto::Error::PERIOD_MISMATCH));
    const std::vector<uint8_t> c2 =
        test::build_table({{2, 5, 0, 0}}, {{2, 5, 0, 0}}, 5, 0, 0, 10000, 20);
    CHECK_EQ(upload(s, c2), static_cast<uint8_t>(proto::Error::TABLE_INVALID));
    // Not a table at all but with a matching CRC of its first bytes: TABLE_INVALID.
    std::vector<uint8_t> junk(50, 0x42);
    const uint32_t jc = crc32(junk.data(), 46);
    for (int i = 0; i < 4; ++i) junk[46 + i] = static_cast<uint8_t>(jc >> (8 * i));
    CHECK_EQ(upload(s, junk), static_cast<uint8_t>(proto::Error::TABLE_INVALID));
    Store again;
    again.boot();
    CHECK_EQ(again.table_crc32(), crc_field(a));
}

TEST(store_power_cut_at_every_byte_keeps_old_or_new) {
    const std::vector<uint8_t> old_t = table_of(25, 1), new_t = table_of(40, 2);
    // Reference run without a cut: count the writes of the new upload and commit.
    native::reset_all();
    {
        Store s;
        s.boot();
        CHECK_EQ(upload(s, old_t), 0);
    }
    std::vector<uint8_t> image(native::eeprom(), native::eeprom() + native::eeprom_size());
    const uint32_t before = native::eeprom_writes();
    {
        Store s;
        s.boot();
        CHECK_EQ(upload(s, new_t), 0);
    }
    const int32_t total = static_cast<int32_t>(native::eeprom_writes() - before);
    CHECK(total > static_cast<int32_t>(new_t.size() / 2));
    int old_seen = 0, new_seen = 0, invalid = 0;
    for (int torn = 0; torn < 2; ++torn) {
        for (int32_t k = 0; k <= total; ++k) {
            native::reset_volatile();
            memcpy(native::eeprom(), image.data(), image.size());
            native::set_power_cut_after(k, torn != 0);
            {
                Store s;
                s.boot();
                upload(s, new_t);
            }
            native::set_power_cut_after(-1, false);
            bool got_new = false;
            if (!holds_one_of(old_t, new_t, &got_new)) ++invalid;
            if (got_new) {
                ++new_seen;
            } else {
                ++old_seen;
            }
            if (k == total) CHECK(got_new);
            if (k < total - 1) CHECK(!got_new);  // the switch is the very last byte written
        }
    }
    CHECK_EQ(invalid, 0);
    CHECK(old_seen > 0 && new_seen > 0);
    printf(
        "firmware unit tests: power cut at %d EEPROM writes x 2 (clean, torn): old %d, new %d, "
        "invalid %d\n",
        total + 1, old_seen, new_seen, invalid);
}

TEST(store_power_cut_on_first_upload_leaves_nothing_or_new) {
    const std::vector<uint8_t> t = table_of(15, 4);
    native::reset_all();
    const uint32_t before = native::eeprom_writes();
    {
        Store s;
        s.boot();
        CHECK_EQ(upload(s, t), 0);
    }
    const int32_t total = static_cast<int32_t>(native::eeprom_writes() - before);
    int invalid = 0;
    for (int32_t k = 0; k < total; ++k) {
        native::reset_all();
        native::set_power_cut_after(k, true);
        {
            Store s;
            s.boot();
            upload(s, t);
        }
        native::set_power_cut_after(-1, false);
        bool got_new = false;
        if (!holds_one_of(std::vector<uint8_t>(), t, &got_new)) ++invalid;
    }
    CHECK_EQ(invalid, 0);
}

TEST(store_writes_flow_while_eeprom_is_slow) {
    // 40 polls per byte stand in for the 3.3 ms write: upload_data reports "busy" instead of
    // blocking, and every byte still lands.
    native::reset_all();
    native::set_eeprom_busy_polls(40);
    Store s;
    s.boot();
    const std::vector<uint8_t> t = table_of(60, 5);
    CHECK_EQ(upload(s, t), 0);
    native::set_eeprom_busy_polls(0);
    Store again;
    again.boot();
    CHECK_EQ(again.table_crc32(), crc_field(t));
}

TEST(params_round_trip_and_corruption) {
    native::reset_all();
    Store s;
    s.boot();
    int32_t v[15];
    CHECK_EQ(s.params_load(v, 15), PARAMS_ABSENT);  // blank EEPROM
    int32_t w[15];                                  // in range of each parameter's storage type
    for (int i = 0; i < 15; ++i) w[i] = proto::PARAM_MAX[i] - i;
    CHECK(s.params_save(w, 15));
    drain(s);
    CHECK_EQ(s.params_load(v, 15), PARAMS_LOADED);
    CHECK(memcmp(v, w, sizeof v) == 0);
    native::eeprom()[10] ^= 0x10;
    CHECK_EQ(s.params_load(v, 15), PARAMS_BAD);  // magic present, CRC fails, no other slot
    native::eeprom()[10] ^= 0x10;
    native::eeprom()[2] = 9;  // another block version
    CHECK_EQ(s.params_load(v, 15), PARAMS_BAD);
    native::eeprom()[2] = 3;  // back to this firmware's version
    CHECK_EQ(s.params_load(v, 15), PARAMS_LOADED);
    // A second save goes to the other slot; the newer sequence wins, and a bad newer slot
    // falls back to the older one.
    int32_t w2[15];
    for (int i = 0; i < 15; ++i) w2[i] = proto::PARAM_MIN[i] + i;
    CHECK(s.params_save(w2, 15));
    drain(s);
    s.params_written(true);
    CHECK_EQ(s.params_load(v, 15), PARAMS_LOADED);
    CHECK(memcmp(v, w2, sizeof v) == 0);
    native::eeprom()[EE_PARAMS_ADDR[1] + 20] ^= 1;
    CHECK_EQ(s.params_load(v, 15), PARAMS_LOADED);
    CHECK(memcmp(v, w, sizeof v) == 0);
}

// Load the parameters a fresh Store finds; true when they equal `a` or `b` (got_b: they are b).
bool params_one_of(const int32_t* a, const int32_t* b, bool* got_b) {
    Store s;
    s.boot();
    int32_t v[15];
    if (s.params_load(v, 15) != PARAMS_LOADED) return false;
    *got_b = memcmp(v, b, sizeof v) == 0;
    return *got_b || memcmp(v, a, sizeof v) == 0;
}

// Two saves (a into slot A, b into slot B), then the third save (c, into slot A) starts; power
// is cut after `k` of its writes (-1: not cut). Returns the writes the third save made.
uint32_t third_save(const int32_t* a, const int32_t* b, const int32_t* c, int32_t k, bool torn) {
    native::reset_all();
    {
        Store s;
        s.boot();
        int32_t v[15];
        s.params_load(v, 15);
        s.params_save(a, 15);
        drain(s);
        s.params_written(true);
        s.params_save(b, 15);
        drain(s);
        s.params_written(true);
    }
    const uint32_t before = native::eeprom_writes();
    native::set_power_cut_after(k, torn);
    {
        Store s;
        s.boot();
        int32_t v[15];
        CHECK_EQ(s.params_load(v, 15), PARAMS_LOADED);
        s.params_save(c, 15);
        drain(s);
    }
    native::set_power_cut_after(-1, false);
    return native::eeprom_writes() - before;
}

TEST(params_power_cut_at_every_write_leaves_the_old_or_the_new_values) {
    int32_t a[15], b[15], c[15];
    for (int i = 0; i < 15; ++i) {
        const int32_t lo = proto::PARAM_MIN[i], hi = proto::PARAM_MAX[i];
        a[i] = lo + (hi - lo) / 3;
        b[i] = lo + (hi - lo) / 2;
        c[i] = hi;  // most bytes differ from a's
    }
    const int32_t total = static_cast<int32_t>(third_save(a, b, c, -1, false));
    CHECK(total >= 25);  // bytes that already hold their value are skipped
    int invalid = 0, new_seen = 0;
    for (int torn = 0; torn < 2; ++torn) {
        for (int32_t k = 0; k <= total; ++k) {
            third_save(a, b, c, k, torn != 0);
            bool got_c = false;
            if (!params_one_of(b, c, &got_c)) ++invalid;
            if (got_c) ++new_seen;
            if (k < total) CHECK(!got_c);  // the switch is the very last byte written
        }
    }
    CHECK_EQ(invalid, 0);
    CHECK_EQ(new_seen, 2);
    printf(
        "firmware unit tests: parameter save cut after each of its %d EEPROM writes x 2 (clean, "
        "torn): old or new values every time, invalid %d\n",
        total, invalid);
}

// What UPLOAD_COMMIT must answer for a table uploaded with its own trailing CRC as UPLOAD_BEGIN's.
uint8_t expected_commit(const std::vector<uint8_t>& t) {
    const uint32_t body = t.size() > 4 ? crc32(t.data(), static_cast<uint16_t>(t.size() - 4)) : 0;
    proto::Error e = proto::Error::OK;
    test::RefTable d;
    if (body != crc_field(t)) {
        e = proto::Error::CRC_MISMATCH;
    } else if (test::reference_check(t.data(), t.size(), true, &d) != TABLE_OK ||
               d.field[1] != REQ.counts_per_rev) {
        e = proto::Error::TABLE_INVALID;
    } else if (d.field[0] != REQ.period_us) {
        e = proto::Error::PERIOD_MISMATCH;
    }
    return static_cast<uint8_t>(e);
}

TEST(store_checks_uploads_in_every_chunk_size) {
    size_t uploads = 0;
    for (const test::Case& c : test::validation_cases()) {
        const uint8_t want = expected_commit(c.bytes);
        for (size_t chunk = 1; chunk <= 58; ++chunk, ++uploads) {
            native::reset_all();
            Store s;
            s.boot();
            const uint8_t got = upload(s, c.bytes, chunk);
            if (!CHECK_EQ(got, want)) {
                fprintf(stderr, "     case '%s', chunks of %zu\n", c.what, chunk);
                break;
            }
            // A refused table leaves nothing; an accepted one is what boot finds.
            Store again;
            CHECK(again.boot());
            if (!CHECK_EQ(again.table_len(), want == 0 ? c.bytes.size() : 0)) break;
        }
    }
    printf(
        "firmware unit tests: %zu uploads in chunks of 1..58 bytes answered as the reference "
        "checks say\n",
        uploads);
}

namespace {

// Put `t` in table slot A with a valid slot record (as an older firmware would have left it).
void place_in_slot_a(const std::vector<uint8_t>& t) {
    native::reset_all();
    uint8_t* ee = native::eeprom();
    for (size_t i = 0; i < t.size(); ++i) ee[EE_DATA_ADDR + i] = t[i];
    uint8_t rec[EE_RECORD_BYTES] = {EE_RECORD_MAGIC, 1};
    store_u16(rec + 2, EE_DATA_ADDR);
    store_u16(rec + 4, static_cast<uint16_t>(t.size()));
    store_u32(rec + 6, crc_field(t));
    store_u16(rec + 10, crc16(rec, 10));
    for (uint16_t i = 0; i < EE_RECORD_BYTES; ++i) ee[EE_RECORD_ADDR[0] + i] = rec[i];
}

}  // namespace

TEST(store_refuses_a_stored_version_2_table_at_boot) {
    // The same slot and record with a format 3 table: kept.
    const std::vector<uint8_t> v3 = table_of(10, 1);
    place_in_slot_a(v3);
    Store s;
    CHECK(s.boot());
    CHECK_EQ(s.table_len(), v3.size());
    // A valid version 2 table (the golden vector the device must refuse): refused like a corrupt
    // one (boot() false: TABLE_CORRUPT), no table.
    size_t found = 0;
    for (size_t i = 0; i < GOLDEN_TABLE_COUNT; ++i) {
        const GoldenTable& g = GOLDEN_TABLES[i];
        if (g.size < 5 || g.bytes[4] != 2 || strcmp(g.expect_error, "version") != 0) continue;
        ++found;
        place_in_slot_a(std::vector<uint8_t>(g.bytes, g.bytes + g.size));
        Store old;
        CHECK(!old.boot());
        CHECK_EQ(old.table_len(), 0);
    }
    CHECK(found >= 1);
}
