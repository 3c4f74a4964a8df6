// Where the control tick's cycles go, on the ATmega328P under simavr: the executor's bookkeeping
// (Executor::begin_tick) and the assembly tick of both wheels (integration, measurement,
// controllers: tick_wheels) timed alone with Timer1 at the CPU clock, over the compiled circle.
// Output on the UART: "executor bookkeeping cycles: mean M max X over N" and "wheels cycles: ...".
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdio.h>

#include "avr_check.h"
#include "core/executor.h"
#include "core/table.h"
#include "core/wheel.h"

namespace {

uk::Executor exec;
uk::WheelRun wheels[2];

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
    sleep_mode();
    return 0;
}
