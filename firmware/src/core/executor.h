// Table executor (protocol/trajectory.md section 4): replays a validated table one control tick at
// a time with 64-bit integer additions only, bit-exact with uktool.trajectory's reference executor.
// The segments of both wheels come from one interleaved bit stream (table format 3), decoded ahead
// of time by prefetch() in the main loop, never by the control tick (begin_tick()).
//
// Streaming hook: the ByteSource given to start() has the whole table's size S (its offsets may be
// mapped onto a RAM ring) and set_limit(n), which may grow during the run, says that only bytes
// [read_offset(), n) may be read yet (start() allows all S). A segment whose bits are not all
// below the limit is left undecoded with the read position unchanged and retried once the limit
// moves; a wheel that needs it before then makes begin_tick() report TICK_STARVED (no change).
//
// Channel mode (header codes2 bit 4): the two streams are channel A (the wheels' mean) and
// channel B (their half-difference), the left wheel A + B and the right A - B. The wheels' state
// is integrated as in wheel mode (the control tick is the same); only entering a segment differs
// (catch_up()). The next-segment slots and ends_at of wheel_[0] and wheel_[1] are then streams
// A's and B's.
#ifndef UK_EXECUTOR_H
#define UK_EXECUTOR_H

#include <stdint.h>

#include "fixed.h"
#include "table.h"

namespace uk {

// One wheel's executor state: 64-bit two's complement values in 32-bit halves (fixed.h), so
// additions wrap modulo 2^64 without undefined behaviour or slow 64-bit library calls on AVR.
// ends_at and the next_* slot are the segment stream's of the same index (in channel mode,
// wheel_[0]'s are channel A's and wheel_[1]'s channel B's).
struct WheelExecutor {
    U64 p;             // position setpoint, 2^-32 count
    U64 r;             // rate setpoint, 2^-32 count per tick
    U64 d;             // change of r per tick
    U64 j;             // change of d per tick
    uint32_t ends_at;  // Executor::ticks_left_ at which the current segment has run out
    // The next segment, decoded ahead of time by prefetch(), which also enters it.
    U64 next_d;
    U64 next_j;
    uint32_t next_ends_at;  // ends_at once the next segment is entered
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
    // What begin_tick() did: counted a tick, found the table ended, or found a wheel whose
    // segment has run out with the next one not decoded yet (nothing changed: the caller stops).
    enum Tick : uint8_t { TICK_RUN = 0, TICK_ENDED, TICK_STARVED };

    // Start a run of a validated table (table.size: its size S): all state zero, no tick
    // executed, every byte readable.
    void start(const ByteSource& table, const TableHeader& header);
    // Streaming: bytes [0, limit) of the table may be read (see the top of this file).
    void set_limit(uint16_t limit) {
        if (limit != limit_) waiting_ = false;
        limit_ = limit;
    }
    // No table (DRIVING): both positions zero and finished(); only coast() moves them.
    void clear();
    // Advance one tick and write both wheels' setpoints; after the end (or when starved), rate 0
    // and position held.
    void step(Setpoint out[2]);
    // Advance both wheels one tick; false (and nothing moves) once the table has ended or while
    // a wheel is starved.
    bool advance();
    // The bookkeeping half of advance(): enter the decoded next segments of the wheels whose
    // segment has run out and count the tick, leaving both wheels' integration to the caller
    // (integrate(), or the AVR control tick: wheel.h). Never decodes: TICK_ENDED or TICK_STARVED
    // change nothing.
    Tick begin_tick();
    // Both wheels' state, for the control tick that integrates them.
    WheelExecutor* wheels() { return wheel_; }
    // Decode the stream's next segments while the stream (wheel or channel) each belongs to has
    // room for one, and enter its next segment once its current one has run out (call between
    // ticks: keeps bit decoding, EEPROM reads and most segment changes out of the control tick).
    void prefetch();
    // Table offset of the byte holding the next unread stream bit: no read goes before it (a
    // streaming source may drop the bytes before it).
    uint16_t read_offset() const { return pos_; }
    // True once every segment of the stream has been decoded (both streams' reach total_ticks).
    bool stream_done() const { return known_end(0) == 0 && known_end(1) == 0; }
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
    // ticks_left_ at which a wheel's segments read so far run out (total_ticks - E_w).
    uint32_t known_end(uint8_t wheel) const {
        const WheelExecutor& w = wheel_[wheel];
        return w.next_ready ? w.next_ends_at : w.ends_at;
    }
    UK_NOINLINE bool decode_next();
    UK_NOINLINE bool catch_up();
    // Channel mode: the wheels' D and J turned into the channels' (halved = true), or back.
    UK_NOINLINE void mix(bool halved);

    WheelExecutor wheel_[2];
    ByteSource src_;
    uint32_t ticks_left_;  // the table's total_ticks minus the ticks executed
    uint32_t change_at_;   // ticks_left_ at which the next segment change is due (either wheel)
    uint16_t pos_;         // read position: byte offset in the table and bit of that byte
    uint8_t bit_;
    uint16_t limit_;  // bytes [0, limit_) may be read
    uint8_t slope_shift_;
    uint8_t curve_shift_;
    uint8_t codes_;   // k_ticks | k_slope << 4
    uint8_t codes2_;  // k_curve | channels << 4 (header byte 8)
    bool waiting_;    // the next segment's bits ran past the limit: no retry until it moves
};

}  // namespace uk

#endif  // UK_EXECUTOR_H
