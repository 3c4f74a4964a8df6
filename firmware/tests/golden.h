// Types of the golden vectors generated from protocol/vectors by tools/gen_vectors.py.
#ifndef UK_TEST_GOLDEN_H
#define UK_TEST_GOLDEN_H

#include <stddef.h>
#include <stdint.h>

struct GoldenFrame {
    const char* name;
    uint8_t type;
    uint8_t seq;
    const uint8_t* payload;
    size_t payload_len;
    const uint8_t* wire;
    size_t wire_len;
};

struct ExpectedFrame {
    uint8_t type;
    uint8_t seq;
    const uint8_t* payload;
    size_t payload_len;
};

struct BadStream {
    const char* name;
    const uint8_t* stream;
    size_t stream_len;
    const ExpectedFrame* frames;
    size_t frame_count;
    unsigned bad_crc;
    unsigned bad_frame;
};

struct GoldenSegment {
    uint8_t kind;
    uint32_t ticks;
    long long slope;
    long long curve;
};

struct GoldenWheel {
    const int32_t* rate_q16;
    const int64_t* position_q16;
    size_t ticks;  // number of expected outputs (= check_count)
    const GoldenSegment* segments;
    size_t segment_count;
    int32_t after_rate_q16;
    int64_t after_position_q16;
};

struct GoldenHeader {
    uint32_t format_version, header_bytes, slope_shift, curve_shift, k_ticks, k_slope, k_curve,
        period_us, counts_per_rev, wheel_radius_um, track_width_um, total_ticks,
        channels;  // 1: codes2 bit 4, the streams are channels A and B
};

struct GoldenTable {
    const char* name;
    const uint8_t* bytes;
    size_t size;
    const char* expect_error;
    uint32_t crc32;
    GoldenHeader header;
    int32_t right_radius_delta_um;
    const char* stream_order;     // "L"/"R" of each segment in stream order (format 3)
    const uint32_t* check_ticks;  // tick index of each expected output (all ticks, or checkpoints)
    size_t check_count;
    GoldenWheel left;
    GoldenWheel right;
};

#include "golden_vectors.inc"

#endif  // UK_TEST_GOLDEN_H
