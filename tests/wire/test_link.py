"""Host link layer against the device-side link rules over a virtual-time serial line."""

from __future__ import annotations

import dataclasses
import random
import threading

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uktool.errors import DeviceError
from uktool.sim.pipe import pipe_pair
from uktool.sim.responder import Responder
from uktool.sim.simline import SimLine, corrupt
from uktool.wire import generated as g
from uktool.wire.codec import upload_requests
from uktool.wire.crc import table_crc32
from uktool.wire.link import Link, LinkTimeout, NakError, base_rto_s, check_compatible

E = g.ErrorCode
CHUNK = g.PROTOCOL["max_payload_bytes"]


class MiniDevice:
    """Just enough of a device to stage uploads and keep parameters; records what it executed."""

    def __init__(self, capacity: int = 2048, ring: int = 256, ack_delay_ms: int = 20):
        self.capacity, self.ring, self.ack_delay_ms = capacity, ring, ack_delay_ms
        self.state = g.State.IDLE
        self.table = b""
        self.staged = bytearray()
        self.begin: g.UploadBegin | None = None
        self.params = {p[0]: p[6] for p in g.PARAMS}
        self.executed: list = []

    def __call__(self, msg):
        self.executed.append(msg)
        name = msg.NAME
        if name == "HELLO":
            return g.Info(
                g.PROTOCOL_VERSION,
                g.SCHEMA_HASH,
                0,
                1,
                0,
                0xC0FFEE,
                g.Board.EMULATOR,
                0,
                10000,
                self.capacity,
                self.ring,
                64,
                self.ack_delay_ms,
                len(g.PARAMS),
                0,
            )
        if name == "UPLOAD_BEGIN":
            if not 0 < msg.total_len <= self.capacity:
                self.state = g.State.READY if self.table else g.State.IDLE
                return g.Nak(E.TOO_LARGE, 0)
            self.begin, self.staged, self.state = msg, bytearray(), g.State.RECEIVING
            return g.Ack()
        if name in ("UPLOAD_DATA", "UPLOAD_COMMIT") and self.state != g.State.RECEIVING:
            return g.Nak(E.ILLEGAL_STATE, 0)
        if name == "UPLOAD_DATA":
            if len(self.staged) + len(msg.data) > self.begin.total_len:
                return g.Nak(E.OVERFLOW, 0)
            self.staged += msg.data
            return g.Ack()
        if name == "UPLOAD_COMMIT":
            if table_crc32(bytes(self.staged)) != self.begin.crc32:
                return g.Nak(E.CRC_MISMATCH, 0)
            self.table, self.state = bytes(self.staged), g.State.READY
            return g.Ack()
        if name in ("PARAM_GET", "PARAM_SET"):
            if msg.param_id not in self.params:
                return g.Nak(E.BAD_PARAM_ID, 0)
            if name == "PARAM_SET":
                self.params[msg.param_id] = msg.value
            return g.ParamValue(msg.param_id, self.params[msg.param_id])
        if name == "STATUS_GET":
            crc = table_crc32(self.table)
            return g.Status(self.state, 0, len(self.table), crc, 0, 0, 0, 0, 0, 0)
        if name == "ESTOP":
            self.state = g.State.FAULT
        return g.Ack()


def make(dev=None, *, bits=10, service=None, to_device=None, to_host=None, ring=256):
    dev = dev or MiniDevice(ring=ring)
    line = SimLine(
        Responder(dev),
        bits_per_byte=bits,
        ring_bytes=ring,
        service_s=service or (lambda m: 0.0),
        to_device=to_device,
        to_host=to_host,
    )
    link = Link(line, clock=line.clock, window_bytes=ring, ack_delay_max_ms=dev.ack_delay_ms)
    info = link.hello(g.Hello(g.PROTOCOL_VERSION, g.SCHEMA_HASH))
    link.configure(window_bytes=info.rx_window_bytes, ack_delay_max_ms=info.ack_delay_max_ms)
    return dev, line, link


def table_bytes(n: int, seed: int = 1) -> bytes:
    return random.Random(seed).randbytes(n)


def data_executions(dev) -> list[bytes]:
    return [m.data for m in dev.executed if m.NAME == "UPLOAD_DATA"]


def test_handshake_opens_a_session():
    dev, _line, link = make()
    assert link.request(g.Ping()) == g.Ack()
    assert link.request(g.ParamGet(1)) == g.ParamValue(1, dev.params[1])


def test_schema_mismatch_is_refused_by_the_device():
    dev = MiniDevice()
    line = SimLine(Responder(dev))
    link = Link(line, clock=line.clock)
    info = link.hello(g.Hello(g.PROTOCOL_VERSION, g.SCHEMA_HASH ^ 1))
    assert info.session_ok == 0 and info.schema_hash == g.SCHEMA_HASH
    assert link.request(g.Ping()) == g.Ack()  # sessionless
    with pytest.raises(NakError, match="SCHEMA_MISMATCH"):
        link.request(g.UploadBegin(10, 0))


def test_no_session_before_hello():
    line = SimLine(Responder(MiniDevice()))
    link = Link(line, clock=line.clock)
    with pytest.raises(NakError, match="NO_SESSION"):
        link.request(g.ParamSet(1, 5))
    assert link.request(g.StatusGet()).state == g.State.IDLE


def _efficiency(line, link, table) -> tuple[float, object]:
    start = line.clock()
    pend = link.pipeline(upload_requests(table))
    elapsed = line.clock() - start
    ceiling_s = len(table) * line.byte_s
    return ceiling_s / elapsed, pend


def test_1kb_upload_runs_near_the_line_rate_on_simavr_pacing():
    # spec.md §5: 1,150 wire bytes carry 1,024 table bytes; best case 89.0 % of the ceiling.
    dev, line, link = make(bits=11)
    table = table_bytes(1024)
    eff, pend = _efficiency(line, link, table)
    assert all(p.error is None and p.done for p in pend)
    assert dev.table == table
    assert 0.85 <= eff <= 1024 / 1150
    assert eff == pytest.approx(1024 / (1150 + 6), abs=0.01)  # + the COMMIT's 6-byte ACK
    assert link.stats.retransmits == 0 and line.stats.ring_overflow_bytes == 0


def test_slow_eeprom_device_paces_the_host_without_overflow_or_retransmits():
    # 3.3 ms per EEPROM byte: the device acks each chunk only once stored.
    dev = MiniDevice(ack_delay_ms=250)

    def service(m):
        return 0.0033 * len(m.data) if m is not None and m.NAME == "UPLOAD_DATA" else 0.0

    dev, line, link = make(dev, service=service)
    table = table_bytes(1024)
    start = line.clock()
    pend = link.pipeline(upload_requests(table))
    elapsed = line.clock() - start
    assert all(p.error is None for p in pend) and dev.table == table
    assert 1024 * 0.0033 <= elapsed <= 1024 * 0.0033 + 0.1
    assert line.stats.ring_overflow_bytes == 0
    assert line.stats.ring_peak_bytes <= 256
    assert link.stats.retransmits == 0


@pytest.mark.parametrize("lost", [0, 1, 5, 18, 19])
def test_a_lost_request_is_recovered_exactly_once(lost):
    # Frame 0 is the HELLO; 1 = UPLOAD_BEGIN, 2.. = data, 19 = COMMIT for an 18-chunk table.
    drop = {lost + 1}
    dev, _line, link = make(to_device=lambda i, w: None if i in drop else w)
    table = table_bytes(1024, seed=lost)
    pend = link.pipeline(upload_requests(table))
    assert all(p.error is None for p in pend)
    assert dev.table == table
    chunks = [table[i : i + CHUNK] for i in range(0, len(table), CHUNK)]
    assert data_executions(dev) == chunks  # in order, none twice, none missing


def test_gap_is_resent_on_seq_gap_nak_without_waiting_for_a_timeout():
    _dev, _line, link = make(to_device=lambda i, w: None if i == 3 else w)
    pend = link.pipeline(upload_requests(table_bytes(1024)))
    assert all(p.error is None for p in pend)
    assert link.stats.go_backs == 1 and link.stats.timeouts == 0


@pytest.mark.parametrize("lost", [1, 2, 10, 19, 20])
def test_lost_replies_are_covered_by_later_ones_or_answered_as_duplicates(lost):
    dev, _line, link = make(to_host=lambda i, w: None if i == lost else w)
    table = table_bytes(1024)
    pend = link.pipeline(upload_requests(table))
    assert all(p.done and p.error is None for p in pend)
    assert dev.table == table and len(data_executions(dev)) == 18


def test_duplicate_param_set_is_not_executed_twice_and_still_returns_the_value():
    # Frame 1 (the PARAM_SET's reply) is lost: the host retransmits, the device repeats.
    dev, _line, link = make(to_host=lambda i, w: None if i == 1 else w)
    assert link.request(g.ParamSet(9, 12345)) == g.ParamValue(9, 12345)
    assert sum(1 for m in dev.executed if m.NAME == "PARAM_SET") == 1
    assert link.stats.timeouts == 1


def test_duplicate_of_a_refused_request_repeats_the_error():
    _dev, _line, link = make(to_host=lambda i, w: None if i == 1 else w)
    with pytest.raises(NakError, match="BAD_PARAM_ID"):
        link.request(g.ParamSet(200, 1))


def test_corrupted_frames_in_both_directions_are_survived():
    flip = {2, 7, 11}
    dev, line, link = make(
        to_device=lambda i, w: corrupt(w) if i in flip else w,
        to_host=lambda i, w: corrupt(w) if i in flip else w,
    )
    table = table_bytes(1000)
    pend = link.pipeline(upload_requests(table))
    assert all(p.error is None for p in pend) and dev.table == table
    assert line.responder.deframer.stats.bad_crc == 3
    assert link.deframer.stats.bad_crc == 3


def test_sequence_numbers_wrap_many_times():
    drop = set(range(5, 1400, 97))
    dev, _line, link = make(to_device=lambda i, w: None if i in drop else w)
    for k in range(700):
        assert link.request(g.ParamSet(9, k)).value == k
    sets = [m.value for m in dev.executed if m.NAME == "PARAM_SET"]
    assert sets == list(range(700))


def test_error_nak_stops_the_pipeline():
    dev, _line, link = make(MiniDevice(capacity=100))
    pend = link.pipeline(upload_requests(table_bytes(500)))
    assert pend[0].error == E.TOO_LARGE
    later = pend[1:]
    assert all(p.cancelled or p.error == E.ILLEGAL_STATE for p in later)
    assert any(p.cancelled for p in later)
    assert dev.staged == b"" and dev.table == b""


def test_a_held_last_request_follows_the_others_on_the_wire_unless_one_failed():
    dev, _line, link = make()
    table = table_bytes(300)
    seen: list[tuple[int, bool]] = []  # (requests submitted, all of them on the wire) per round

    def watch(pendings) -> None:
        seen.append((len(pendings), all(p.attempts for p in pendings)))

    pend = link.pipeline(upload_requests(table), on_progress=watch, hold_last=True)
    assert all(p.done and p.error is None for p in pend) and dev.table == table
    total = len(upload_requests(table))
    # the commit joined only after a round that saw every other request sent
    first = next(i for i, (n, _) in enumerate(seen) if n == total)
    assert first > 0 and seen[first - 1] == (total - 1, True)
    # a refused UPLOAD_BEGIN: the held commit is returned cancelled, never sent
    dev, _line, link = make(MiniDevice(capacity=100))
    pend = link.pipeline(upload_requests(table_bytes(500)), hold_last=True)
    assert pend[0].error == E.TOO_LARGE and pend[-1].cancelled and not pend[-1].attempts
    assert dev.staged == b"" and dev.table == b""


def test_dead_device_gives_a_timeout_after_the_retries():
    dev, line, link = make(to_device=lambda i, w: w if i == 0 else None)
    start = line.clock()
    with pytest.raises(LinkTimeout, match=r"no reply to PING \(seq 1\) after 6 transmissions"):
        link.request(g.Ping())
    rto = base_rto_s(dev.ack_delay_ms)
    # 1 + 2 + 4 + 8 + 16 + 32 base timeouts of exponential back-off.
    assert line.clock() - start == pytest.approx(63 * rto, rel=0.02)


def test_hello_gives_up_with_a_clear_message():
    line = SimLine(Responder(MiniDevice()), to_device=lambda i, w: None)
    link = Link(line, clock=line.clock)
    with pytest.raises(LinkTimeout, match=r"no answer to HELLO after 3\.0 s \(12 attempts\)"):
        link.hello(g.Hello(g.PROTOCOL_VERSION, g.SCHEMA_HASH))


def test_async_messages_are_collected_and_losses_counted():
    _dev, line, link = make()
    resp = line.responder
    for k in range(5):
        wire = resp.async_frame(g.Event(g.EventCode.TABLE_DONE, 0, 0, k, 0))
        if k != 2:
            line.device_send(wire)
    link.poll(0.05)
    got = link.take_async()
    assert [m.tick for _, m in got] == [0, 1, 3, 4]
    assert link.stats.async_lost == 1


@settings(max_examples=40, deadline=None)
@given(
    st.sets(st.integers(1, 60), max_size=3),
    st.sets(st.integers(0, 60), max_size=3),
    st.sets(st.integers(1, 60), max_size=2),
    st.integers(1, 1200),
)
def test_random_losses_never_break_exactly_once_in_order_delivery(drop_tx, drop_rx, flip, n):
    # At most 8 frames are lost in all, so with 12 retries no request can run out of them.
    dev, line, link = make(
        to_device=lambda i, w: None if i in drop_tx else corrupt(w) if i in flip else w,
        to_host=lambda i, w: None if i in drop_rx else w,
    )
    link.retries = 12
    table = table_bytes(n, seed=n)
    pend = link.pipeline(upload_requests(table))
    assert all(p.done and p.error is None for p in pend)
    assert dev.table == table
    assert data_executions(dev) == [table[i : i + CHUNK] for i in range(0, n, CHUNK)]
    assert line.stats.ring_overflow_bytes == 0


def test_over_a_threaded_pipe_with_real_time():
    host, device = pipe_pair(timeout=0.01)
    dev = MiniDevice()
    resp = Responder(dev)
    stop = threading.Event()

    def serve():
        while not stop.is_set():
            data = device.read(max(1, device.in_waiting))
            if data:
                out = resp.feed(data)
                if out:
                    device.write(out)

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    try:
        link = Link(host)
        link.hello(g.Hello(g.PROTOCOL_VERSION, g.SCHEMA_HASH))
        table = table_bytes(700)
        pend = link.pipeline(upload_requests(table), timeout_s=10)
        assert all(p.error is None for p in pend) and dev.table == table
        assert link.request(g.StatusGet()).table_crc32 == table_crc32(table)
    finally:
        stop.set()
        t.join(2)


def test_stop_and_wait_would_miss_the_requirement():
    # Why the window exists: one frame at a time costs a reply turnaround per chunk.
    _dev, line, link = make(bits=11)
    link.configure(window_bytes=256, ack_delay_max_ms=20, window_frames=1)
    eff, pend = _efficiency(line, link, table_bytes(1024))
    assert all(p.error is None for p in pend)
    assert eff < 0.85
    assert eff == pytest.approx(1024 / (1150 + 20 * 6), abs=0.01)  # one 6-byte ACK per request


def test_upload_requests_split_the_table_in_order():
    table = table_bytes(200)
    reqs = upload_requests(table)
    assert reqs[0] == g.UploadBegin(200, table_crc32(table)) and reqs[-1] == g.UploadCommit()
    assert [len(r.data) for r in reqs[1:-1]] == [58, 58, 58, 26]
    assert b"".join(r.data for r in reqs[1:-1]) == table
    assert len(upload_requests(table, max_frame_bytes=32)[1].data) == 26


def test_incompatible_device_is_refused_naming_both_sides():
    info = g.Info(1, 0x1A2B3C4D, 0, 1, 0, 0, 1, 0x1E950F, 10000, 480, 256, 64, 250, 15, 0)
    with pytest.raises(
        DeviceError,
        match=rf"/dev/ttyACM0 speaks protocol 1 schema 0x1A2B3C4D; "
        rf"this uktool speaks protocol 1 schema 0x{g.SCHEMA_HASH:08X}",
    ):
        check_compatible(info, "/dev/ttyACM0")
    check_compatible(dataclasses.replace(info, schema_hash=g.SCHEMA_HASH))  # no error


def test_over_pyserial_socket_url():
    import socket

    import serial

    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]
    dev = MiniDevice()
    resp = Responder(dev)

    def serve():
        conn, _ = server.accept()
        with conn:
            while data := conn.recv(256):
                out = resp.feed(data)
                if out:
                    conn.sendall(out)

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    port_obj = serial.serial_for_url(f"socket://127.0.0.1:{port}", timeout=0.01)
    try:
        link = Link(port_obj, where=f"socket://127.0.0.1:{port}")
        info = link.hello(g.Hello(g.PROTOCOL_VERSION, g.SCHEMA_HASH))
        check_compatible(info)
        table = table_bytes(480)
        pend = link.pipeline(upload_requests(table), timeout_s=10)
        assert all(p.error is None for p in pend) and dev.table == table
    finally:
        port_obj.close()
        t.join(2)
        server.close()


def test_hello_adopts_the_device_window_and_reply_time():
    dev = MiniDevice(ring=192, ack_delay_ms=300)
    line = SimLine(Responder(dev), ring_bytes=192)
    link = Link(line, clock=line.clock, window_bytes=64, ack_delay_max_ms=0)
    link.hello(g.Hello(g.PROTOCOL_VERSION, g.SCHEMA_HASH))
    assert link.window_bytes == 192
    assert link.rto_s == pytest.approx(base_rto_s(300)) and link.rto_s > 0.3


def test_lost_request_and_lost_gap_nak_cost_one_timeout():
    # to_device 1 = UPLOAD_BEGIN (lost); to_host 1 = the SEQ_GAP NAK it causes (lost too).
    dev, line, link = make(
        to_device=lambda i, w: None if i == 1 else w, to_host=lambda i, w: None if i == 1 else w
    )
    table = table_bytes(1024)
    start = line.clock()
    pend = link.pipeline(upload_requests(table))
    elapsed = line.clock() - start
    assert all(p.error is None for p in pend) and dev.table == table
    assert link.stats.timeouts == 1 and link.stats.go_backs == 0
    assert elapsed < link.rto_s + 2 * 1156 * line.byte_s
    assert len(data_executions(dev)) == 18
