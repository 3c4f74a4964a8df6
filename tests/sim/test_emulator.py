"""The Python simulated device against protocol/spec.md, driven through the host link layer."""

from __future__ import annotations

import json

import pytest

from tests.sim.emu_helpers import CHAR_US, open_emu, session, table_crc, trapezoid, upload
from uktool.errors import InputError
from uktool.sim.options import parse_url
from uktool.trajectory.standstill import table_of_size
from uktool.wire import codec
from uktool.wire import generated as g
from uktool.wire.link import NakError

E = g.ErrorCode


@pytest.fixture
def state(tmp_path):
    return tmp_path / "emu.json"


def test_url_options_and_errors():
    opts = parse_url("emu://bot1?mismatch=0.2&block=left&block_at=1.5&board=mega&realtime=0")
    assert opts.name == "bot1" and opts.board == "mega" and not opts.realtime
    assert opts.plant.gain_mismatch == (0.2, -0.2)
    assert opts.plant.block_at_s == (1.5, None)
    with pytest.raises(InputError, match=r"emu://\?mismatch=abc: mismatch: expected a float"):
        parse_url("emu://?mismatch=abc")
    with pytest.raises(InputError, match="colour: unknown option"):
        parse_url("emu://?colour=red")


def test_hello_info_and_sessionless_rules(state):
    port = open_emu(state)
    link, info = session(port)
    assert (info.session_ok, info.board, info.control_period_us) == (1, g.Board.EMULATOR, 10_000)
    # the data region, less room kept for the smallest table (42 B) beside the stored one
    assert info.table_capacity_bytes == 1024 - 136 - 42 and info.rx_window_bytes == 192
    # a HELLO with another schema: the session is refused, then only five requests are served
    bad = link.hello(g.Hello(g.PROTOCOL_VERSION, g.SCHEMA_HASH ^ 1))
    assert bad.session_ok == 0
    assert link.request(g.StatusGet()).state == g.State.IDLE
    with pytest.raises(NakError) as exc:
        link.request(g.ParamGet(1))
    assert exc.value.error == E.SCHEMA_MISMATCH


def test_no_session_before_hello(state):
    port = open_emu(state)
    port.write(codec.encode(g.ParamGet(1), 0) + codec.encode(g.Ping(), 1))
    port.timeout = 0.05
    frames = codec.Deframer().feed(port.read(200))
    replies = [codec.decode_payload(f) for f in frames if f.type in (0x40, 0x41)]
    assert replies == [g.Nak(E.NO_SESSION, 0), g.Ack()]


def test_upload_commit_status_and_persistence(state):
    table = trapezoid()
    link, _ = session(open_emu(state))
    # a new board's EEPROM is blank: the defaults, and no fault to report (firmware store.cpp)
    assert link.request(g.StatusGet()).fault_bits == 0
    assert all(isinstance(r, g.Ack) for r in upload(link, table))
    st = link.request(g.StatusGet())
    assert (st.state, st.table_len, st.table_crc32) == (g.State.READY, len(table), table_crc(table))
    link.request(g.ParamSet(14, 5))
    # a second power-up with the same state file finds the table and the parameter
    link2, info2 = session(open_emu(state))
    st2 = link2.request(g.StatusGet())
    assert (st2.state, st2.table_crc32, st2.fault_bits) == (g.State.READY, table_crc(table), 0)
    assert link2.request(g.ParamGet(14)).value == 5
    assert info2.table_capacity_bytes == 1024 - 136 - len(table)


def test_bad_crc_refused_and_old_table_intact(state):
    old, new = trapezoid(), trapezoid(hold=200)
    link, _ = session(open_emu(state))
    upload(link, old)
    replies = upload(link, new, crc=table_crc(new) ^ 0x1)
    assert replies[-1] == g.Nak(E.CRC_MISMATCH, replies[-1].next_seq)
    st = link.request(g.StatusGet())
    assert (st.state, st.table_crc32) == (g.State.READY, table_crc(old))


@pytest.mark.parametrize(
    ("table", "error"),
    [
        (trapezoid(period_us=5000), E.PERIOD_MISMATCH),
        (trapezoid(cpr=1000), E.TABLE_INVALID),
        (b"NOTATABLE" * 5, E.TABLE_INVALID),
    ],
)
def test_commit_checks(state, table, error):
    link, _ = session(open_emu(state))
    assert upload(link, table)[-1].error == error
    assert link.request(g.StatusGet()).state == g.State.IDLE


def test_size_and_order_refusals(state):
    link, _ = session(open_emu(state))
    for msg, err in (
        (g.UploadBegin(0, 0), E.TOO_LARGE),
        (g.UploadBegin(929, 0), E.TOO_LARGE),
        (g.UploadData(b"x"), E.ILLEGAL_STATE),
        (g.Run(0), E.NO_TABLE),
        (g.ParamGet(99), E.BAD_PARAM_ID),
        (g.ParamSet(8, 2000), E.OUT_OF_RANGE),
    ):
        with pytest.raises(NakError) as exc:
            link.request(msg)
        assert exc.value.error == err, msg
    link.request(g.UploadBegin(41, 0))
    with pytest.raises(NakError) as exc:
        link.request(g.UploadData(bytes(42)))
    assert exc.value.error == E.OVERFLOW
    assert link.request(g.StatusGet()).state == g.State.IDLE  # the error ended the upload
    link.request(g.UploadBegin(41, 0))
    link.request(g.UploadData(bytes(40)))
    with pytest.raises(NakError) as exc:
        link.request(g.UploadCommit())
    assert exc.value.error == E.LENGTH_MISMATCH


def test_sequence_wrap_duplicates_and_gaps(state):
    port = open_emu(state, eeprom_ms=0)
    port.timeout = 0.05
    de = codec.Deframer()

    def exchange(*wires):
        port.write(b"".join(wires))
        return [
            (f.seq, codec.decode_payload(f))
            for f in de.feed(port.read(4000))
            if f.type in (0x40, 0x41, 0x42, 0x44)
        ]

    assert exchange(codec.encode(g.Hello(1, g.SCHEMA_HASH), 253))[0][1].session_ok == 1
    pings = [codec.encode(g.Ping(), s & 0xFF) for s in range(254, 262)]  # 254..255, 0..5
    assert [s for s, _ in exchange(*pings)] == [254, 255, 0, 1, 2, 3, 4, 5]
    # a retransmitted PARAM_SET is answered from memory, not executed twice
    set_wire = codec.encode(g.ParamSet(14, 3), 6)
    assert exchange(set_wire, set_wire) == [(6, g.ParamValue(14, 3))] * 2
    # a frame ahead of next_seq: one SEQ_GAP naming 7, silence for the rest of that gap
    gap = exchange(codec.encode(g.Ping(), 9), codec.encode(g.Ping(), 10))
    assert gap == [(9, g.Nak(E.SEQ_GAP, 7))]


def test_garbage_and_truncated_frames_are_counted_and_survived(state):
    port = open_emu(state)
    link, _ = session(port)
    good = codec.encode(g.Ping(), 200)
    bad_crc = bytearray(good)
    bad_crc[2] ^= 0x40
    port.write(b"\x13\x37" * 40 + b"\x00" + bytes(bad_crc) + good[:4] + b"\x00" + b"\x05\x01\x00")
    st = link.request(g.StatusGet())
    assert (st.rx_bad_crc, st.rx_bad_frame) == (1, 3)  # oversize, truncated, short body
    assert link.request(g.Ping()) == g.Ack()


def test_estop_behind_a_waiting_upload_acts_at_once_and_the_rest_follows_in_order(state):
    port = open_emu(state, eeprom_ms=3.3)
    link, _ = session(port)
    table = trapezoid()
    assert all(r == g.Ack() for r in upload(link, table))
    assert link.request(g.UploadBegin(len(table), table_crc(table))) == g.Ack()
    emu = port.device
    s = emu.responder.next_seq
    emu.host_read()
    # a chunk (58 EEPROM bytes: 191 ms), then garbage, an ESTOP with a bad CRC, a cut frame
    broken = bytearray(codec.encode(g.Estop(), s + 1))
    broken[3] ^= 0x01
    assert 0 not in broken[:-1]
    emu.host_write(
        codec.encode(g.UploadData(table[:58]), s)
        + b"\x13\x37\xff\x00"
        + bytes(broken)
        + b"\x04\x22\x00"
    )
    emu.run_until(emu.now_us + 20_000)
    assert emu.state == g.State.RECEIVING and emu.fault_bits == 0
    emu.host_write(codec.encode(g.Estop(), s + 1) + codec.encode(g.Ping(), s + 2))
    arrival_us = emu.to_device.last_time()
    emu.run_until(arrival_us)
    assert emu.state == g.State.FAULT and emu.fault_bits & g.Fault.ESTOP  # with the last byte
    assert emu.duty == (0.0, 0.0) and emu.ring  # the bytes behind the chunk are still unread
    emu.run_until(emu.now_us + 400_000)
    msgs = [codec.decode(f + b"\x00") for f in emu.host_read().split(b"\x00")[:-1]]
    replies = [(seq, m) for seq, m in msgs if not isinstance(m, g.Event)]
    assert replies == [(s, g.Ack()), ((s + 1) & 0xFF, g.Ack()), ((s + 2) & 0xFF, g.Ack())]
    raised = [m for _, m in msgs if isinstance(m, g.Event) and m.code == g.EventCode.FAULT_RAISED]
    assert len(raised) == 1 and raised[0].detail == g.Fault.ESTOP  # the second sight adds none
    assert emu.stored == table and emu.staging is None


def test_receive_ring_overflow_is_counted(state):
    # slow EEPROM: 8 full chunks sent at once fill the 256-byte ring while the first is stored
    port = open_emu(state, eeprom_ms=3.3)
    link, _ = session(port)
    link.request(g.UploadBegin(846, 0))
    port.write(b"".join(codec.encode(g.UploadData(bytes(58)), s) for s in range(2, 12)))
    port.timeout = 0.3  # simulated: every byte has arrived, the EEPROM is still busy
    port.read(1000)
    link.hello(g.Hello(g.PROTOCOL_VERSION, g.SCHEMA_HASH))
    st = link.request(g.StatusGet())
    assert st.rx_overflow > 0


@pytest.mark.parametrize("eeprom_ms", [0.0, 3.3])
def test_upload_time_follows_line_rate_and_eeprom(state, eeprom_ms):
    big = bytes(700)
    port = open_emu(state, eeprom_ms=eeprom_ms)
    link, _ = session(port)
    t0 = port.sim_time_us
    msgs = [g.UploadBegin(len(big), 0)] + [g.UploadData(big[i : i + 58]) for i in range(0, 700, 58)]
    link.pipeline(msgs, timeout_s=30)
    elapsed = port.sim_time_us - t0
    wire = sum(len(codec.encode(m, 0)) for m in msgs)
    if eeprom_ms == 0:
        assert wire * CHAR_US <= elapsed <= 1.15 * wire * CHAR_US
    else:
        assert elapsed >= 701 * 3300  # every staged byte and the record byte are written
    assert link.request(g.StatusGet()).rx_overflow == 0  # the window kept the ring from filling


def test_state_file_refused_when_foreign_and_corruption_reported(tmp_path):
    foreign = tmp_path / "mission.yaml"
    foreign.write_text("robot: {}\n")
    with pytest.raises(InputError, match="not a uktool emulator state file"):
        open_emu(foreign)
    state = tmp_path / "emu.json"
    link, _ = session(open_emu(state))
    upload(link, trapezoid())
    link.request(g.ParamDefaults())  # a blank EEPROM has no valid parameter block until then
    doc = json.loads(state.read_text())
    doc["table_hex"] = doc["table_hex"][:-2] + "00"
    state.write_text(json.dumps(doc))
    st = session(open_emu(state))[0].request(g.StatusGet())
    assert (st.state, st.table_len, st.fault_bits) == (g.State.IDLE, 0, g.Fault.TABLE_CORRUPT)


@pytest.mark.parametrize("where", [["--tcp", "0"], ["--pty"]])
def test_uktool_emulate_serves_the_device(tmp_path, where):
    import os
    import signal
    import subprocess
    import sys

    import serial

    from uktool.wire.link import Link

    env = {**os.environ, "UKTOOL_EMU_STATE": str(tmp_path / "served.json")}
    cmd = [sys.executable, "-m", "uktool", "emulate", *where, "--mismatch", "0.2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        url = proc.stdout.readline().strip()
        assert url.startswith("socket://127.0.0.1:" if where[0] == "--tcp" else "/dev/")
        port = serial.serial_for_url(url, timeout=0.05)
        link = Link(port)
        info = link.hello(g.Hello(g.PROTOCOL_VERSION, g.SCHEMA_HASH))
        assert info.board == g.Board.EMULATOR and info.session_ok == 1
        assert link.request(g.StatusGet()).state == g.State.IDLE
        port.close()
    finally:
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 0


def test_uktool_emulate_bad_option_is_one_line(tmp_path):
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-m", "uktool", "emulate", "-o", "tau=-1"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "uktool: uktool emulate: tau: must be > 0 s, got -1.0"
    ]


def test_realtime_paces_simulated_time_to_the_wall_clock(state):
    import time

    import serial

    port = serial.serial_for_url(f"emu://rt?state={state}&eeprom_ms=0")
    link, _ = session(port)
    upload(link, trapezoid())
    link.request(g.Run(table_crc(trapezoid())))
    start_wall, start_sim = time.monotonic(), port.sim_time_us
    link.poll(0.4)
    wall, sim = time.monotonic() - start_wall, (port.sim_time_us - start_sim) / 1e6
    ticks = [m.tick for _, m in link.take_async() if isinstance(m, g.Telemetry)]
    assert abs(sim - wall) < 0.05  # the robot moved exactly as long as we watched
    assert abs(len(ticks) - 100 * wall) <= 5  # 100 Hz telemetry at divider 1


def test_upload_survives_a_noisy_line(state):
    table = table_of_size(200)  # some 200 bytes, so the noise surely hits a few
    port = open_emu(state, eeprom_ms=0, noise=0.01, seed=3)  # 1 byte in 100 has a flipped bit
    link, _ = session(port)
    for _ in range(5):  # an upload refused because a chunk was garbled is simply redone
        replies = upload(link, table)
        if all(isinstance(r, g.Ack) for r in replies):
            break
    for _ in range(20):
        assert link.request(g.Ping()) == g.Ack()
    st = link.request(g.StatusGet())
    assert st.table_crc32 == table_crc(table)
    assert st.rx_bad_crc + st.rx_bad_frame > 0 and link.stats.retransmits > 0  # noise was real


def test_mega_board_capacity(state):
    _, info = session(open_emu(state, board="mega"))
    assert info.table_capacity_bytes == 4096 - 136 - 42


def test_every_parameter_fits_a_parameter_slot():
    # firmware/src/core/store.h: head (5 bytes), each value in its type's size, CRC-16
    from uktool.sim import emulator

    size = {"u8": 1, "i8": 1, "u16": 2, "i16": 2, "u32": 4, "i32": 4}
    body = 5 + sum(size[p[2]] for p in g.PARAMS) + 2
    assert body <= emulator.EE_PARAMS_SLOT_BYTES
