// Table tests: every golden table validated, its segments re-encoded byte for byte and its
// executor output compared tick by tick (bit-exact); malformed tables refused with the named
// check; closed-form outputs of constant, linear and quadratic rate segments.
#include <string.h>

#include "check.h"
#include "core/executor.h"
#include "core/table.h"
#include "golden.h"
#include "table_builder.h"
#include "table_reference.h"

using namespace uk;

namespace {

// The check name of trajectory.md section 8 for a TableCheck value.
const char* check_name(TableCheck c) {
    switch (c) {
        case TABLE_OK:
            return "";
        case TABLE_SIZE:
            return "size";
        case TABLE_MAGIC:
            return "magic";
        case TABLE_VERSION:
            return "version";
        case TABLE_HEADER:
            return "header";
        case TABLE_CRC:
            return "crc";
        case TABLE_VARINT:
            return "varint";
        case TABLE_DURATION:
            return "duration";
        case TABLE_STREAM_LENGTH:
            return "stream_length";
    }
    return "?";
}

// Compare one wheel's segments and encoded stream with the golden description.
void check_segments(const GoldenTable& g, const GoldenWheel& w, uint8_t wheel,
                    const TableHeader& h) {
    std::vector<test::Seg> segs;
    for (size_t i = 0; i < w.segment_count; ++i) {
        const GoldenSegment& s = w.segments[i];
        segs.push_back(test::Seg{s.kind, s.ticks, s.slope, s.curve});
    }
    const std::vector<uint8_t> enc = test::encode_stream(segs);
    CHECK_EQ(enc.size(), h.stream_bytes[wheel]);
    CHECK(enc.size() == h.stream_bytes[wheel] &&
          memcmp(enc.data(), g.bytes + h.stream_offset(wheel), enc.size()) == 0);
}

}  // namespace

TEST(golden_tables_replay_bit_exact) {
    size_t replayed = 0;
    for (size_t i = 0; i < GOLDEN_TABLE_COUNT; ++i) {
        const GoldenTable& g = GOLDEN_TABLES[i];
        const ByteSource src = ram_source(g.bytes, static_cast<uint16_t>(g.size));
        TableHeader h;
        const TableCheck c = validate_table(src, &h);
        if (g.expect_error[0] != '\0') {
            if (!CHECK(strcmp(check_name(c), g.expect_error) == 0)) {
                fprintf(stderr, "     table %s: got '%s', expected '%s'\n", g.name, check_name(c),
                        g.expect_error);
            }
            continue;
        }
        if (!CHECK_EQ(c, TABLE_OK)) {
            fprintf(stderr, "     table %s: %s\n", g.name, check_name(c));
            continue;
        }
        CHECK_EQ(h.slope_shift, g.header.slope_shift);
        CHECK_EQ(h.curve_shift, g.header.curve_shift);
        CHECK_EQ(h.period_us, g.header.period_us);
        CHECK_EQ(h.counts_per_rev, g.header.counts_per_rev);
        CHECK_EQ(h.total_ticks, g.header.total_ticks);
        CHECK_EQ(h.segments[0], g.header.left_segments);
        CHECK_EQ(h.segments[1], g.header.right_segments);
        CHECK_EQ(read_u32(src, static_cast<uint16_t>(g.size - 4)), g.crc32);
        check_segments(g, g.left, 0, h);
        check_segments(g, g.right, 1, h);
        // Replay twice: decoding segments inside the tick, and ahead of it with prefetch().
        for (int mode = 0; mode < 2; ++mode) {
            Executor e;
            e.start(src, h);
            const GoldenWheel* wheels[2] = {&g.left, &g.right};
            bool exact = true;
            size_t next = 0;
            for (uint32_t k = 0; k < h.total_ticks; ++k) {
                Setpoint sp[2];
                if (mode == 1) e.prefetch();
                e.step(sp);
                if (next < g.check_count && g.check_ticks[next] == k) {
                    for (uint8_t w = 0; w < 2; ++w) {
                        exact = exact && sp[w].rate_q16 == wheels[w]->rate_q16[next] &&
                                e.position_q16_full(w) == wheels[w]->position_q16[next] &&
                                sp[w].position_q16 ==
                                    static_cast<uint32_t>(wheels[w]->position_q16[next]);
                    }
                    ++next;
                }
            }
            if (!CHECK(exact)) fprintf(stderr, "     table %s\n", g.name);
            CHECK_EQ(next, g.check_count);
            CHECK(e.finished());
            Setpoint after[2];
            e.step(after);
            for (uint8_t w = 0; w < 2; ++w) {
                CHECK_EQ(after[w].rate_q16, wheels[w]->after_rate_q16);
                CHECK_EQ(e.position_q16_full(w), wheels[w]->after_position_q16);
            }
        }
        ++replayed;
    }
    printf("firmware unit tests: %zu golden tables checked (%zu replayed)\n", GOLDEN_TABLE_COUNT,
           replayed);
}

TEST(constant_rate_and_ramp_closed_form) {
    // Left: a step to 3.5 counts/tick (one-tick SLOPE, then SLOPE 0 for the rest).
    // Right: a linear ramp, SLOPE of 0.25 counts/tick per tick for 40 ticks.
    const int64_t step = static_cast<int64_t>(3.5 * 4294967296.0);
    const int64_t ramp = static_cast<int64_t>(0.25 * 4294967296.0);
    const std::vector<uint8_t> t =
        test::build_table({{0, 1, step >> 8, 0}, {0, 39, 0, 0}}, {{0, 40, ramp >> 8, 0}}, 40, 8, 0);
    const ByteSource src = ram_source(t.data(), static_cast<uint16_t>(t.size()));
    TableHeader h;
    CHECK_EQ(validate_table(src, &h), TABLE_OK);
    Executor e;
    e.start(src, h);
    for (int k = 0; k < 40; ++k) {
        Setpoint sp[2];
        e.step(sp);
        CHECK_EQ(sp[0].rate_q16, static_cast<int32_t>(3.5 * 65536));
        CHECK_EQ(e.position_q16_full(0), static_cast<int64_t>(3.5 * 65536) * (k + 1));
        CHECK_EQ(sp[1].rate_q16, (k + 1) * 16384);
        CHECK_EQ(e.position_q16_full(1), 16384LL * (k + 1) * (k + 2) / 2);
    }
    Setpoint sp[2];
    e.step(sp);
    CHECK_EQ(sp[0].rate_q16, 0);
    CHECK_EQ(e.position_q16_full(0), static_cast<int64_t>(3.5 * 65536) * 40);
}

TEST(curve_segment_closed_form) {
    // J = 2^20 (2^-32 count/tick^3): D_n = nJ, R_n = J n(n+1)/2, P_n = J n(n+1)(n+2)/6.
    const std::vector<uint8_t> t =
        test::build_table({{1, 100, 0, 1}}, {{2, 100, 0, 0}}, 100, 0, 20);
    const ByteSource src = ram_source(t.data(), static_cast<uint16_t>(t.size()));
    TableHeader h;
    CHECK_EQ(validate_table(src, &h), TABLE_OK);
    Executor e;
    e.start(src, h);
    const int64_t J = 1LL << 20;
    for (int64_t n = 1; n <= 100; ++n) {
        Setpoint sp[2];
        e.step(sp);
        const int64_t r = J * n * (n + 1) / 2;
        const int64_t p = J * n * (n + 1) * (n + 2) / 6;
        CHECK_EQ(sp[0].rate_q16, static_cast<int32_t>(r >> 16));
        CHECK_EQ(e.position_q16_full(0), p >> 16);
        CHECK_EQ(sp[1].rate_q16, 0);
    }
}

TEST(malformed_tables_are_refused_in_order) {
    std::vector<uint8_t> good = test::build_table({{0, 10, 100, 0}}, {{2, 10, 0, 0}}, 10);
    TableHeader h;
    // Returns the check for a mutated copy (CRC recomputed when asked).
    auto check_of = [&](std::vector<uint8_t> t, bool fix_crc) {
        if (fix_crc && t.size() >= 4) {
            const uint32_t c = crc32(t.data(), static_cast<uint16_t>(t.size() - 4));
            for (int i = 0; i < 4; ++i) t[t.size() - 4 + i] = static_cast<uint8_t>(c >> (8 * i));
        }
        return validate_table(ram_source(t.data(), static_cast<uint16_t>(t.size())), &h);
    };
    CHECK_EQ(check_of(good, false), TABLE_OK);
    CHECK_EQ(check_of(std::vector<uint8_t>(good.begin(), good.begin() + 39), false), TABLE_SIZE);
    std::vector<uint8_t> t = good;
    t[0] = 'X';
    CHECK_EQ(check_of(t, true), TABLE_MAGIC);
    t = good;
    t[4] = 1;  // a version 1 table: the host converts one before it uploads
    CHECK_EQ(check_of(t, true), TABLE_VERSION);
    t = good;
    t[6] = 41;
    CHECK_EQ(check_of(t, true), TABLE_HEADER);
    t = good;
    t.push_back(0);
    CHECK_EQ(check_of(t, true), TABLE_SIZE);
    t = good;
    t[good.size() - 1] ^= 1;
    CHECK_EQ(check_of(t, false), TABLE_CRC);
    // Durations that do not sum to total_ticks.
    CHECK_EQ(check_of(test::build_table({{0, 9, 100, 0}}, {{2, 10, 0, 0}}, 10), false),
             TABLE_DURATION);
    // A zero-tick segment.
    CHECK_EQ(
        check_of(test::build_table({{0, 0, 100, 0}, {0, 10, 0, 0}}, {{2, 10, 0, 0}}, 10), false),
        TABLE_DURATION);
    // An over-long varint (11 continuation bytes) in the left stream.
    t = good;
    const size_t left = 36;
    t[32] = 12;  // left_bytes
    std::vector<uint8_t> body(t.begin(), t.begin() + 36);
    for (int i = 0; i < 11; ++i) body.push_back(0x80);
    body.push_back(0x01);
    body.insert(body.end(), good.begin() + left + 3, good.end() - 4);  // right stream
    body.resize(body.size() + 4);
    CHECK_EQ(check_of(body, true), TABLE_VARINT);
}

TEST(incremental_checks_match_the_whole_table_in_every_chunk_size) {
    size_t runs = 0;
    for (const test::Case& c : test::section8_cases()) {
        const uint8_t* t = c.bytes.data();
        const size_t n = c.bytes.size();
        TableHeader h;
        const TableCheck ref = test::reference_check(t, n);
        const TableCheck whole = validate_table(ram_source(t, static_cast<uint16_t>(n)), &h);
        if (!CHECK_EQ(ref, c.expect) || !CHECK_EQ(whole, c.expect)) {
            fprintf(stderr, "     case '%s': reference %s, validate_table %s\n", c.what,
                    check_name(ref), check_name(whole));
        }
        for (size_t chunk = 1; chunk <= 58; ++chunk, ++runs) {
            const TableCheck got = test::chunked_check(t, n, chunk);
            const TableCheck got_nocrc = test::chunked_check(t, n, chunk, false);
            if (!CHECK_EQ(got, c.expect) ||
                !CHECK_EQ(got_nocrc, test::reference_check(t, n, false))) {
                fprintf(stderr, "     case '%s', chunks of %zu: %s / %s without CRC\n", c.what,
                        chunk, check_name(got), check_name(got_nocrc));
                break;
            }
        }
    }
    for (size_t i = 0; i < GOLDEN_TABLE_COUNT; ++i) {
        const GoldenTable& g = GOLDEN_TABLES[i];
        for (size_t chunk = 1; chunk <= 58; ++chunk, ++runs) {
            if (!CHECK(strcmp(check_name(test::chunked_check(g.bytes, g.size, chunk)),
                              g.expect_error) == 0)) {
                fprintf(stderr, "     golden table %s, chunks of %zu\n", g.name, chunk);
                break;
            }
        }
    }
    printf("firmware unit tests: %zu chunked table checks agree with the whole-table checks\n",
           runs);
}

TEST(incremental_checks_match_the_reference_on_every_byte_mutation) {
    const std::vector<uint8_t> base =
        test::build_table({{0, 3, -5, 0}, {1, 4, 0, 77}, {3, 3, 1 << 20, 9}},
                          {{2, 7, 0, 0}, {0, 3, 123456789, 0}}, 10, 4, 8);
    const uint8_t values[] = {0x00, 0x01, 0x02, 0x28, 0x29, 0x7F, 0x80, 0x81, 0xFF};
    size_t mismatches = 0, runs = 0;
    for (size_t off = 0; off < base.size(); ++off) {
        for (uint8_t value : values) {
            for (int recrc = 0; recrc < 2; ++recrc) {
                const std::vector<uint8_t> t =
                    test::poke(base, off, value, recrc != 0 && off < base.size() - 4);
                const TableCheck ref = test::reference_check(t.data(), t.size());
                for (size_t chunk : {size_t(1), size_t(5), size_t(58)}) {
                    ++runs;
                    if (test::chunked_check(t.data(), t.size(), chunk) != ref) ++mismatches;
                }
            }
        }
    }
    CHECK_EQ(mismatches, 0u);
    CHECK(runs > 1000);
}
