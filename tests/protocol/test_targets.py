"""One protocol suite, run against every target: the Python emulator and the firmware on simavr.

Each test talks to the device through the real host stack (pyserial URL, codec, link layer,
Device), or writes raw frames where the point is what the device does with a bad one. Expected
numbers come from protocol/spec.md and protocol/uktool-protocol.yaml."""

from __future__ import annotations

import contextlib
import itertools
import math
import time
import zlib
from dataclasses import replace

import pytest

from uktool.device.ports import open_stream
from uktool.device.session import PARAMS_BY_NAME, Device
from uktool.errors import DeviceError
from uktool.trajectory.format import decode_table, encode_table
from uktool.trajectory.standstill import constant_rate_table as constant_table
from uktool.trajectory.standstill import table_of_size
from uktool.wire import generated as g
from uktool.wire.codec import Deframer, decode_payload, encode, encode_frame
from uktool.wire.link import Link, NakError

E = g.ErrorCode
PERIOD_US = 10_000


# Send raw wire bytes and collect the replies (not async messages) that come back.
def raw_exchange(stream, wire: bytes, want: int = 1, timeout_s: float = 3.0) -> list:
    stream.write(wire)
    deframer, replies = Deframer(), []
    deadline = time.monotonic() + timeout_s
    while len(replies) < want and time.monotonic() < deadline:
        for frame in deframer.feed(stream.read(256)):
            if g.MsgType(frame.type).value < 0x80:
                replies.append((frame.seq, decode_payload(frame)))
    return replies


@contextlib.contextmanager
def raw_session(robot, schema_hash: int = g.SCHEMA_HASH):
    """A port with a HELLO done: (stream, the seq the device expects next, INFO, link)."""
    stream = open_stream(robot.url)
    try:
        link = Link(stream)
        info = link.hello(g.Hello(g.PROTOCOL_VERSION, schema_hash))
        yield stream, link._next_seq, info, link
    finally:
        stream.close()


@pytest.fixture
def robot(robot_factory):
    with robot_factory() as r:
        yield r


@pytest.fixture
def dev(robot):
    with Device.open(robot.url) as d:
        yield d


def test_handshake_reports_the_definition_and_the_limits(dev):
    info = dev.info
    assert (info.protocol_version, info.schema_hash, info.session_ok) == (
        g.PROTOCOL_VERSION,
        g.SCHEMA_HASH,
        1,
    )
    assert info.control_period_us == PERIOD_US
    assert info.max_frame_bytes == g.PROTOCOL["max_frame_bytes"]
    assert info.rx_window_bytes >= 2 * info.max_frame_bytes
    assert 256 <= info.table_capacity_bytes <= 4096
    assert info.param_count == len(g.PARAMS)


def test_every_parameter_reads_its_default_and_writes_within_range(dev):
    dev.request(g.ParamDefaults())
    for _pid, name, _type, _unit, _lo, _hi, default, _fmt in g.PARAMS:
        assert dev.param_get(name) == default, name
    assert dev.param_set("kp", 123456) == 123456
    assert dev.param_get("kp") == 123456
    dev.request(g.ParamDefaults())
    assert dev.param_get("kp") == PARAMS_BY_NAME["kp"][6]


def test_ping_status_and_noops(dev):
    assert isinstance(dev.request(g.Ping()), g.Ack)
    st = dev.status()
    assert st.state in (g.State.IDLE, g.State.READY)
    for noop in (g.Stop(), g.ClearFault(), g.UploadAbort()):  # noop in IDLE/READY: ACK
        assert isinstance(dev.request(noop), g.Ack)
    assert dev.status().state == st.state


# The error a request gets, as a name.
def refusal(dev: Device, msg) -> str:
    reply = dev.link.request(msg, check=False)
    assert isinstance(reply, g.Nak), f"{msg.NAME} was not refused: {reply}"
    return E(reply.error).name


def test_error_codes_of_the_state_machine(dev):
    cap = dev.info.table_capacity_bytes
    assert refusal(dev, g.UploadData(b"x")) == "ILLEGAL_STATE"
    assert refusal(dev, g.UploadCommit()) == "ILLEGAL_STATE"
    if dev.status().state == g.State.IDLE:
        assert refusal(dev, g.Run(0)) == "NO_TABLE"
    assert refusal(dev, g.UploadBegin(cap + 1, 0)) == "TOO_LARGE"
    assert refusal(dev, g.UploadBegin(0, 0)) == "TOO_LARGE"
    assert refusal(dev, g.ParamGet(200)) == "BAD_PARAM_ID"
    assert refusal(dev, g.ParamSet(PARAMS_BY_NAME["kp"][0], -1)) == "OUT_OF_RANGE"
    assert refusal(dev, g.ParamSet(PARAMS_BY_NAME["pwm_limit"][0], 1025)) == "OUT_OF_RANGE"


def test_upload_refusals_leave_the_stored_table(dev):
    good = constant_table(50)
    assert not dev.upload(good, force=True).skipped
    crc = zlib.crc32(good[:-4])
    cases = [
        ([g.UploadBegin(10, 0), g.UploadData(bytes(11))], "OVERFLOW"),
        ([g.UploadBegin(10, 0), g.UploadData(bytes(5)), g.UploadCommit()], "LENGTH_MISMATCH"),
        ([g.UploadBegin(len(good), crc ^ 1), g.UploadData(good), g.UploadCommit()], "CRC_MISMATCH"),
    ]
    bad_magic = b"XXXX" + good[4:-4]
    bad_magic += zlib.crc32(bad_magic).to_bytes(4, "little")
    cases.append(
        (
            [
                g.UploadBegin(len(bad_magic), zlib.crc32(bad_magic[:-4])),
                g.UploadData(bad_magic),
                g.UploadCommit(),
            ],
            "TABLE_INVALID",
        )
    )
    table = decode_table(good)
    slow = encode_table(replace(table, header=replace(table.header, period_us=20_000)))  # 50 Hz
    cases.append(
        (
            [
                g.UploadBegin(len(slow), zlib.crc32(bytes(slow[:-4]))),
                g.UploadData(bytes(slow)),
                g.UploadCommit(),
            ],
            "PERIOD_MISMATCH",
        )
    )
    for msgs, expected in cases:
        pend = dev.link.pipeline(msgs)
        errors = [E(p.error).name for p in pend if p.error is not None]
        assert errors[:1] == [expected], (expected, errors)
        st = dev.status()
        assert (st.state, st.table_crc32, st.table_len) == (g.State.READY, crc, len(good))
    assert refusal(dev, g.Run(crc ^ 0xFFFF)) == "TABLE_MISMATCH"


def test_uploads_small_maximal_and_too_large(dev):
    for size in (42, 43, 300):
        table = table_of_size(size)
        assert dev.upload(table, force=True).size_bytes == size
        st = dev.status()
        assert (st.table_len, st.table_crc32) == (size, zlib.crc32(table[:-4]))
    dev.upload(table_of_size(42), force=True)
    biggest = dev.hello().table_capacity_bytes  # beside the smallest table: the device's most
    dev.upload(table_of_size(biggest), force=True)
    assert dev.status().table_len == biggest
    cap = dev.hello().table_capacity_bytes
    sent = dev.link.stats.frames_sent
    with pytest.raises(DeviceError, match="capacity"):
        dev.upload(table_of_size(biggest + 1), make_room=True)  # fits no way at all
    assert dev.link.stats.frames_sent - sent == 2  # STATUS_GETs only (HELLO is outside)
    assert dev.status().table_len == biggest
    assert refusal(dev, g.UploadBegin(cap + 1, 0)) == "TOO_LARGE"


def test_identical_upload_is_skipped(dev):
    table = constant_table(30)
    assert not dev.upload(table, force=True).skipped
    sent = dev.link.stats.frames_sent
    assert dev.upload(table).skipped
    assert dev.link.stats.frames_sent - sent == 1  # only the STATUS_GET that compared CRCs


def test_sequence_wrap(dev):
    for _ in range(300):
        assert isinstance(dev.request(g.Ping()), g.Ack)
    assert dev.status().seq_gaps == 0
    assert dev.link.stats.retransmits == 0


def test_duplicate_upload_chunk_is_not_applied_twice(robot):
    with raw_session(robot) as (stream, seq, _info, _link):
        table = constant_table(40)
        half = len(table) // 2
        frames = [
            encode(g.UploadBegin(len(table), zlib.crc32(table[:-4])), seq),
            encode(g.UploadData(table[:half]), seq + 1),
            encode(g.UploadData(table[:half]), seq + 1),  # retransmission of a chunk
            encode(g.UploadData(table[half:]), seq + 2),
            encode(g.UploadCommit(), seq + 3),
        ]
        replies = raw_exchange(stream, b"".join(frames), want=5)
        assert [type(r).__name__ for _s, r in replies] == ["Ack"] * 5, replies
        assert [s for s, _r in replies] == [seq, seq + 1, seq + 1, seq + 2, seq + 3]
        st = raw_exchange(stream, encode(g.StatusGet(), seq + 4))[0][1]
        assert (st.table_len, st.table_crc32) == (len(table), zlib.crc32(table[:-4]))


def test_sequence_gap_is_naked_once_with_the_expected_seq(robot):
    with raw_session(robot) as (stream, seq, _info, _link):
        replies = raw_exchange(
            stream,
            encode(g.Ping(), seq + 5) + encode(g.Ping(), seq + 6) + encode(g.Ping(), seq),
            want=2,
        )
        (_s1, nak), (s2, ack) = replies
        assert isinstance(nak, g.Nak) and nak.error == E.SEQ_GAP and nak.next_seq == seq & 0xFF
        assert isinstance(ack, g.Ack) and s2 == seq & 0xFF


def test_garbage_and_truncated_frames_between_valid_ones(robot):
    with raw_session(robot) as (stream, seq, _info, _link):
        before = raw_exchange(stream, encode(g.StatusGet(), seq))[0][1]
        ping = encode(g.Ping(), seq + 1)
        bad_crc = bytearray(encode(g.Ping(), seq + 1))
        bad_crc[2] ^= 0x40
        junk = (
            bytes(range(1, 200))
            + b"\x00"  # oversize garbage
            + ping[:3]
            + b"\x00"  # truncated frame
            + bytes(bad_crc)  # wrong CRC
            + b"\x00\x00"
        )  # stray delimiters
        replies = raw_exchange(stream, junk + ping, want=1)
        assert [type(r).__name__ for _s, r in replies] == ["Ack"]
        after = raw_exchange(stream, encode(g.StatusGet(), seq + 2))[0][1]
        assert after.rx_bad_crc >= before.rx_bad_crc + 1
        assert after.rx_bad_frame >= before.rx_bad_frame + 2


def test_bad_length_and_unknown_message(robot):
    with raw_session(robot) as (stream, seq, _info, _link):
        r1 = raw_exchange(stream, encode_frame(g.MsgType.PING, seq, b"\x01\x02\x03"))[0][1]
        r2 = raw_exchange(stream, encode_frame(0x3F, seq + 1, b""))[0][1]
        assert (r1.error, r2.error) == (E.BAD_LENGTH, E.UNKNOWN_MESSAGE)


def test_schema_mismatch_is_refused_by_both_sides(robot):
    with raw_session(robot, g.SCHEMA_HASH ^ 1) as (_stream, _seq, info, link):
        assert info.session_ok == 0
        reply = link.request(g.UploadBegin(100, 0), check=False)
        assert isinstance(reply, g.Nak) and reply.error == E.SCHEMA_MISMATCH
        assert isinstance(link.request(g.StatusGet()), g.Status)  # still served


# Run `table` and collect telemetry and events until the device reports STOPPED or a fault.
def run_and_collect(
    dev: Device,
    table: bytes,
    *,
    stop_after_ticks: int | None = None,
    keepalive_s: float | None = None,
    timeout_s: float = 120.0,
):
    dev.upload(table)
    dev.run()
    telemetry, events = [], []
    deadline = time.monotonic() + timeout_s
    stop_sent = False
    for msg in dev.messages(keepalive_s=keepalive_s):
        assert time.monotonic() < deadline, "run did not end"
        if isinstance(msg, g.Telemetry):
            telemetry.append(msg)
            if stop_after_ticks and not stop_sent and msg.tick >= stop_after_ticks:
                dev.link.submit(g.Stop())
                stop_sent = True
        else:
            events.append(msg)
            if msg.code in (g.EventCode.STOPPED, g.EventCode.FAULT_RAISED):
                break
    return telemetry, events


def test_end_of_table_turns_the_motors_off(dev):
    dev.request(g.ParamDefaults())
    telemetry, events = run_and_collect(dev, constant_table(100))
    codes = [g.EventCode(e.code).name for e in events]
    assert codes[-2:] == ["TABLE_DONE", "STOPPED"]
    ticks = [t.tick for t in telemetry]
    assert ticks == list(range(ticks[0], ticks[0] + len(ticks)))  # 100 Hz, none lost
    assert max(ticks) >= 100
    last = telemetry[-1]
    assert (last.left_pwm, last.right_pwm) == (0, 0)
    assert dev.status().state == g.State.READY


def test_stop_ramps_at_stop_ramp_and_ends_with_the_motors_off(dev):
    dev.request(g.ParamDefaults())
    ramp_q16 = PARAMS_BY_NAME["stop_ramp"][6]
    rate = 6.0
    telemetry, events = run_and_collect(dev, constant_table(2000, rate), stop_after_ticks=50)
    assert g.EventCode(events[-1].code) == g.EventCode.STOPPED
    stopping = [t for t in telemetry if t.state == g.State.STOPPING]
    assert stopping, "no STOPPING telemetry"
    refs = [t.left_ref_rate_q16 for t in stopping]
    steps = [a - b for a, b in itertools.pairwise(refs) if b > 0]
    assert steps and all(s == ramp_q16 for s in steps), steps[:5]
    ramp_ticks = math.ceil(rate * 65536 / ramp_q16)
    assert len(stopping) <= ramp_ticks + 2
    assert events[-1].tick <= stopping[0].tick + ramp_ticks + 1
    assert dev.status().state == g.State.READY


def test_stop_with_the_steepest_ramp_cuts_pwm_on_the_next_tick(dev):
    dev.param_set("stop_ramp", PARAMS_BY_NAME["stop_ramp"][5])
    telemetry, events = run_and_collect(dev, constant_table(2000), stop_after_ticks=50)
    running = [t for t in telemetry if t.state == g.State.RUNNING]
    after = [t for t in telemetry if t.tick > running[-1].tick]
    assert running[-1].left_pwm != 0
    assert after and after[0].tick == running[-1].tick + 1
    assert (after[0].left_ref_rate_q16, after[0].right_ref_rate_q16) == (0, 0)
    assert events[-1].tick <= running[-1].tick + 2  # motors off one tick after STOP arrived
    dev.request(g.ParamDefaults())


def test_estop_during_a_run_latches_fault(dev):
    dev.request(g.ParamDefaults())
    dev.upload(constant_table(2000))
    dev.run()
    seen = 0
    for msg in dev.messages():
        if isinstance(msg, g.Telemetry):
            seen += 1
            if seen == 30:
                break
    st = dev.estop()
    assert st.state == g.State.FAULT and st.fault_bits & g.Fault.ESTOP
    dev.link.poll(0.2)
    late = [
        m
        for _s, m in dev.link.take_async()
        if isinstance(m, g.Telemetry) and (m.left_pwm or m.right_pwm) and m.state != g.State.RUNNING
    ]
    assert not late
    with pytest.raises(NakError, match="FAULT_ACTIVE"):
        dev.run()
    assert dev.estop_clear().state == g.State.READY


def test_telemetry_divider_sets_the_rate(dev):
    dev.param_set("telemetry_divider", 5)
    telemetry, _events = run_and_collect(dev, constant_table(200))
    ticks = [t.tick for t in telemetry if t.state == g.State.RUNNING]
    steps = {b - a for a, b in itertools.pairwise(ticks)}
    assert steps == {5}, steps  # 100 Hz / 5 = 20 frames per second of robot time
    dev.request(g.ParamDefaults())


def test_link_timeout_faults_a_silent_host(dev):
    dev.request(g.ParamDefaults())
    dev.param_set("link_timeout_ms", 200)
    _telemetry, events = run_and_collect(dev, constant_table(3000))
    fault = events[-1]
    assert g.EventCode(fault.code) == g.EventCode.FAULT_RAISED
    assert fault.fault_bits & g.Fault.LINK_TIMEOUT
    assert 20 <= fault.tick <= 22, fault.tick  # 200 ms at 100 Hz after RUN, the last frame
    assert dev.status().state == g.State.FAULT
    dev.clear_fault()
    dev.request(g.ParamDefaults())


def test_link_timeout_is_held_off_by_keepalive(robot_factory):
    # The host's keepalive runs on the wall clock, so the robot must not run slower than it.
    with robot_factory(realtime=1) as robot, Device.open(robot.url) as dev:
        _keepalive_run(dev)


def _keepalive_run(dev: Device) -> None:
    dev.request(g.ParamDefaults())
    dev.param_set("link_timeout_ms", 300)
    _telemetry, events = run_and_collect(dev, constant_table(150), keepalive_s=0.05)
    assert g.EventCode(events[-1].code) == g.EventCode.STOPPED
    dev.request(g.ParamDefaults())


def test_a_big_stored_table_can_always_be_replaced(dev):
    dev.upload(table_of_size(42), force=True)
    biggest = dev.hello().table_capacity_bytes
    dev.upload(table_of_size(biggest), force=True)
    free = dev.hello().table_capacity_bytes
    assert free >= 42  # room for the smallest table is always kept
    new = table_of_size(biggest - 1)
    with pytest.raises(DeviceError, match="--replace"):
        dev.upload(new)
    assert dev.status().table_len == biggest  # refused before anything was sent
    dev.upload(new, make_room=True)
    st = dev.status()
    assert (st.table_len, st.table_crc32) == (len(new), zlib.crc32(new[:-4]))


def test_a_table_over_the_capacity_names_what_shrinks_it(dev):
    dev.upload(table_of_size(42), force=True)
    cap = dev.hello().table_capacity_bytes
    with pytest.raises(DeviceError) as err:
        dev.upload(table_of_size(cap + 100))
    msg = str(err.value)
    assert f"`uktool compile --capacity {cap}`" in msg and "travel window" in msg
    assert "--tolerance-mm-s" not in msg  # a looser tolerance does nothing on fine encoders
    assert dev.status().table_len == 42  # refused before anything was sent
