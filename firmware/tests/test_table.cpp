// Table tests (format 3): a table written out by hand bit for bit; every golden table validated,
// decoded (header, segments, stream order), re-encoded byte for byte and its executor output
// compared tick by tick (bit-exact); malformed tables refused with the named check, the byte-fed
// validator equal to the whole-table reference on every case, truncation and mutation; the
// streaming hook (a table readable a few bytes at a time gives the same ticks, and a starved
// wheel stops the executor without a wrong setpoint); closed-form outputs of constant, linear and
// quadratic rate segments.
#include <string.h>

#include <string>

#include "check.h"
#include "core/executor.h"
#include "core/table.h"
#include "golden.h"
#include "table_builder.h"
#include "table_reference.h"

using namespace uk;

namespace {

// The check name of the validation section for a TableCheck value.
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

// One tick's output of both wheels.
struct TickOut {
    int32_t rate[2];
    int64_t position[2];
    bool operator==(const TickOut& o) const {
        return rate[0] == o.rate[0] && rate[1] == o.rate[1] && position[0] == o.position[0] &&
               position[1] == o.position[1];
    }
};

// Integrate both wheels of a begun tick; true when their setpoints are the reference's `want`.
bool integrated_tick_is(Executor& e, const TickOut& want) {
    integrate(e.wheels()[0]);
    integrate(e.wheels()[1]);
    bool same = true;
    for (uint8_t w = 0; w < 2; ++w) {
        same = same && setpoint(e.wheels()[w]).rate_q16 == want.rate[w] &&
               e.position_q16_full(w) == want.position[w];
    }
    return same;
}

// The executor semantics written out plainly on decoded segments (64-bit wrapping integers): the
// output of every tick, then one after the end. With `channels` the two streams are channels A
// and B integrated on their own, and the wheels' P and R are A + B (left) and A - B (right).
std::vector<TickOut> reference_run(const test::RefTable& d, bool channels = false) {
    std::vector<test::Seg> segs[2];
    for (size_t i = 0; i < d.segs.size(); ++i) segs[d.wheel[i]].push_back(d.segs[i]);
    const uint64_t total = d.field[5];
    uint64_t p[2] = {0, 0}, r[2] = {0, 0}, dd[2] = {0, 0}, j[2] = {0, 0}, left[2] = {0, 0};
    size_t next[2] = {0, 0};
    std::vector<TickOut> out;
    for (uint64_t k = 0; k <= total; ++k) {
        for (int c = 0; c < 2 && k < total; ++c) {
            if (left[c] == 0) {
                const test::Seg& s = segs[c][next[c]++];
                if (test::has_slope(s.kind))
                    dd[c] = static_cast<uint64_t>(s.slope) << d.slope_shift;
                j[c] =
                    test::has_curve(s.kind) ? static_cast<uint64_t>(s.curve) << d.curve_shift : 0;
                left[c] = s.ticks;
            }
            dd[c] += j[c];
            r[c] += dd[c];
            p[c] += r[c];
            --left[c];
        }
        TickOut t;
        for (int w = 0; w < 2; ++w) {
            uint64_t wp = p[w], wr = r[w];
            if (channels) {
                wp = w == 0 ? p[0] + p[1] : p[0] - p[1];
                wr = w == 0 ? r[0] + r[1] : r[0] - r[1];
            }
            t.rate[w] = k < total ? static_cast<int32_t>(static_cast<uint32_t>(wr >> 16)) : 0;
            t.position[w] = static_cast<int64_t>(wp) >> 16;
        }
        out.push_back(t);
    }
    return out;
}

// Whether a table's header sets the channels flag (codes2 bit 4).
bool channel_mode(const std::vector<uint8_t>& t) { return (t[8] & CODES2_CHANNELS) != 0; }

// The reference run of a valid table (wheel or channel mode as its header says).
std::vector<TickOut> reference_of(const std::vector<uint8_t>& t) {
    test::RefTable d;
    CHECK_EQ(test::reference_check(t.data(), t.size(), true, &d), TABLE_OK);
    return reference_run(d, channel_mode(t));
}

// A table with the channels flag set (the same streams read as channels A and B), CRC redone.
std::vector<uint8_t> as_channels(std::vector<uint8_t> t) {
    t[8] = static_cast<uint8_t>(t[8] | CODES2_CHANNELS);
    t.resize(t.size() - 4);
    return test::with_crc(t);
}

// The executor's output of one tick after prefetch() (or without it).
TickOut exec_tick(Executor& e, bool prefetch = true) {
    if (prefetch) e.prefetch();
    Setpoint sp[2];
    e.step(sp);
    TickOut t;
    for (uint8_t w = 0; w < 2; ++w) {
        t.rate[w] = sp[w].rate_q16;
        t.position[w] = e.position_q16_full(w);
        if (sp[w].position_q16 != static_cast<uint32_t>(t.position[w])) t.rate[w] ^= 0x5A5A;
    }
    return t;
}

// Start an executor on a validated RAM table.
bool start_on(Executor& e, const std::vector<uint8_t>& t, TableHeader* h) {
    const ByteSource src = ram_source(t.data(), static_cast<uint16_t>(t.size()));
    if (validate_table(src, h) != TABLE_OK) return false;
    e.start(src, *h);
    return true;
}

// Tables the executor tests replay: every kind, both shifts, long and 1-tick segments, many
// boundaries on one wheel while the other holds one segment.
std::vector<std::vector<uint8_t>> replay_tables() {
    std::vector<std::vector<uint8_t>> out;
    out.push_back(test::build_table({{0, 3, -5, 0}, {1, 4, 0, 77}, {3, 3, 1 << 20, -(1 << 30)}},
                                    {{2, 7, 0, 0}, {0, 3, 123456789, 0}}, 10, 4, 8));
    std::vector<test::Seg> ones, one_long;
    for (int i = 0; i < 40; ++i)
        ones.push_back({static_cast<uint8_t>(i & 3), 1, 1000 - 77 * i, 3 * i - 50});
    one_long.push_back({0, 40, -123456, 0});
    out.push_back(test::build_table(ones, one_long, 40, 12, 3));
    out.push_back(test::build_table(one_long, ones, 40, 40, 40));
    std::vector<test::Seg> a, b;
    for (int i = 0; i < 25; ++i) {
        a.push_back({static_cast<uint8_t>((i * 7) & 3), static_cast<uint32_t>(1 + (i * 13) % 9),
                     100000 * i - 900000, -3 * i});
        b.push_back({static_cast<uint8_t>((i * 5) & 3), static_cast<uint32_t>(1 + (i * 11) % 9),
                     -77777 * i, 1 << (i % 20)});
    }
    uint32_t sa = 0, sb = 0;
    for (const test::Seg& s : a) sa += s.ticks;
    for (const test::Seg& s : b) sb += s.ticks;
    if (sa < sb) a.push_back({2, sb - sa, 0, 0});
    if (sb < sa) b.push_back({2, sa - sb, 0, 0});
    out.push_back(test::build_table(a, b, sa > sb ? sa : sb, 6, 2));
    return out;
}

// Tables the executor tests replay in both modes: the replay tables as they are and read as
// channels, and a channel table whose entries fall on the same tick in both channels and on one
// channel alone, in every kind, with each channel's D and J of either sign (KEEP and CURVE keep
// a D that the other channel's entries must not disturb).
std::vector<std::vector<uint8_t>> executor_tables() {
    std::vector<std::vector<uint8_t>> out = replay_tables();
    const size_t n = out.size();
    for (size_t i = 0; i < n; ++i) out.push_back(as_channels(out[i]));
    const std::vector<test::Seg> a = {
        {0, 3, 700000, 0}, {1, 3, 0, -9000}, {2, 2, 0, 0}, {3, 4, -3, 12345},
        {0, 1, -1, 0},     {1, 5, 0, 1},     {2, 2, 0, 0}, {3, 3, 1 << 30, -(1 << 30)}};
    const std::vector<test::Seg> b = {{3, 3, -500000, 777}, {2, 3, 0, 0}, {0, 1, 1, 0},
                                      {1, 1, 0, -5},        {0, 4, 0, 0}, {3, 6, 99, -99},
                                      {1, 2, 0, 31},        {2, 3, 0, 0}};
    out.push_back(as_channels(test::build_table(a, b, 23, 9, 5)));
    return out;
}

}  // namespace

TEST(a_table_written_by_hand_bit_for_bit) {
    // one_tick: left SLOPE 1 tick slope 5, right SLOPE 1 tick slope -5, shifts 16/0, k_slope 2.
    // Stream: L "00 1 0 1110" (kind, n - 1 = 0, zigzag 10 as m = 14), R "00 1 0 1101" (9).
    const uint8_t hand[] = {0x55, 0x4b, 0x54, 0x42, 0x03, 0x10, 0x00, 0x20, 0x00,
                            0x90, 0x4e, 0xa0, 0x0b, 0x00, 0xf4, 0xfd, 0x01, 0xc0,
                            0x9a, 0x0c, 0x01, 0x74, 0xb4, 0x95, 0xae, 0x29, 0xd9};
    test::Header h;
    h.slope_shift = 16;
    h.wheel_radius_um = 32500;
    h.total_ticks = 1;
    const std::vector<uint8_t> built = test::build({{0, 1, 5, 0}}, {{0, 1, -5, 0}}, h);
    CHECK_EQ(built.size(), sizeof hand);
    CHECK(built.size() == sizeof hand && memcmp(built.data(), hand, sizeof hand) == 0);
    const ByteSource src = ram_source(hand, sizeof hand);
    TableHeader th;
    CHECK_EQ(validate_table(src, &th), TABLE_OK);
    CHECK_EQ(th.format_version, 3);
    CHECK_EQ(th.header_bytes, 21);
    CHECK_EQ(th.slope_shift, 16);
    CHECK_EQ(th.k_ticks, 0);
    CHECK_EQ(th.k_slope, 2);
    CHECK_EQ(th.k_curve, 0);
    CHECK(!th.channels);
    CHECK_EQ(th.period_us, 10000u);
    CHECK_EQ(th.counts_per_rev, 1440);
    CHECK_EQ(th.right_radius_delta_um, 0);
    CHECK_EQ(th.wheel_radius_um, 32500u);
    CHECK_EQ(th.track_width_um, 200000u);
    CHECK_EQ(th.total_ticks, 1u);
    Executor e;
    e.start(src, th);
    const TickOut t = exec_tick(e);
    CHECK_EQ(t.rate[0], 5);
    CHECK_EQ(t.position[0], 5);
    CHECK_EQ(t.rate[1], -5);
    CHECK_EQ(t.position[1], -5);
    CHECK(e.finished());
    CHECK(e.stream_done());
    // A right radius 1 mm smaller: zigzag 1999.
    h.right_radius_delta_um = -1000;
    const std::vector<uint8_t> smaller = test::build({{0, 1, 5, 0}}, {{0, 1, -5, 0}}, h);
    CHECK_EQ(validate_table(ram_source(smaller.data(), static_cast<uint16_t>(smaller.size())), &th),
             TABLE_OK);
    CHECK_EQ(th.right_radius_delta_um, -1000);
    // codes2 bit 4 is the channels flag, apart from k_curve; bits 5-7 are refused.
    std::vector<uint8_t> flagged = test::poke(built, 8, 0x13);
    const ByteSource fs = ram_source(flagged.data(), static_cast<uint16_t>(flagged.size()));
    CHECK_EQ(validate_table(fs, &th), TABLE_OK);
    CHECK(th.channels);
    CHECK_EQ(th.k_curve, 3);
    TableHeader ph;
    CHECK(parse_header(fs, &ph));
    CHECK(ph.channels);
    CHECK_EQ(ph.k_curve, 3);
    for (uint8_t bit = 0x20; bit != 0; bit = static_cast<uint8_t>(bit << 1)) {
        flagged = test::poke(built, 8, static_cast<uint8_t>(0x10 | bit));
        CHECK_EQ(
            validate_table(ram_source(flagged.data(), static_cast<uint16_t>(flagged.size())), &th),
            TABLE_HEADER);
    }
}

TEST(golden_tables_replay_bit_exact) {
    size_t replayed = 0, refused_versions = 0, channel_tables = 0;
    for (size_t i = 0; i < GOLDEN_TABLE_COUNT; ++i) {
        const GoldenTable& g = GOLDEN_TABLES[i];
        const ByteSource src = ram_source(g.bytes, static_cast<uint16_t>(g.size));
        TableHeader h;
        const TableCheck c = validate_table(src, &h);
        // Versions 1 and 2 are the host's to read (it uploads them as version 3).
        const bool old_version =
            g.size > 4 && (g.bytes[4] == 1 || g.bytes[4] == 2) && memcmp(g.bytes, "UKTB", 4) == 0;
        const char* expect =
            old_version ? (g.size < TABLE_MIN_BYTES ? "size" : "version") : g.expect_error;
        if (expect[0] != '\0') {
            if (!CHECK(strcmp(check_name(c), expect) == 0)) {
                fprintf(stderr, "     table %s: got '%s', expected '%s'\n", g.name, check_name(c),
                        expect);
            }
            CHECK_EQ(test::reference_check(g.bytes, g.size), c);
            if (old_version) ++refused_versions;
            continue;
        }
        if (!CHECK_EQ(c, TABLE_OK)) {
            fprintf(stderr, "     table %s: %s\n", g.name, check_name(c));
            continue;
        }
        CHECK_EQ(h.format_version, g.header.format_version);
        CHECK_EQ(h.header_bytes, g.header.header_bytes);
        CHECK_EQ(h.slope_shift, g.header.slope_shift);
        CHECK_EQ(h.curve_shift, g.header.curve_shift);
        CHECK_EQ(h.k_ticks, g.header.k_ticks);
        CHECK_EQ(h.k_slope, g.header.k_slope);
        CHECK_EQ(h.k_curve, g.header.k_curve);
        CHECK_EQ(h.channels ? 1u : 0u, g.header.channels);
        if (h.channels) ++channel_tables;
        CHECK_EQ(h.period_us, g.header.period_us);
        CHECK_EQ(h.counts_per_rev, g.header.counts_per_rev);
        CHECK_EQ(h.right_radius_delta_um, g.right_radius_delta_um);
        CHECK_EQ(h.wheel_radius_um, g.header.wheel_radius_um);
        CHECK_EQ(h.track_width_um, g.header.track_width_um);
        CHECK_EQ(h.total_ticks, g.header.total_ticks);
        CHECK_EQ(read_u32(src, static_cast<uint16_t>(g.size - 4)), g.crc32);
        // Segments: per wheel as listed, in the stream order listed.
        test::RefTable d;
        CHECK_EQ(test::reference_check(g.bytes, g.size, true, &d), TABLE_OK);
        std::string order;
        std::vector<test::Seg> segs[2];
        for (size_t s = 0; s < d.segs.size(); ++s) {
            order += d.wheel[s] ? 'R' : 'L';
            segs[d.wheel[s]].push_back(d.segs[s]);
        }
        if (!CHECK(order == g.stream_order)) fprintf(stderr, "     table %s: order\n", g.name);
        const GoldenWheel* wheels[2] = {&g.left, &g.right};
        bool same = true;
        for (int w = 0; w < 2; ++w) {
            same = same && segs[w].size() == wheels[w]->segment_count;
            for (size_t s = 0; same && s < segs[w].size(); ++s) {
                const GoldenSegment& e = wheels[w]->segments[s];
                same = segs[w][s].kind == e.kind && segs[w][s].ticks == e.ticks &&
                       (!test::has_slope(e.kind) || segs[w][s].slope == e.slope) &&
                       (!test::has_curve(e.kind) || segs[w][s].curve == e.curve);
            }
        }
        if (!CHECK(same)) fprintf(stderr, "     table %s: segments\n", g.name);
        // Re-encoded by the writer rules: the same bytes.
        test::Header wh;
        wh.slope_shift = h.slope_shift;
        wh.curve_shift = h.curve_shift;
        wh.period_us = h.period_us;
        wh.counts_per_rev = h.counts_per_rev;
        wh.right_radius_delta_um = h.right_radius_delta_um;
        wh.wheel_radius_um = h.wheel_radius_um;
        wh.track_width_um = h.track_width_um;
        wh.total_ticks = h.total_ticks;
        std::vector<uint8_t> again = test::build(segs[0], segs[1], wh);
        if (h.channels) again = as_channels(again);
        if (!CHECK(again.size() == g.size && memcmp(again.data(), g.bytes, g.size) == 0))
            fprintf(stderr, "     table %s: re-encoded differently\n", g.name);
        // Replayed with prefetch() between ticks, and with the table readable 3 bytes at a time.
        for (int mode = 0; mode < 2; ++mode) {
            Executor e;
            e.start(src, h);
            uint16_t limit = h.header_bytes;
            bool exact = true;
            size_t next = 0;
            for (uint32_t k = 0; k < h.total_ticks && exact; ++k) {
                TickOut t;
                for (;;) {
                    if (mode == 1) e.set_limit(limit);
                    e.prefetch();
                    if (mode == 0 || e.begin_tick() != Executor::TICK_STARVED) break;
                    limit = static_cast<uint16_t>(limit + 3u);
                }
                if (mode == 1) {
                    // begin_tick() ran: integrate as the control tick does.
                    integrate(e.wheels()[0]);
                    integrate(e.wheels()[1]);
                    for (uint8_t w = 0; w < 2; ++w) {
                        t.rate[w] = setpoint(e.wheels()[w]).rate_q16;
                        t.position[w] = e.position_q16_full(w);
                    }
                } else {
                    t = exec_tick(e, false);
                }
                if (next < g.check_count && g.check_ticks[next] == k) {
                    for (uint8_t w = 0; w < 2; ++w) {
                        exact = exact && t.rate[w] == wheels[w]->rate_q16[next] &&
                                t.position[w] == wheels[w]->position_q16[next];
                    }
                    ++next;
                }
            }
            if (!CHECK(exact)) fprintf(stderr, "     table %s, mode %d\n", g.name, mode);
            CHECK_EQ(next, g.check_count);
            CHECK(e.finished());
            CHECK(e.stream_done());
            const TickOut after = exec_tick(e);
            for (uint8_t w = 0; w < 2; ++w) {
                CHECK_EQ(after.rate[w], wheels[w]->after_rate_q16);
                CHECK_EQ(after.position[w], wheels[w]->after_position_q16);
            }
        }
        ++replayed;
    }
    printf(
        "firmware unit tests: %zu golden tables checked (%zu replayed, %zu of them in channel "
        "mode; %zu of versions 1-2 refused)\n",
        GOLDEN_TABLE_COUNT, replayed, channel_tables, refused_versions);
    CHECK(channel_tables >= 1);
}

TEST(executor_equals_the_reference_run) {
    size_t channel_tables = 0;
    for (const std::vector<uint8_t>& t : executor_tables()) {
        const std::vector<TickOut> ref = reference_of(t);
        if (channel_mode(t)) ++channel_tables;
        Executor e;
        TableHeader h;
        CHECK(start_on(e, t, &h));
        bool same = true;
        for (const TickOut& want : ref) same = same && exec_tick(e) == want;
        if (!CHECK(same))
            fprintf(stderr, "     table of %zu bytes, channels %d\n", t.size(), channel_mode(t));
        CHECK(e.finished());
    }
    CHECK_EQ(channel_tables, replay_tables().size() + 1);
}

TEST(the_tick_never_decodes_and_a_starved_wheel_changes_nothing) {
    size_t starved = 0;
    for (const std::vector<uint8_t>& t : executor_tables()) {
        Executor e;
        TableHeader h;
        CHECK(start_on(e, t, &h));
        // Without prefetch() nothing is decoded: the first tick is starved, and stays so.
        for (int i = 0; i < 3; ++i) CHECK_EQ(e.begin_tick(), Executor::TICK_STARVED);
        CHECK(!e.advance());
        Setpoint sp[2];
        e.step(sp);
        CHECK_EQ(sp[0].rate_q16, 0);
        CHECK_EQ(e.position_q16_full(0), 0);
        // Prefetch before each tick but two in five (begin_tick() then enters the segments
        // prefetch() decoded): a starved tick changes no state (P, R, D, J of both wheels); the
        // next prefetch() and tick go on exactly as if it had not happened.
        const std::vector<TickOut> ref = reference_of(t);
        size_t k = 0, calls = 0;
        bool same = true;
        while (k + 1 < ref.size() && calls < 4 * ref.size()) {
            ++calls;
            if (calls % 5 > 1) e.prefetch();  // skipped twice in a row
            WheelExecutor before[2];
            memcpy(before, e.wheels(), sizeof before);
            const Executor::Tick step = e.begin_tick();
            if (step == Executor::TICK_STARVED) {
                ++starved;
                for (uint8_t w = 0; w < 2; ++w) {
                    const WheelExecutor& now = e.wheels()[w];
                    const WheelExecutor& was = before[w];
                    same = same && memcmp(&now.p, &was.p, sizeof now.p) == 0 &&
                           memcmp(&now.r, &was.r, sizeof now.r) == 0 &&
                           memcmp(&now.d, &was.d, sizeof now.d) == 0 &&
                           memcmp(&now.j, &was.j, sizeof now.j) == 0;
                }
                continue;
            }
            CHECK_EQ(step, Executor::TICK_RUN);
            same = integrated_tick_is(e, ref[k]) && same;
            ++k;
        }
        CHECK(same);
        CHECK_EQ(k + 1, ref.size());
        CHECK_EQ(e.begin_tick(), Executor::TICK_ENDED);
    }
    CHECK(starved > 0);
}

TEST(a_table_readable_a_few_bytes_at_a_time_gives_the_same_ticks) {
    size_t starved_ticks = 0;
    for (const std::vector<uint8_t>& t : executor_tables()) {
        const std::vector<TickOut> ref = reference_of(t);
        for (uint16_t step : {1, 2, 5}) {
            Executor e;
            TableHeader h;
            CHECK(start_on(e, t, &h));
            uint16_t limit = 0;
            e.set_limit(limit);
            size_t k = 0;
            bool same = true;
            // Each pass: the limit grows by `step` bytes, prefetch(), then one tick unless
            // starved (a starved tick changes nothing and waits for more bytes).
            while (k + 1 < ref.size() && limit < t.size() + 10u) {
                e.prefetch();
                if (e.begin_tick() == Executor::TICK_STARVED) {
                    ++starved_ticks;
                    limit = static_cast<uint16_t>(limit + step);
                    e.set_limit(limit);
                    continue;
                }
                same = integrated_tick_is(e, ref[k]) && same;
                ++k;
            }
            CHECK(same);
            CHECK_EQ(k + 1, ref.size());
            CHECK(e.finished());
            CHECK(e.stream_done());
        }
        // A limit that never reaches the stream's last bytes: the run starves before the end
        // and stays starved; no tick past the decoded segments runs.
        Executor e;
        TableHeader h;
        CHECK(start_on(e, t, &h));
        e.set_limit(static_cast<uint16_t>(t.size() - 6));
        uint32_t ran = 0;
        for (size_t i = 0; i < ref.size() + 5; ++i) {
            e.prefetch();
            if (e.begin_tick() == Executor::TICK_RUN) ++ran;
        }
        CHECK(ran < h.total_ticks);
        CHECK(!e.stream_done());
        CHECK_EQ(e.begin_tick(), Executor::TICK_STARVED);
    }
    CHECK(starved_ticks > 0);
}

TEST(constant_rate_and_ramp_closed_form) {
    // Left: a step to 3.5 counts/tick (one-tick SLOPE, then SLOPE 0 for the rest).
    // Right: a linear ramp, SLOPE of 0.25 counts/tick per tick for 40 ticks.
    const int64_t step = static_cast<int64_t>(3.5 * 4294967296.0);
    const int64_t ramp = static_cast<int64_t>(0.25 * 4294967296.0);
    const std::vector<uint8_t> t =
        test::build_table({{0, 1, step >> 8, 0}, {0, 39, 0, 0}}, {{0, 40, ramp >> 8, 0}}, 40, 8, 0);
    Executor e;
    TableHeader h;
    CHECK(start_on(e, t, &h));
    for (int k = 0; k < 40; ++k) {
        const TickOut o = exec_tick(e);
        CHECK_EQ(o.rate[0], static_cast<int32_t>(3.5 * 65536));
        CHECK_EQ(o.position[0], static_cast<int64_t>(3.5 * 65536) * (k + 1));
        CHECK_EQ(o.rate[1], (k + 1) * 16384);
        CHECK_EQ(o.position[1], 16384LL * (k + 1) * (k + 2) / 2);
    }
    const TickOut o = exec_tick(e);
    CHECK_EQ(o.rate[0], 0);
    CHECK_EQ(o.position[0], static_cast<int64_t>(3.5 * 65536) * 40);
}

TEST(curve_segment_closed_form) {
    // J = 2^20 (2^-32 count/tick^3): D_n = nJ, R_n = J n(n+1)/2, P_n = J n(n+1)(n+2)/6.
    const std::vector<uint8_t> t =
        test::build_table({{1, 100, 0, 1}}, {{2, 100, 0, 0}}, 100, 0, 20);
    Executor e;
    TableHeader h;
    CHECK(start_on(e, t, &h));
    const int64_t J = 1LL << 20;
    for (int64_t n = 1; n <= 100; ++n) {
        const TickOut o = exec_tick(e);
        const int64_t r = J * n * (n + 1) / 2;
        const int64_t p = J * n * (n + 1) * (n + 2) / 6;
        CHECK_EQ(o.rate[0], static_cast<int32_t>(r >> 16));
        CHECK_EQ(o.position[0], p >> 16);
        CHECK_EQ(o.rate[1], 0);
    }
}

TEST(malformed_tables_are_refused_with_their_check_in_every_chunk_size) {
    size_t runs = 0;
    for (const test::Case& c : test::validation_cases()) {
        const uint8_t* t = c.bytes.data();
        const size_t n = c.bytes.size();
        TableHeader h;
        const TableCheck ref = test::reference_check(t, n);
        const TableCheck whole = validate_table(ram_source(t, static_cast<uint16_t>(n)), &h);
        if (!CHECK_EQ(ref, c.expect) || !CHECK_EQ(whole, c.expect)) {
            fprintf(stderr, "     case '%s': reference %s, validate_table %s, expected %s\n",
                    c.what, check_name(ref), check_name(whole), check_name(c.expect));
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
        const TableCheck ref = test::reference_check(g.bytes, g.size);
        for (size_t chunk = 1; chunk <= 58; ++chunk, ++runs) {
            if (!CHECK_EQ(test::chunked_check(g.bytes, g.size, chunk), ref)) {
                fprintf(stderr, "     golden table %s, chunks of %zu\n", g.name, chunk);
                break;
            }
        }
    }
    printf("firmware unit tests: %zu chunked table checks agree with the whole-table checks\n",
           runs);
}

TEST(byte_fed_checks_match_the_reference_on_every_mutation_and_truncation) {
    std::vector<std::vector<uint8_t>> bases = replay_tables();
    bases.push_back(test::build_table({{0, 10, 100, 0}}, {{2, 10, 0, 0}}, 10));
    for (size_t i = 0; i < GOLDEN_TABLE_COUNT; ++i) {
        if (GOLDEN_TABLES[i].size < 300)
            bases.push_back(std::vector<uint8_t>(GOLDEN_TABLES[i].bytes,
                                                 GOLDEN_TABLES[i].bytes + GOLDEN_TABLES[i].size));
    }
    const uint8_t values[] = {0x00, 0x01, 0x02, 0x03, 0x10, 0x28, 0x29, 0x7F, 0x80, 0x81, 0xFF};
    size_t mismatches = 0, runs = 0;
    unsigned seen = 0;
    for (const std::vector<uint8_t>& base : bases) {
        std::vector<std::vector<uint8_t>> variants;
        for (size_t off = 0; off < base.size(); ++off) {
            for (uint8_t value : values) {
                variants.push_back(test::poke(base, off, value, off < base.size() - 4));
                variants.push_back(test::poke(base, off, value, false));
            }
            for (int bit = 0; bit < 8; ++bit)
                variants.push_back(
                    test::poke(base, off, base[off] ^ (1u << bit), off < base.size() - 4));
        }
        for (size_t n = 0; n < base.size(); ++n) {
            std::vector<uint8_t> cut(base.begin(), base.begin() + n);
            variants.push_back(cut);
            if (n >= 4) variants.push_back(test::fix_crc(cut));
            cut.push_back(0);
            if (cut.size() >= 4) variants.push_back(test::fix_crc(cut));
        }
        for (const std::vector<uint8_t>& t : variants) {
            const TableCheck ref = test::reference_check(t.data(), t.size());
            seen |= 1u << ref;
            TableHeader h;
            ++runs;
            if (validate_table(ram_source(t.data(), static_cast<uint16_t>(t.size())), &h) != ref)
                ++mismatches;
            for (size_t chunk : {size_t(1), size_t(7)}) {
                ++runs;
                if (test::chunked_check(t.data(), t.size(), chunk) != ref) ++mismatches;
            }
            if (test::chunked_check(t.data(), t.size(), 1, false) !=
                test::reference_check(t.data(), t.size(), false))
                ++mismatches;
        }
    }
    CHECK_EQ(mismatches, 0u);
    CHECK(runs > 10000);
    CHECK_EQ(seen, 0x1FFu);  // every check was the answer to some variant
    printf("firmware unit tests: %zu mutated or truncated tables checked byte-fed\n", runs);
}
