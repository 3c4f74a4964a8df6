// Where the control tick's cycles go, on the ATmega328P under simavr: the executor's bookkeeping
// (Executor::begin_tick) and the assembly tick of both wheels (integration, measurement,
// controllers: tick_wheels) timed alone with Timer1 at the CPU clock, over the compiled circle.
// Then what the main loop spends on the table (never in the tick), over the compiled figure eight
// read from RAM and from the EEPROM: Executor::prefetch() per decoded segment, and the byte-fed
// TableValidator per table byte (an upload's chunks, the check at boot), and the same over the
// figure eight in channel mode (from RAM). Last, begin_tick() on the ticks at which it enters the
// segments itself (prefetch() left out just before them), in wheel and in channel mode.
// Output on the UART: "executor bookkeeping cycles: mean M max X over N", "wheels cycles: ...",
// "prefetch <ram|eeprom> segment cycles: mean M max X over N" (per decoded segment; X: the longest
// call), "validator <ram|eeprom> cycles: mean M max X over N" (per byte) and "begin_tick
// entering <wheels|channels> cycles: mean M max X over N".
#include <avr/eeprom.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdio.h>

#include "avr_check.h"
#include "core/executor.h"
#include "core/store.h"
#include "core/table.h"
#include "core/wheel.h"

namespace {

uk::Executor exec;
uk::WheelRun wheels[2];

// ByteSource read function over the EEPROM from address 0.
uint8_t eeprom_source_read(const void*, uint16_t offset) {
    return eeprom_read_byte(reinterpret_cast<const uint8_t*>(offset));
}

// Replay a table with every prefetch() timed: its cycles per decoded segment (the calls that
// decoded, over the segments they decoded) and the byte-fed validator's cycles per byte.
void time_decoding(const uk::ByteSource& src, const char* what) {
    uk::TableValidator v;
    v.begin(src.size);
    avr_check::Span feed = {0, 0, 0};
    for (uint16_t i = 0; i < src.size; ++i) {
        const uint8_t byte = src.at(i);
        const uint16_t t0 = TCNT1;
        v.feed(byte);
        feed.add(static_cast<uint16_t>(TCNT1 - t0));
    }
    uk::TableHeader h;
    if (v.finish(true) != uk::TABLE_OK || !uk::parse_header(src, &h)) printf("table invalid\r\n");
    exec.start(src, h);
    uint32_t cycles = 0, segments = 0;
    uint16_t longest = 0;
    for (uint32_t k = 0; k < h.total_ticks; ++k) {
        uint32_t before[2];
        for (uint8_t w = 0; w < 2; ++w) {
            const uk::WheelExecutor& e = exec.wheels()[w];
            before[w] = e.next_ready ? e.next_ends_at : 0xFFFFFFFFul;
        }
        const uint16_t t0 = TCNT1;
        exec.prefetch();
        const uint16_t d = static_cast<uint16_t>(TCNT1 - t0);
        uint8_t decoded = 0;
        for (uint8_t w = 0; w < 2; ++w) {
            const uk::WheelExecutor& e = exec.wheels()[w];
            if (e.next_ready && e.next_ends_at != before[w]) ++decoded;
        }
        if (decoded) {
            cycles += d;
            segments += decoded;
            if (d > longest) longest = d;
        }
        if (exec.begin_tick() != uk::Executor::TICK_RUN) printf("starved at %lu\r\n", k);
    }
    printf("prefetch %s segment cycles: mean %lu max %u over %lu\r\n", what,
           static_cast<unsigned long>(segments ? cycles / segments : 0), longest,
           static_cast<unsigned long>(segments));
    char name[32];
    snprintf(name, sizeof name, "validator %s", what);
    feed.print(name);
}

// Replay a table with prefetch() left out before every tick at which a segment is entered, so
// that begin_tick() enters it (the decoded one) inside the tick: its cycles on those ticks.
void time_entering(const uk::ByteSource& src, const char* what) {
    uk::TableHeader h;
    if (uk::validate_table(src, &h) != uk::TABLE_OK) printf("table invalid\r\n");
    exec.start(src, h);
    avr_check::Span span = {0, 0, 0};
    for (uint32_t k = 0; k < h.total_ticks; ++k) {
        const uint32_t ticks_left = h.total_ticks - k;
        const uk::WheelExecutor* w = exec.wheels();
        const bool due = w[0].ends_at == ticks_left || w[1].ends_at == ticks_left;
        const bool ready = (w[0].ends_at != ticks_left || w[0].next_ready) &&
                           (w[1].ends_at != ticks_left || w[1].next_ready);
        // Not due: prefetch() decodes ahead; due with a slot still empty (a one-tick segment
        // before): prefetch() decodes and enters.
        if (!due || !ready) exec.prefetch();
        const uint16_t t0 = TCNT1;
        const uk::Executor::Tick tick = exec.begin_tick();
        const uint16_t d = static_cast<uint16_t>(TCNT1 - t0);
        if (due && ready) span.add(d);
        if (tick != uk::Executor::TICK_RUN) printf("starved at %lu\r\n", k);
    }
    char name[40];
    snprintf(name, sizeof name, "begin_tick entering %s", what);
    span.print(name);
}

// The validator's cycles over a table alone, fed as an upload's check is (Store::check_written:
// blocks of UPLOAD_CHECK_BYTES): per byte (mean), and per block (max: one step of the main loop).
void time_checks(const uk::ByteSource& src, const char* what) {
    uk::TableValidator v;
    v.begin(src.size);
    uint32_t sum = 0;
    uint16_t longest = 0;
    for (uint16_t i = 0; i < src.size; i = static_cast<uint16_t>(i + uk::UPLOAD_CHECK_BYTES)) {
        uint8_t buf[uk::UPLOAD_CHECK_BYTES];
        uint8_t n = 0;
        for (; n < uk::UPLOAD_CHECK_BYTES && i + n < src.size; ++n) buf[n] = src.at(i + n);
        const uint16_t t0 = TCNT1;
        v.feed(buf, n);
        const uint16_t d = static_cast<uint16_t>(TCNT1 - t0);
        sum += d;
        if (d > longest) longest = d;
    }
    if (v.finish(true) != uk::TABLE_OK) printf("table invalid\r\n");
    printf("validator %s cycles: %lu a byte, max %u a block of %u\r\n", what,
           static_cast<unsigned long>(sum / src.size), longest, uk::UPLOAD_CHECK_BYTES);
}

}  // namespace

// Replay 300 ticks of the circle with the default gains, the encoders 5 counts a tick behind.
int main() {
    avr_check::stdout_to_uart();
    TCCR1A = 0;
    TCCR1B = static_cast<uint8_t>(1u << CS10);
    const uk::ByteSource src =
        uk::ram_source(avr_check::CIRCLE_TABLE, sizeof avr_check::CIRCLE_TABLE);
    uk::TableHeader h;
    if (uk::validate_table(src, &h) != uk::TABLE_OK) printf("table invalid\r\n");
    exec.start(src, h);
    for (uk::WheelRun& w : wheels)
        w.gains = uk::controller_gains(524288, 32768, 131072, 1966080, 80, 1024);
    avr_check::Span e_span = {0, 0, 0}, w_span = {0, 0, 0};
    int32_t counts[2] = {0, 0};
    int32_t sink = 0;
    for (uint16_t k = 0; k < 300; ++k) {
        exec.prefetch();
        uint16_t t0 = TCNT1;
        const bool running = exec.begin_tick() == uk::Executor::TICK_RUN;
        e_span.add(static_cast<uint16_t>(TCNT1 - t0));
        counts[0] += 5;
        counts[1] += 5;
        t0 = TCNT1;
        uk::tick_wheels(wheels, running ? exec.wheels() : nullptr, counts);
        w_span.add(static_cast<uint16_t>(TCNT1 - t0));
        sink += wheels[0].pwm;
    }
    e_span.print("executor bookkeeping");
    w_span.print("wheels");
    printf("sink %ld\r\n", static_cast<long>(sink));
    const uint16_t n = sizeof avr_check::FIGURE_EIGHT_TABLE;
    time_decoding(uk::ram_source(avr_check::FIGURE_EIGHT_TABLE, n), "ram");
    eeprom_write_block(avr_check::FIGURE_EIGHT_TABLE, nullptr, n);
    uk::ByteSource ee;
    ee.read = eeprom_source_read;
    ee.ctx = nullptr;
    ee.size = n;
    time_decoding(ee, "eeprom");
    time_checks(uk::ram_source(avr_check::FIGURE_EIGHT_TABLE, n), "blocks");
    time_checks(uk::ram_source(avr_check::FILLER_TABLE, sizeof avr_check::FILLER_TABLE), "filler");
    const uk::ByteSource ch = uk::ram_source(avr_check::FIGURE_EIGHT_CHANNELS_TABLE,
                                             sizeof avr_check::FIGURE_EIGHT_CHANNELS_TABLE);
    time_decoding(ch, "ram channels");
    time_entering(uk::ram_source(avr_check::FIGURE_EIGHT_TABLE, n), "wheels");
    time_entering(ch, "channels");
    sleep_mode();
    return 0;
}
