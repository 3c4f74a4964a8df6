// Table executor (protocol/trajectory.md section 4): replays a validated table one control tick at
// a time with 64-bit integer additions only, bit-exact with uktool.trajectory's reference executor.
#ifndef UK_EXECUTOR_H
#define UK_EXECUTOR_H

#include <stdint.h>

#include "fixed.h"
#include "table.h"

namespace uk {

// One wheel's executor state: 64-bit two's complement values in 32-bit halves (fixed.h), so
// additions wrap modulo 2^64 without undefined behaviour or slow 64-bit library calls on AVR.
struct WheelExecutor {
    U64 p;             // position setpoint, 2^-32 count
    U64 r;             // rate setpoint, 2^-32 count per tick
    U64 d;             // change of r per tick
    U64 j;             // change of d per tick
    uint32_t ends_at;  // Executor::ticks_left_ at which the current segment has run out
    uint16_t pos;      // read position in the table
    uint16_t end;      // end of this wheel's stream
    // The next segment, decoded ahead of time by prefetch(), which also enters it.
    U64 next_d;
    U64 next_j;
    uint32_t next_n;
    uint8_t next_kind;
    bool next_ready;
};

// The executor's output for one wheel and one tick.
struct Setpoint {
    int32_t rate_q16;       // Q16.16 counts per tick: the velocity reference of this tick
    uint32_t position_q16;  // low 32 bits of the Q16 position setpoint at the end of this tick
};

// One tick of a wheel's integration, rules 3 to 5: D += J, R += D, P += R (each mod 2^64).
inline void integrate(WheelExecutor& w) {
    add64(w.d, w.j);
    add64(w.r, w.d);
    add64(w.p, w.r);
}

// A wheel's setpoint after integrate(): rate and position as Setpoint defines them.
inline Setpoint setpoint(const WheelExecutor& w) {
    Setpoint s;
    s.rate_q16 = static_cast<int32_t>(mid32(w.r));
    s.position_q16 = mid32(w.p);
    return s;
}

class Executor {
public:
    // Start a run of a validated table: all state zero, no tick executed.
    void start(const ByteSource& table, const TableHeader& header);
    // No table (DRIVING): both positions zero and finished(); only coast() moves them.
    void clear();
    // Advance one tick and write both wheels' setpoints; after the end, rate 0 and position held.
    void step(Setpoint out[2]);
    // Advance both wheels one tick; false (and nothing moves) once the table has ended.
    bool advance();
    // The bookkeeping half of advance(): enter new segments and count the tick, leaving both
    // wheels' integration to the caller (integrate(), or the AVR control tick: wheel.h); false
    // (and nothing changes) once the table has ended.
    bool begin_tick();
    // Both wheels' state, for the control tick that integrates them.
    WheelExecutor* wheels() { return wheel_; }
    // Decode each wheel's next segment if not done yet, and enter it once the current one has
    // run out (call between ticks: keeps varint decoding, EEPROM reads and segment changes out
    // of the control tick).
    void prefetch();
    // STOP ramp after the table: move a wheel's position by a Q16.16 rate; returns the position
    // as ControllerInput::ref_pos_q8 takes it (low32_q8).
    // Inline in the tick, whose STOP ramp and DRIVE references both call it.
    UK_ALWAYS_INLINE uint32_t coast(uint8_t wheel, int32_t rate_q16) {
        U64& p = wheel_[wheel & 1u].p;
        add64(p, from_q16(rate_q16));
        return low32_q8(p);
    }
    // True once total_ticks ticks have been executed.
    bool finished() const { return ticks_left_ == 0; }
    // Full 64-bit position setpoint >> 16 of a wheel (for tests and telemetry).
    int64_t position_q16_full(uint8_t wheel) const;
    // Raw position accumulator P of a wheel (2^-32 count, two's complement bits).
    U64 raw_position(uint8_t wheel) const { return wheel_[wheel & 1u].p; }

private:
    UK_NOINLINE void decode_next(WheelExecutor& w);
    UK_NOINLINE void enter_segment(WheelExecutor& w);
    UK_NOINLINE void catch_up();

    WheelExecutor wheel_[2];
    ByteSource src_;
    uint32_t ticks_left_;  // the table's total_ticks minus the ticks executed
    uint32_t change_at_;   // ticks_left_ at which the next segment change is due (either wheel)
    uint8_t slope_shift_;
    uint8_t curve_shift_;
};

}  // namespace uk

#endif  // UK_EXECUTOR_H
