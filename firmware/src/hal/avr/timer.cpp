// AVR HAL, tick timer: Timer2 in CTC mode at 500 Hz folds the encoder edges into the 32-bit counts
// and every fifth interrupt latches them and flags a control tick (exactly 100 Hz).
#if defined(__AVR__)

#include <avr/interrupt.h>
#include <avr/sleep.h>
#include <util/atomic.h>

#include "avr.h"

namespace uk {
namespace hal {
namespace {

volatile int32_t enc_counts[2];  // brought up to date by each Timer2 interrupt
volatile uint8_t tick_phase;
volatile uint8_t ticks_pending;
volatile int32_t latched_counts[2];  // by input: [0] the left encoder's pins
bool enc_swap;                       // 1: the left wheel's counts are the right inputs'

}  // namespace

// See hal.h. Applied where tick_counts() reads, not in the interrupts (which the encoder decoder
// must not wait for).
void encoder_swap(bool swap) { enc_swap = swap; }

// Timer2: CTC at TICK_ISR_HZ (prescaler 128, 16 MHz / 128 / 250 = 500 Hz).
void tick_timer_init() {
    static_assert(TICK_ISR_HZ == 500, "Timer2 settings below give 500 Hz at 16 MHz");
    TCCR2A = static_cast<uint8_t>(1u << WGM21);
    TCCR2B = static_cast<uint8_t>((1u << CS22) | (1u << CS20));
    OCR2A = 249;
    TCNT2 = 0;
    TIFR2 = static_cast<uint8_t>(1u << OCF2A);
    TIMSK2 = static_cast<uint8_t>(1u << OCIE2A);
}

// See hal.h.
bool take_tick(uint8_t* missed) {
    uint8_t pending;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        pending = ticks_pending;
        ticks_pending = 0;
    }
    *missed = pending > 1 ? static_cast<uint8_t>(pending - 1) : 0;
    return pending != 0;
}

// See hal.h. Timer2 counts 8 us steps to the interrupt that flags the tick (phase
// TICK_DIVIDER - 1); a phase and count read astride that interrupt only misjudge one check.
bool tick_near() {
    static const uint8_t GUARD_COUNTS = static_cast<uint8_t>(TICK_GUARD_US / 8u);
    static_assert(GUARD_COUNTS < 250, "guard shorter than a Timer2 period");
    if (ticks_pending != 0) return true;
    return tick_phase == TICK_DIVIDER - 1 && TCNT2 >= 250 - GUARD_COUNTS;
}

// See hal.h. The check and the sleep are one step (cli; check; sei; sleep: the instruction after
// sei runs before any interrupt), so the tick's interrupt cannot fall between them; it leaves at
// the latest when the interrupt that flags the tick has moved the phase on.
void await_tick() {
    if (!tick_near()) return;
    set_sleep_mode(SLEEP_MODE_IDLE);
    for (;;) {
        cli();
        if (ticks_pending != 0 || tick_phase != TICK_DIVIDER - 1) break;
        sleep_enable();
        sei();
        sleep_cpu();
        sleep_disable();
    }
    sei();
}

// See hal.h.
uint8_t tick_counts(int32_t out_counts[2]) {
    uint8_t overrun;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        if (enc_swap) {  // constant indices: cheaper than an index or a swap afterwards
            out_counts[0] = latched_counts[1];
            out_counts[1] = latched_counts[0];
        } else {
            out_counts[0] = latched_counts[0];
            out_counts[1] = latched_counts[1];
        }
        overrun = enc_overrun;
        enc_overrun = 0;
    }
    return overrun;
}

}  // namespace hal
}  // namespace uk

using namespace uk::hal;

// Control tick timebase: fold in the encoder edges, latch the counts exactly at each control tick.
ISR(TIMER2_COMPA_vect) {
    enc_counts[0] += enc_steps[0];  // no edge interrupt can run inside this one
    enc_counts[1] += enc_steps[1];
    enc_steps[0] = 0;
    enc_steps[1] = 0;
    uint8_t phase = static_cast<uint8_t>(tick_phase + 1u);
    if (phase >= uk::TICK_DIVIDER) {
        phase = 0;
        latched_counts[0] = enc_counts[0];
        latched_counts[1] = enc_counts[1];
        if (ticks_pending != 0xFF) ticks_pending = static_cast<uint8_t>(ticks_pending + 1u);
    }
    tick_phase = phase;
}

#endif  // __AVR__
