"""A run under a flood of STATUS requests, on both targets (docs/reliability.md, attack 10).

The host repeats the RUN's seq with STATUS_GET from the first TELEMETRY on, which the device
answers every time (a read-only duplicate): the line into the device stays saturated for the whole
4 s run, and the replies alone would need five times the line out. TELEMETRY has the first claim
on the transmit ring, so every tick of the run still reports; events carry the tick they happened
in. On simavr the scope pin also times the control tick (serial interrupts held during it) and
its period (the main loop yields to a tick that is near).
"""

from __future__ import annotations

import pytest
from bench.status_flood import (
    PERIOD_CYCLES,
    REQUIREMENT_PERIOD_TOLERANCE,
    REQUIREMENT_TICK_CYCLES,
    measure_avr,
    measure_python,
)

from tests.conftest import avr_unavailable
from uktool.wire import generated as g
from uktool.wire.codec import BY_NAME

TICKS = 400
REQUESTS = 9800
STATUS_WIRE = BY_NAME["STATUS"].max_len + 6  # payload, type, seq, CRC, COBS byte, delimiter
TELEMETRY_WIRE = BY_NAME["TELEMETRY"].max_len + 6
LINE_BYTES_PER_S = {"python": 11_520, "avr": 10_690}  # simavr sends 11 bits per byte


def test_a_status_flood_loses_no_telemetry_and_events_keep_their_ticks(target, tmp_path):
    if target == "python":
        res, ticks = measure_python(tmp_path, TICKS, REQUESTS), None
    else:
        reason = avr_unavailable()
        if reason:
            pytest.skip(f"avr target: {reason}")
        from uktool.sim.avr import default_firmware

        res, ticks = measure_avr(default_firmware(), tmp_path, TICKS, REQUESTS)
    done, stopped = res.event(g.EventCode.TABLE_DONE), res.event(g.EventCode.STOPPED)
    assert done is not None and stopped is not None, res.events
    # stamped with the tick they happened in: the table's last tick, the ramp's last tick
    assert done.tick == done.detail == TICKS
    assert stopped.tick == stopped.detail and stopped.tick > TICKS
    # every tick of the run reported, the last one included
    assert res.missing_ticks() == [] and res.unflagged_gaps() == []
    assert res.flagged() == 0
    last = max(res.telemetry, key=lambda t: t.tick)
    assert last.tick == stopped.tick and last.state == g.State.READY
    # the replies get the rest of the line: 100 TELEMETRY frames a second take 48 B each
    share = (LINE_BYTES_PER_S[target] - 100 * TELEMETRY_WIRE) * (stopped.tick / 100) / STATUS_WIRE
    print(f"figure: {target}: {res.status_replies} STATUS replies ({share:.0f} fit the line)")
    assert 0.7 * share <= res.status_replies <= 1.05 * share
    if ticks is not None:
        tol = REQUIREMENT_PERIOD_TOLERANCE * PERIOD_CYCLES
        print(
            f"figure: avr: under the flood tick span max {ticks.span_max_cycles} cycles, "
            f"period {ticks.period_min_cycles}..{ticks.period_max_cycles} cycles"
        )
        # The flood starts when the host has RUN's ACK; on a loaded machine a few ticks of the
        # run may pass before its first byte reaches the MCU (399 of 400 seen once).
        assert ticks.ticks >= 0.95 * TICKS and ticks.flood_bytes > 30_000
        assert ticks.span_max_cycles <= REQUIREMENT_TICK_CYCLES
        assert PERIOD_CYCLES - tol <= ticks.period_min_cycles
        assert ticks.period_max_cycles <= PERIOD_CYCLES + tol
