// Where the control tick's cycles go, on the ATmega328P under simavr: the executor's step and one
// wheel's controller step timed alone with Timer1 at the CPU clock, over the compiled circle.
// Output on the UART: "executor cycles: mean M max X" and "controller cycles: mean M max X".
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdio.h>

#include "avr_check.h"
#include "core/controller.h"
#include "core/executor.h"
#include "core/table.h"

namespace {

// Running mean and max of timed spans.
struct Span {
    uint32_t sum;
    uint16_t max;
    uint16_t n;
    // Add one span of `d` cycles.
    void add(uint16_t d) {
        sum += d;
        ++n;
        if (d > max) max = d;
    }
    // Print "<name> cycles: mean M max X".
    void print(const char* name) const {
        printf("%s cycles: mean %lu max %u\r\n", name, static_cast<unsigned long>(n ? sum / n : 0), max);
    }
};

uk::Executor exec;
uk::WheelController ctl;

}  // namespace

// Replay 300 ticks of the circle, timing the executor and the left controller separately.
int main() {
    avr_check::stdout_to_uart();
    TCCR1A = 0;
    TCCR1B = static_cast<uint8_t>(1u << CS10);
    const uk::ByteSource src = uk::ram_source(avr_check::CIRCLE_TABLE, sizeof avr_check::CIRCLE_TABLE);
    uk::TableHeader h;
    if (uk::validate_table(src, &h) != uk::TABLE_OK) printf("table invalid\r\n");
    exec.start(src, h);
    ctl.reset();
    uk::ControllerGains g = {524288, 32768, 131072, 1966080, 80, 1024};
    Span e_span = {0, 0, 0}, c_span = {0, 0, 0};
    int32_t meas = 0;
    int32_t sink = 0;
    for (uint16_t k = 0; k < 300; ++k) {
        exec.prefetch();
        uk::Setpoint sp[2];
        uint16_t t0 = TCNT1;
        exec.step(sp);
        e_span.add(static_cast<uint16_t>(TCNT1 - t0));
        meas += 5;
        uk::ControllerInput in = {sp[0].rate_q16, sp[0].position_q16, meas, 5L << 16};
        t0 = TCNT1;
        const uk::ControllerOutput out = ctl.step(g, in);
        c_span.add(static_cast<uint16_t>(TCNT1 - t0));
        sink += out.pwm;
    }
    // The products alone, on operands the compiler cannot see.
    Span m32 = {0, 0, 0}, m16 = {0, 0, 0};
    volatile int32_t vg = 1966080, vv = 327680;
    volatile int16_t vs = -1234;
    for (uint8_t k = 0; k < 10; ++k) {
        const int32_t g = vg, v = vv;
        const int16_t s16 = vs;
        uint16_t t0 = TCNT1;
        sink += uk::mul_q16_q16(g, v);
        m32.add(static_cast<uint16_t>(TCNT1 - t0));
        t0 = TCNT1;
        sink += uk::mul_q16_q4(g, s16);
        m16.add(static_cast<uint16_t>(TCNT1 - t0));
    }
    m32.print("mul_q16_q16");
    m16.print("mul_q16_q4");
    e_span.print("executor");
    c_span.print("controller");
    printf("sink %ld\r\n", static_cast<long>(sink));
    sleep_mode();
    return 0;
}
