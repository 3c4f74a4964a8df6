"""`uktool run --stream`: tables larger than the device holds, streamed while they run, on both
emulated robots (the Python twin and the firmware on simavr).

The table is examples/figure-eight.yaml in 60 s (three laps) compiled with a 0.1-count travel window
(each segment's position within 0.1 count of the plan): about 1,200 bytes for 60 s of motion, more
than the 854 bytes an Uno's table slot takes, compiled once per test process. The log must be the
reference executor's replay tick by tick (the reference rates and counts are the executor's
outputs, exactly), the stored table must be the same afterwards, and an underrun (the host's bytes
lost for seconds: faulty:// blackout) must ramp to a stop as STOP does and latch UNDERRUN. The
refusal tests stream the same minute compiled with a 0.05-count window (about 1,770 bytes, 30 B/s):
a wrong CRC refused while the host lags its telemetry or loses the refusal, and a host that counts
the device's queue twice its size."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from functools import cache
from pathlib import Path

import pytest

from tests.commands import assert_log_is_reference
from tests.examples import EXAMPLES, mission_with
from uktool.device.runlog import read_runlog
from uktool.device.session import Device
from uktool.sim.faulty import faulty_url
from uktool.trajectory.executor import replay
from uktool.trajectory.format import Table, decode_table, encode_table
from uktool.wire import generated as g
from uktool.wire.crc import table_crc32

UNO_TABLE_SLOT = 854  # the largest table an Uno stores (protocol/spec.md section 10)
COUNTS_PER_REV = 1440


# The 60 s figure-eight's table, three laps, in channel mode (a 0.05-count travel window: about
# 1,010 bytes, 17 B/s; planned and compiled once per test process).
@cache
def long_table() -> bytes:
    from uktool.planning.planner import plan
    from uktool.trajectory.compiler import CompileOptions, compile_profile

    m = mission_with("figure-eight", duration=60.0, laps=3)
    options = CompileOptions(
        period_us=10_000, travel_window_counts=0.05, source="figure-eight", channels=True
    )
    result = compile_profile(plan(m), options)
    return result.data


# The same minute as a denser table (the wheels' streams, a 0.05-count travel window): about
# 1,770 bytes, 30 B/s.
@cache
def dense_table() -> bytes:
    from uktool.planning.planner import plan
    from uktool.trajectory.compiler import CompileOptions, compile_profile

    m = mission_with("figure-eight", duration=60.0, laps=3)
    options = CompileOptions(
        period_us=10_000, travel_window_counts=0.05, source="figure-eight", channels=False
    )
    return compile_profile(plan(m), options).data


# The dense table's first `seconds`: each wheel's segments cut at that tick (the segment that
# spans it shortened: a prefix of its motion).
def dense_prefix(seconds: float) -> bytes:
    full = decode_table(dense_table())
    end = round(seconds * 100)

    def cut(segments):
        out, start = [], 0
        for seg in segments:
            if start + seg.ticks >= end:
                return (*out, replace(seg, ticks=end - start))
            out.append(seg)
            start += seg.ticks
        raise AssertionError("the table is shorter than the prefix")

    header = replace(full.header, total_ticks=end)
    return encode_table(Table(header, cut(full.left), cut(full.right)))


# A small table, stored on the device while the long one streams.
def small_table() -> bytes:
    from uktool.trajectory.format import SLOPE, Segment, TableHeader

    wobble = tuple(Segment(SLOPE, 1, (-1) ** i * 12_345) for i in range(20))  # 20 ticks, ~80 B
    return encode_table(
        Table(TableHeader(10_000, COUNTS_PER_REV, 30_000, 170_000, 20, 8, 0), wobble, wobble)
    )


# `uktool ARGS` in a subprocess: (exit status, stdout, stderr).
def uktool(*args: str) -> tuple[int, str, str]:
    proc = subprocess.run(
        [sys.executable, "-m", "uktool", *args],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    return proc.returncode, proc.stdout, proc.stderr


# The device's STATUS (a session of its own).
def status(url: str) -> g.Status:
    with Device.open(url) as dev:
        return dev.status()


def test_the_long_table_is_more_than_an_uno_holds():
    assert len(long_table()) > UNO_TABLE_SLOT
    assert decode_table(long_table()).header.channels  # the firmware streams channels too


def test_the_dense_table_streams_30_bytes_a_second():
    # the refusal and CRC tests are about a stream this dense (a ~20 B/s table hid them): at
    # least 28 B/s over its minute
    assert len(dense_table()) >= 28 * 60


@pytest.mark.timeout(300)
def test_streamed_figure_eights_run_as_the_reference_and_keep_the_stored_table(
    robot_factory, tmp_path
):
    table = long_table()
    ukt = tmp_path / "long.ukt"
    ukt.write_bytes(table)
    stored = tmp_path / "small.ukt"
    stored.write_bytes(small_table())
    log_path = tmp_path / "run.csv"
    with robot_factory() as robot:
        code, _, err = uktool("upload", str(stored), "--port", robot.url, "--json")
        assert code == 0, err
        before = status(robot.url)
        code, out, err = uktool(
            "run", "--stream", str(ukt), "--port", robot.url, "--log", str(log_path), "--json"
        )
        assert code == 0, err
        after = status(robot.url)
    run = json.loads(out)
    assert run["outcome"] == "completed", run
    s = run["stream"]
    assert s["table_bytes"] == len(table) and not s["underrun"]
    assert 0 < s["queue_lowest_bytes"] <= 80  # the device's queue never ran dry
    # the stored table is untouched: the same CRC and length, READY
    assert (after.table_crc32, after.table_len) == (before.table_crc32, before.table_len)
    assert after.table_crc32 == table_crc32(small_table()) and after.state == g.State.READY
    log = read_runlog(log_path)
    assert log.header.table_crc32 == table_crc32(table) and log.header.table_bytes == len(table)
    assert log.header.outcome == "completed"
    cols = log.columns
    total = decode_table(table).header.total_ticks
    ref = replay(decode_table(table))
    assert_log_is_reference(cols, ref, total)  # one TELEMETRY per tick
    assert cols["state"][-1] in (g.State.READY, g.State.STOPPING)


@pytest.mark.timeout(300)
def test_an_underrun_ramps_to_a_stop_and_latches_the_fault(robot_factory, tmp_path):
    ukt = tmp_path / "long.ukt"
    ukt.write_bytes(long_table())
    log_path = tmp_path / "run.csv"
    with robot_factory() as robot:
        # the host's bytes are lost for 8 s once the stream is running (the cable pulled)
        port = faulty_url(robot.url, dir="tx", blackout="700,8000")
        code, out, err = uktool(
            "run", "--stream", str(ukt), "--port", port, "--log", str(log_path), "--json"
        )
        st = status(robot.url)
    assert code == 3, err  # a device fault (docs/cli.md)
    assert "device fault: UNDERRUN" in err
    run = json.loads(out)
    assert run["outcome"] == "fault: UNDERRUN" and run["stream"]["underrun"]
    if robot.target == "avr":  # (opening emu:// again powers the twin up: faults are in RAM)
        assert st.state == g.State.FAULT and st.fault_bits & g.Fault.UNDERRUN
    log = read_runlog(log_path)
    states = log.columns["state"]
    stopping = [i for i, s in enumerate(states) if s == g.State.STOPPING]
    assert stopping, "no STOP ramp in the log"
    ramp = range(stopping[0], stopping[-1] + 2)  # the last row: the tick that ended it, FAULT
    assert len(ramp) <= g.STOP_RAMP_TICKS + 1  # the STOP ramp's bound
    assert states[ramp[-1]] == g.State.FAULT
    for side in ("left", "right"):
        rates = [abs(log.columns[f"{side}_ref_rate_q16"][i]) for i in ramp]
        assert rates == sorted(rates, reverse=True)  # down to zero, never up
        assert rates[-1] == 0
    assert states[-1] == g.State.FAULT


# A table the device must refuse: (what is wrong, its bytes, the refusal).
def bad_tables() -> list[tuple[str, bytes, str]]:
    lap = decode_table(small_table())
    period = encode_table(replace(lap, header=replace(lap.header, period_us=5_000)))
    cpr = encode_table(replace(lap, header=replace(lap.header, counts_per_rev=4096)))
    magic = b"UKTX" + small_table()[4:]
    return [
        ("period", period, "PERIOD_MISMATCH"),
        ("counts_per_rev", cpr, "TABLE_INVALID"),
        ("magic", magic, "TABLE_INVALID"),
    ]


@pytest.mark.timeout(300)
@pytest.mark.parametrize("case", range(3), ids=["period", "counts_per_rev", "magic"])
def test_a_table_the_device_cannot_run_is_refused_before_anything_moves(robot_factory, case):
    _, wrong, refusal = bad_tables()[case]
    with robot_factory() as robot, Device.open(robot.url) as dev:
        from uktool.device.run import _collect, _Recorder
        from uktool.device.stream import begin_stream

        rec = _Recorder(None, None, None, 0.0)
        rec.feeder = begin_stream(dev, wrong)
        outcome, _ = _collect(dev, rec, None, 1, lambda: False)
        st = dev.status()
    assert outcome == f"refused: {refusal}"
    assert rec.rows == 0 and rec.feeder.taken == 0  # no TELEMETRY: nothing moved
    assert st.state in (g.State.IDLE, g.State.READY) and st.fault_bits == 0


def test_run_stream_refuses_a_wrong_period_table_before_streaming(tmp_path):
    lap = decode_table(small_table())
    wrong = tmp_path / "wrong.ukt"
    wrong.write_bytes(encode_table(replace(lap, header=replace(lap.header, period_us=5_000))))
    record = tmp_path / "wire.bin"
    port = faulty_url(f"emu://w?realtime=0&state={tmp_path / 'w.json'}", record=record)
    code, _, err = uktool("run", "--stream", str(wrong), "--port", port)
    assert code != 0
    assert err.strip().splitlines()[-1].endswith("set control.rate to 100 Hz and recompile")
    assert f"{wrong}: table is for a 5000 µs control period" in err
    assert bytes([g.StreamBegin.TYPE]) not in _frame_types(record.read_bytes())


# The message types of the frames in a host's wire bytes.
def _frame_types(wire: bytes) -> bytes:
    from uktool.wire import codec

    return bytes(f.type for f in codec.Deframer().feed(wire))


def test_run_stream_takes_a_mission_and_refuses_laps(tmp_path):
    code, _, err = uktool(
        "run", "--stream", str(EXAMPLES / "circle.yaml"), "--laps", "2", "--port", "emu://x"
    )
    assert code == 2, err
    assert "--laps with --stream" in err


@pytest.mark.timeout(300)
def test_ctrl_c_mid_stream_stops_as_for_a_stored_table(robot_factory, tmp_path, capsys):
    from tests.inprocess import invoke

    ukt = tmp_path / "long.ukt"
    ukt.write_bytes(long_table())
    log_path = tmp_path / "run.csv"
    with robot_factory() as robot:
        # Ctrl-C once the host has written 600 bytes: the stream is running, far from its end
        port = faulty_url(robot.url, sigint_after=600)
        code, _, err = invoke(
            capsys, "run", "--stream", str(ukt), "--port", port, "--log", str(log_path)
        )
        st = status(robot.url)
    assert code == 130, err
    assert "interrupted: STOP sent, the robot ramped to standstill" in err
    log = read_runlog(log_path)
    assert log.header.outcome == "stopped by the user"
    states = log.columns["state"]
    assert g.State.STOPPING in states and states[-1] in (g.State.READY, g.State.IDLE)
    assert log.columns["tick"][-1] < decode_table(long_table()).header.total_ticks
    assert st.state in (g.State.READY, g.State.IDLE) and st.fault_bits == 0


def test_a_wrong_crc_stops_the_run_before_its_last_segment(tmp_path):
    from tests.conftest import start_robot
    from uktool.device.run import RunHeader, run_table

    table = long_table()
    with start_robot("python", tmp_path) as robot, Device.open(robot.url) as dev:
        # STREAM_BEGIN names another table: the last chunk is refused CRC_MISMATCH
        dev.request = _wrong_crc(dev.request)  # type: ignore[method-assign]
        rows: list[dict] = []
        result = run_table(
            dev, RunHeader(10_000, 1440, 0.0, 0.0, 0), None, rows.append, None, None, table
        )
        st = dev.status()
    total = decode_table(table).header.total_ticks
    assert result.outcome == "refused: CRC_MISMATCH"
    assert rows[-1]["state"] in (g.State.READY, g.State.IDLE) and rows[-1]["tick"] < total
    assert g.State.STOPPING in {r["state"] for r in rows}
    assert st.fault_bits == 0


@pytest.mark.timeout(300)
def test_a_wrong_crc_refused_while_the_host_lags_is_no_completed_run(target, tmp_path):
    """The dense table with a wrong CRC in STREAM_BEGIN, and a host that falls behind its
    telemetry for a second once the table's last chunk is on its way (a loaded machine): the
    device's CRC_MISMATCH answer, the STOP ramp and EVENT STOPPED then come in one read. The run
    is refused, never "completed"; the device never entered the table's last segment, sent no
    TABLE_DONE, and stands with the motors off and no fault. The firmware's port is a pty, as a
    USB serial adapter's is (a read takes all that waits, socket:// a byte at a time), and
    TELEMETRY comes every 8 ticks (as on a slow line) so that the ramp's frames fit the pty's
    buffer."""
    import time

    from uktool.device.run import RunHeader, run_table
    from uktool.device.stream import FreeSchedule

    table = dense_table()
    last_start = FreeSchedule(table).start_ticks[-1]  # entered in tick last_start + 1
    rows: list[dict] = []
    events: list[g.Event] = []
    lagged = []

    with _robot_on_a_pty(target, tmp_path) as url, Device.open(url) as dev:
        dev.param_set("telemetry_divider", 8)
        dev.request = _wrong_crc(dev.request)  # type: ignore[method-assign]
        submit = dev.link.submit

        # the last chunk written, the host stalls: the device runs on (simavr), or catches up
        # at the host's next read (the twin, realtime=0)
        def submit_and_lag(msg):
            pending = submit(msg)
            if isinstance(msg, g.StreamData) and msg.offset + len(msg.data) == len(table):
                lagged.append(msg.offset)
                time.sleep(1.0)
            return pending

        dev.link.submit = submit_and_lag  # type: ignore[method-assign]
        header = RunHeader(10_000, COUNTS_PER_REV, 0.0, 0.0, 0)
        result = run_table(dev, header, None, rows.append, events.append, None, table)
        dev.link.submit = submit  # type: ignore[method-assign]
        st = dev.status()
    assert lagged, "the last chunk was never sent"
    assert result.outcome == "refused: CRC_MISMATCH", result
    codes = [e.code for e in events]
    assert g.EventCode.TABLE_DONE not in codes and codes[-1] == g.EventCode.STOPPED
    assert max(r["tick"] for r in rows) <= last_start < decode_table(table).header.total_ticks
    assert g.State.STOPPING in {r["state"] for r in rows}
    assert st.state in (g.State.READY, g.State.IDLE) and st.fault_bits == 0


@pytest.mark.timeout(300)
def test_a_wrong_crc_whose_refusal_is_lost_is_asked_again_before_the_outcome(robot_factory):
    """The refusal of the last chunk (CRC_MISMATCH) lost on the line: EVENT STOPPED comes first
    (the host's retransmission timeout is 2 s, as after a back-off or on a slow line), and the
    host retransmits the chunk, whose answer (the device's duplicate rule: the same NAK) decides
    the outcome."""
    table = dense_prefix(20.0)
    lost: list[int] = []
    with robot_factory() as robot, Device.open(robot.url) as dev:
        from uktool.device.run import RunHeader, run_table

        dev.request = _wrong_crc(dev.request)  # type: ignore[method-assign]
        on_frame = dev.link._on_frame

        def lose_the_refusal(frame) -> None:
            if frame.type == g.Nak.TYPE and not lost:
                lost.append(frame.type)
                return
            on_frame(frame)

        dev.link._on_frame = lose_the_refusal  # type: ignore[method-assign]
        dev.link.rto_s = 2.0  # (spec: rto_max_ms 5 s)
        events: list[g.Event] = []
        header = RunHeader(10_000, COUNTS_PER_REV, 0.0, 0.0, 0)
        result = run_table(dev, header, None, None, events.append, None, table)
        dev.link._on_frame = on_frame  # type: ignore[method-assign]
        retransmits = dev.link.stats.timeouts
        st = dev.status()
    assert lost and retransmits >= 1
    assert result.outcome == "refused: CRC_MISMATCH", result
    assert g.EventCode.TABLE_DONE not in [e.code for e in events]
    assert st.state in (g.State.READY, g.State.IDLE) and st.fault_bits == 0


# An emulated robot's port URL: the twin's, or the firmware on simavr behind a pty.
@contextmanager
def _robot_on_a_pty(target: str, tmp_path: Path) -> Iterator[str]:
    from tests.conftest import avr_unavailable, start_robot
    from uktool.sim.avr import AvrRobot, build, default_firmware

    if target == "python":
        with start_robot("python", tmp_path) as robot:
            yield robot.url
        return
    reason = avr_unavailable()
    if reason:
        pytest.skip(f"avr target: {reason}")
    build()
    elf = default_firmware()
    assert elf is not None
    with AvrRobot(elf, eeprom_path=tmp_path / "eeprom.bin", pty=True) as robot:
        yield robot.url


# Device.request with STREAM_BEGIN's crc32 changed.
def _wrong_crc(request):
    def send(msg, *args, **kwargs):
        if isinstance(msg, g.StreamBegin):
            msg = g.StreamBegin(total_len=msg.total_len, crc32=msg.crc32 ^ 1)
        return request(msg, *args, **kwargs)

    return send


@pytest.mark.timeout(300)
def test_estop_mid_stream_cuts_the_motors_and_keeps_the_stored_table(robot_factory):
    from uktool.device.run import _Recorder
    from uktool.device.stream import begin_stream

    with robot_factory() as robot, Device.open(robot.url) as dev:
        dev.upload(small_table())
        rec = _Recorder(None, None, None, 0.0)
        rec.feeder = begin_stream(dev, long_table())
        for msg in dev.messages(until=lambda: rec.feeder.pump(rec.tick) or (rec.tick or 0) > 200):
            rec.take(msg, 1)
        st = dev.estop()
        assert st.state == g.State.FAULT and st.fault_bits & g.Fault.ESTOP
        assert not st.fault_bits & g.Fault.UNDERRUN
        assert all(dev.status().run_tick == st.run_tick for _ in range(3))  # nothing runs
        st = dev.estop_clear()
    assert st.state == g.State.READY and st.fault_bits == 0
    assert (st.table_crc32, st.table_len) == (table_crc32(small_table()), len(small_table()))


@pytest.mark.timeout(300)
def test_a_host_that_overestimates_the_queue_learns_its_size_from_refusals(
    robot_factory, monkeypatch
):
    """A host that counts the device's queue twice its size streams the dense table (30 B/s):
    the first refusals bound the queue's size (never below the real one), and from then on the
    chunks fit. A refusal for every other chunk (each halving the next) starved the device."""
    import uktool.device.stream as feeding
    from uktool.device.run import RunHeader, run_table

    monkeypatch.setattr(feeding, "QUEUE_BYTES", 2 * g.STREAM_QUEUE_BYTES)  # the host's idea
    with robot_factory() as robot, Device.open(robot.url) as dev:
        header = RunHeader(10_000, COUNTS_PER_REV, 0.0, 0.0, 0)
        result = run_table(dev, header, None, stream=dense_table())
    s = result.stream
    assert result.outcome == "completed" and s is not None and not s.underrun, result
    # while the 80-byte queue fills: 54 taken; 54 refused (the queue holds at most 53 + 54 =
    # 107); 27 refused (at most 26 + 54 = 80: its size); 13, 13 taken, the run starts. From then
    # on the host counts the right room, and the device refuses nothing more.
    assert s.chunks_refused == 2 and s.queue_bound == g.STREAM_QUEUE_BYTES
    assert s.lowest_fill is not None and s.lowest_fill > 0


@pytest.mark.timeout(300)
def test_stop_while_the_queue_fills_ends_the_stream_at_once(robot_factory):
    table = long_table()
    with robot_factory() as robot, Device.open(robot.url) as dev:
        dev.request(g.StreamBegin(total_len=len(table), crc32=table_crc32(table)))
        dev.request(g.StreamData(offset=0, data=table[:30]))  # not full: the run has not begun
        assert dev.status().state == g.State.RUNNING
        dev.request(g.Stop())
        st = dev.status()
        msgs = dev.take_messages(0.2)
    assert st.state in (g.State.READY, g.State.IDLE) and st.fault_bits == 0
    events = [(m.code, m.detail) for m in msgs if isinstance(m, g.Event)]
    assert [e for e in events if e[0] != g.EventCode.BOOT] == [(g.EventCode.STOPPED, 0)]
    assert not any(isinstance(m, g.Telemetry) for m in msgs)  # nothing ever moved


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_a_30_minute_figure_eight_streams_to_the_twin_without_an_underrun(tmp_path):
    from tests.conftest import start_robot
    from uktool.device.run import RunHeader, run_table
    from uktool.planning.planner import plan
    from uktool.trajectory.compiler import CompileOptions, compile_profile
    from uktool.trajectory.executor import replay_arrays

    # 30 minutes, 90 laps, planned as one mission (~9 kB: bench/stream_bench.py prints the
    # figures); repeating one lap's segments is no table: a lap need not end in the state it
    # started from (a first CURVE segment keeps the slope the last lap ended with)
    m = mission_with("figure-eight", duration=1800.0, laps=90)
    table = compile_profile(plan(m), CompileOptions(period_us=10_000)).table
    data = encode_table(table)
    last: dict = {}

    def on_row(row: dict) -> None:
        if row["tick"] == table.header.total_ticks:
            last.update(row)

    with start_robot("python", tmp_path) as robot, Device.open(robot.url) as dev:
        # reads wait up to a tick for the next TELEMETRY: at realtime=0 a read that times out
        # runs the twin for its timeout, and the link's 2 ms made five empty reads a tick, which
        # cost a third of the run (the feeder is pumped as often either way: between the batches
        # of Device.messages)
        dev.link.stream.timeout = 0.01
        result = run_table(dev, RunHeader(10_000, 1440, 0.0, 0.0, 0), None, on_row, stream=data)
    s = result.stream
    assert result.outcome == "completed" and s is not None
    assert not s.underrun and s.chunks_refused == 0 and s.lowest_fill and s.lowest_fill > 16
    ref = replay_arrays(table)  # the reference executor's outputs, every tick
    want = [int(ref[side]["position_q16"][-1]) >> 16 for side in ("left", "right")]
    assert [last["left_ref_counts"], last["right_ref_counts"]] == want
