// Framing tests: CRC check values, every golden frame decoded and re-encoded byte for byte, every
// bad stream with its expected frames and counters, and random bytes into the parser.
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "core/crc.h"
#include "core/frame.h"
#include "golden.h"

using namespace uk;

namespace {

// Feed a byte stream; collect valid frames (type, seq, payload) and count drops.
struct Collected {
    uint8_t types[32];
    uint8_t seqs[32];
    uint8_t payloads[32][FRAME_MAX_PAYLOAD];
    uint8_t lens[32];
    size_t count;
    unsigned bad_crc;
    unsigned bad_frame;
};

void feed(FrameParser& p, const uint8_t* data, size_t len, Collected& c) {
    for (size_t i = 0; i < len; ++i) {
        const FrameEvent ev = p.push(data[i]);
        if (ev == FRAME_BAD) ++c.bad_frame;
        if (ev == FRAME_BAD_CRC) ++c.bad_crc;
        if (ev == FRAME_OK && c.count < 32) {
            c.types[c.count] = p.type();
            c.seqs[c.count] = p.seq();
            c.lens[c.count] = p.payload_len();
            memcpy(c.payloads[c.count], p.payload(), p.payload_len());
            ++c.count;
        }
    }
}

}  // namespace

TEST(crc_check_values) {
    const uint8_t digits[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    CHECK_EQ(crc16(digits, 9), 0x6F91);
    CHECK_EQ(crc32(digits, 9), 0xCBF43926u);
}

TEST(golden_frames_decode_and_encode) {
    CHECK(GOLDEN_FRAME_COUNT > 0);
    for (size_t i = 0; i < GOLDEN_FRAME_COUNT; ++i) {
        const GoldenFrame& g = GOLDEN_FRAMES[i];
        FrameParser p;
        p.reset();
        Collected c = {};
        feed(p, g.wire, g.wire_len, c);
        if (!CHECK_EQ(c.count, 1)) {
            fprintf(stderr, "     frame %zu (%s)\n", i, g.name);
            continue;
        }
        CHECK_EQ(c.types[0], g.type);
        CHECK_EQ(c.seqs[0], g.seq);
        CHECK_EQ(c.lens[0], g.payload_len);
        CHECK(memcmp(c.payloads[0], g.payload, g.payload_len) == 0);
        uint8_t wire[FRAME_MAX_WIRE];
        const uint8_t n =
            encode_frame(g.type, g.seq, g.payload, static_cast<uint8_t>(g.payload_len), wire);
        CHECK_EQ(n, g.wire_len);
        CHECK(memcmp(wire, g.wire, g.wire_len) == 0);
    }
}

TEST(bad_streams_give_expected_frames_and_counters) {
    CHECK(BAD_STREAM_COUNT > 0);
    for (size_t i = 0; i < BAD_STREAM_COUNT; ++i) {
        const BadStream& b = BAD_STREAMS[i];
        FrameParser p;
        p.reset();
        Collected c = {};
        feed(p, b.stream, b.stream_len, c);
        if (!CHECK_EQ(c.count, b.frame_count)) fprintf(stderr, "     case %s\n", b.name);
        for (size_t f = 0; f < c.count && f < b.frame_count; ++f) {
            CHECK_EQ(c.types[f], b.frames[f].type);
            CHECK_EQ(c.seqs[f], b.frames[f].seq);
            CHECK_EQ(c.lens[f], b.frames[f].payload_len);
            CHECK(memcmp(c.payloads[f], b.frames[f].payload, b.frames[f].payload_len) == 0);
        }
        if (!CHECK_EQ(c.bad_crc, b.bad_crc) || !CHECK_EQ(c.bad_frame, b.bad_frame)) {
            fprintf(stderr, "     case %s\n", b.name);
        }
    }
}

TEST(every_payload_length_round_trips) {
    FrameParser p;
    p.reset();
    uint8_t payload[FRAME_MAX_PAYLOAD];
    for (uint8_t len = 0; len <= FRAME_MAX_PAYLOAD; ++len) {
        for (uint8_t i = 0; i < len; ++i)
            payload[i] = static_cast<uint8_t>((i * 37 + len) & (i & 1 ? 0xFF : 0x0F));
        uint8_t wire[FRAME_MAX_WIRE];
        const uint8_t n = encode_frame(0x11, len, payload, len, wire);
        CHECK(n <= FRAME_MAX_WIRE);
        CHECK_EQ(wire[n - 1], 0);
        for (uint8_t i = 0; i + 1 < n; ++i) CHECK(wire[i] != 0);
        Collected c = {};
        feed(p, wire, n, c);
        CHECK_EQ(c.count, 1);
        CHECK_EQ(c.lens[0], len);
        CHECK(memcmp(c.payloads[0], payload, len) == 0);
    }
}

TEST(random_bytes_never_crash_and_resync) {
    FrameParser p;
    p.reset();
    srand(12345);
    uint8_t junk[4096];
    unsigned recovered = 0;
    for (int round = 0; round < 200; ++round) {
        const size_t n = static_cast<size_t>(rand() % 300);
        for (size_t i = 0; i < n; ++i) junk[i] = static_cast<uint8_t>(rand());
        Collected c = {};
        feed(p, junk, n, c);
        // Garbage then a delimiter then a good frame: the good frame is always received intact.
        const uint8_t payload[3] = {1, 2, 3};
        uint8_t wire[FRAME_MAX_WIRE + 1];
        wire[0] = 0;
        const uint8_t m = encode_frame(0x03, static_cast<uint8_t>(round), payload, 3, wire + 1);
        Collected good = {};
        feed(p, wire, m + 1u, good);
        if (good.count == 1 && good.seqs[0] == static_cast<uint8_t>(round)) ++recovered;
    }
    CHECK_EQ(recovered, 200);
}
