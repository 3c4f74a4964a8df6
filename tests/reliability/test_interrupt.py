"""Ctrl-C is safe everywhere (issue 18, item 1), on the Python emulator and the firmware on simavr.

- `uktool upload` interrupted at 30 chosen byte counts of the upload (faulty:// raises SIGINT in
  this process right after the write that reaches the count): before UPLOAD_COMMIT is sent the
  upload is aborted and the old table stays, after it the new one is stored; the message says
  which, the exit status is 130 and the device is never left RECEIVING.
- `uktool run` interrupted mid-lap: STOP, the ramp to standstill logged to its last tick, the
  frame count printed is the log's, the outcome says stopped by the user, exit status 130.
- The device drops an upload left quiet after UPLOAD_IDLE_TIMEOUT_MS (EVENT UPLOAD_TIMEOUT), old
  table intact; a command that meets it RECEIVING meanwhile says so and `upload --abort` ends it.

One served robot per target is shared by the tests of this module (uploads are cheap; runs and
waits are not).
"""

from __future__ import annotations

import contextlib
import itertools
import os
import re
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.conftest import Robot, avr_unavailable
from tests.inprocess import served_twin
from tests.sim.emu_helpers import table_crc, trapezoid
from uktool import progress
from uktool.device.runlog import read_runlog
from uktool.device.session import Device
from uktool.sim.faulty import faulty_url
from uktool.trajectory.format import SLOPE, Segment, Table, TableHeader, encode_table
from uktool.wire import codec
from uktool.wire import generated as g

POINTS = 30  # Ctrl-C points of the upload test


# A valid table of `steps` speed steps up and down (two slope segments each), for 1440 counts/rev
# at 100 Hz: `steps` = 3 gives 110 bytes (two UPLOAD_DATA frames), 16 about 430 (eight).
def stepped_table(steps: int, seed: int = 0) -> bytes:
    segs: list[Segment] = []
    for i in range(steps):
        a = (300 + 40 * i + seed) << 16
        segs += [Segment(SLOPE, 20, a), Segment(SLOPE, 20, -a)]
    segs.append(Segment(SLOPE, 1, 0))
    ticks = sum(s.ticks for s in segs)
    header = TableHeader(10_000, 1440, 33_000, 200_000, ticks, 0, 0)
    return encode_table(Table(header, tuple(segs), tuple(segs)))


@contextlib.contextmanager
def served(target: str, tmp: Path) -> Iterator[str]:
    """The pty path of one robot that outlives every connection to it (a pty, not TCP: pyserial
    sleeps 0.3 s in every socket:// close)."""
    if target == "python":
        from uktool.sim.emulator import SimDevice
        from uktool.sim.options import EmuOptions
        from uktool.sim.server import PtyEndpoint

        endpoint = PtyEndpoint()
        device = SimDevice(EmuOptions(eeprom_ms=0.0, state=str(tmp / "emu.json")), None)
        try:
            with served_twin(device, endpoint) as url:
                yield url
        finally:
            endpoint.close()
        return
    reason = avr_unavailable()
    if reason:
        pytest.skip(f"avr target: {reason}")
    from uktool.sim.avr import AvrRobot, build, default_firmware

    build()
    with AvrRobot(default_firmware(), eeprom_path=tmp / "eeprom.bin", pty=True) as robot:
        yield robot.url


@pytest.fixture(scope="module", params=["python", pytest.param("avr", marks=pytest.mark.avr)])
def served_robot(request, tmp_path_factory) -> Iterator[Robot]:
    with served(request.param, tmp_path_factory.mktemp(request.param)) as url:
        yield Robot(request.param, url)


# Run `uktool args` in-process; returns (exit status, stdout, stderr without progress lines).
def run_cli(args: list[str], capsys) -> tuple[int, str, str]:
    from uktool.cli import main

    capsys.readouterr()
    try:
        main(args)
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    out = capsys.readouterr()
    err = "\n".join(
        ln
        for ln in out.err.replace("\r", "\n").splitlines()
        if ln.strip() and not ln.startswith(progress.PREFIX) and not ln.startswith("[")
    )
    return code, out.out, err


# The port to give uktool: the pty behind a fault-free faulty:// (a URL: no wait for a DTR reset).
def port_of(pty: str, **faults: object) -> str:
    return faulty_url(pty, **faults)


# A session on the robot's pty (no DTR reset to wait for).
def session(pty: str) -> Device:
    return Device.open(pty, boot_wait_s=0)


# The robot's STATUS (a connection of its own).
def status(pty: str) -> g.Status:
    with session(pty) as dev:
        return dev.status()


# Make the robot hold `table` (nothing is sent when it already does); returns its STATUS before.
def hold(pty: str, table: bytes) -> g.Status:
    with session(pty) as dev:
        st = dev.status()
        dev.upload(table)
    return st


# (type, offset just past the frame) of every frame in the bytes a host wrote, in order.
def frame_ends(wire: bytes) -> list[tuple[int, int]]:
    out, deframer = [], codec.Deframer()
    for i, byte in enumerate(wire):
        for frame in deframer.feed(bytes((byte,))):
            out.append((frame.type, i + 1))
    return out


# Byte counts to interrupt at: 28 spread evenly over the upload's frames from the first byte of
# UPLOAD_BEGIN to the last byte of the last UPLOAD_DATA (just before the commit is sent), then the
# last byte of UPLOAD_COMMIT (just after) and the first of the STATUS_GET that verifies it.
def interrupt_points(wire: bytes) -> tuple[list[int], int, int]:
    ends = frame_ends(wire)
    begin = next(i for i, (t, _) in enumerate(ends) if t == g.UploadBegin.TYPE)
    commit = next(i for i, (t, _) in enumerate(ends) if t == g.UploadCommit.TYPE)
    first = ends[begin - 1][1] + 1
    last_data, commit_end = ends[commit - 1][1], ends[commit][1]
    before = [first + (last_data - first) * k // (POINTS - 3) for k in range(POINTS - 2)]
    return [*before, commit_end, commit_end + 1], last_data, commit_end


def test_ctrl_c_at_30_points_of_an_upload_leaves_the_old_or_the_new_table(
    served_robot, tmp_path, capsys
):
    robot_url = served_robot.url
    old, new = stepped_table(3), stepped_table(16, seed=7)
    old_crc, new_crc = table_crc(old), table_crc(new)
    path = tmp_path / "new.ukt"
    path.write_bytes(new)
    hold(robot_url, old)
    record = tmp_path / "wire.bin"  # a clean upload, to find where its frames are
    code, _, err = run_cli(
        ["upload", str(path), "--port", faulty_url(robot_url, record=record)], capsys
    )
    assert code == 0, err
    points, before_commit, after_commit = interrupt_points(record.read_bytes())
    assert len(set(points)) == POINTS
    seen = {"aborted": 0, "committed": 0}
    for n in points:
        hold(robot_url, old)
        port = faulty_url(robot_url, sigint_after=n)
        code, _, err = run_cli(["upload", str(path), "--port", port, "--force"], capsys)
        st = status(robot_url)
        assert code == 130, (n, err)
        assert st.state == g.State.READY, (n, g.State(st.state).name, err)
        if "interrupted: upload aborted" in err:
            assert f"still holds table 0x{old_crc:08x} ({len(old)} bytes)" in err, (n, err)
            assert st.table_crc32 == old_crc, n
            seen["aborted"] += 1
        else:
            assert "interrupted after the commit was sent" in err, (n, err)
            assert f"now holds the new table 0x{new_crc:08x} ({len(new)} bytes)" in err, (n, err)
            assert st.table_crc32 == new_crc, n
            seen["committed"] += 1
        # the two sides of the commit: the byte before it is sent, and its last byte
        if n <= before_commit:
            assert st.table_crc32 == old_crc, (n, err)
        if n >= after_commit:
            assert st.table_crc32 == new_crc, (n, err)
        assert len(err.splitlines()) == 1, err
    assert seen == {"aborted": POINTS - 2, "committed": 2}


def test_a_second_ctrl_c_while_aborting_is_ignored_and_said_so(served_robot, tmp_path, capsys):
    robot_url = served_robot.url
    old, new = stepped_table(3), stepped_table(16, seed=9)
    path = tmp_path / "new.ukt"
    path.write_bytes(new)
    hold(robot_url, old)
    record = tmp_path / "wire.bin"
    assert (
        run_cli(["upload", str(path), "--port", port_of(robot_url, record=record)], capsys)[0] == 0
    )
    _, last_data, _ = interrupt_points(record.read_bytes())
    hold(robot_url, old)
    # the first Ctrl-C right after the last UPLOAD_DATA, the second once the UPLOAD_ABORT that
    # follows is on its way (the next byte written)
    port = port_of(robot_url, sigint_after=f"{last_data},{last_data + 1}")
    code, _, err = run_cli(["upload", str(path), "--port", port, "--force"], capsys)
    assert code == 130
    assert err.splitlines() == [
        f"uktool: Ctrl-C again ignored: aborting the upload, waiting at most 20 s for {port} to "
        "confirm (so it is not left RECEIVING)",
        f"uktool: interrupted: upload aborted, {port} still holds table 0x{table_crc(old):08x} "
        f"({len(old)} bytes)",
    ]
    st = status(robot_url)
    assert (st.state, st.table_crc32) == (g.State.READY, table_crc(old))


# SIGINT to this process once the log at `log` holds `rows` telemetry rows.
def interrupt_when_logged(log: Path, rows: int) -> threading.Thread:
    def watch() -> None:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if log.exists() and sum(ln[:1].isdigit() for ln in log.open()) >= rows:
                os.kill(os.getpid(), signal.SIGINT)
                return
            time.sleep(0.005)

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    return thread


def test_ctrl_c_during_a_run_logs_the_stop_ramp_to_standstill(served_robot, tmp_path, capsys):
    robot_url = served_robot.url
    # 2 counts/tick for 2,000 ticks: a STOP ramp of 4 ticks at the default stop_ramp (0.5/tick)
    table = trapezoid(slope_q16=13107, ramp=10, hold=2000)
    hold(robot_url, table)
    log = tmp_path / "run.csv"
    watcher = interrupt_when_logged(log, 150)
    code, out, err = run_cli(["run", "--port", port_of(robot_url), "--log", str(log)], capsys)
    watcher.join(5)
    assert code == 130, err
    assert err.splitlines()[-1] == (
        "uktool: interrupted: STOP sent, the robot ramped to standstill and its motors are off"
    )
    run = read_runlog(log)
    m = re.search(r"run stopped by the user: 1 lap, (\d+) telemetry frames", out)
    assert m and int(m.group(1)) == len(run) >= 150, out
    assert run.header.outcome == "stopped by the user"
    cols = run.columns
    ticks = cols["tick"]
    assert ticks == list(range(1, len(run) + 1))  # every tick to the end, none lost
    states = cols["state"]
    stopping = [i for i, s in enumerate(states) if s == g.State.STOPPING]
    assert stopping == list(range(len(run) - 4, len(run) - 1)), states[-10:]
    for side in ("left", "right"):  # down by stop_ramp (0.5 counts/tick) a tick, to 0
        ramp = cols[f"{side}_ref_rate_q16"][stopping[0] - 1 :]
        assert ramp[0] == 131070 and ramp[-1] == 0
        assert [a - b for a, b in itertools.pairwise(ramp)] == [32768] * 3 + [32766]
    last = {k: v[-1] for k, v in cols.items()}
    assert last["state"] == g.State.READY
    assert last["left_pwm"] == last["right_pwm"] == 0
    assert last["left_ref_rate_q16"] == last["right_ref_rate_q16"] == 0
    st = status(robot_url)
    assert st.state == g.State.READY and st.run_tick == ticks[-1]  # the device ran what is logged


def test_a_quiet_upload_is_dropped_and_commands_meanwhile_say_so(served_robot, capsys):
    robot_url = served_robot.url
    old = stepped_table(3)
    hold(robot_url, old)
    leave_receiving(robot_url, stepped_table(16, seed=3))
    port = port_of(robot_url)
    code, _, err = run_cli(["run", "--port", port], capsys)
    assert code == 3
    assert err == (
        f"uktool: cannot run: {port} is RECEIVING: an upload was left unfinished "
        "(interrupted, or another program is uploading); `uktool upload --abort` ends it now, or "
        f"the device drops it by itself after {g.UPLOAD_IDLE_TIMEOUT_MS // 1000} s without upload "
        "frames, keeping its table"
    )
    code, _, err = run_cli(["config", "set", "kp", "8", "--port", port], capsys)  # any refusal
    assert code == 3
    assert err.startswith(f"uktool: refused PARAM_SET: {port} is RECEIVING: an upload was left")
    code, out, _ = run_cli(["status", "--port", port], capsys)
    assert "state RECEIVING" in out and "`uktool upload --abort` ends it now" in out
    code, out, _ = run_cli(["upload", "--abort", "--port", port], capsys)
    assert code == 0
    assert out.strip() == (
        f"upload aborted: {port} was RECEIVING, it is READY and holds table "
        f"0x{table_crc(old):08x} ({len(old)} bytes)"
    )
    if served_robot.target == "python":
        return  # the twin's drop, timed exactly: test_the_twin_drops_a_quiet_upload_in_sim_time
    # Left alone, the device drops it itself: UPLOAD_IDLE_TIMEOUT_MS after the last upload frame,
    # by its own clock (STATUS uptime, polled: STATUS does not keep an upload alive), within two
    # ticks. `heard_ms` is read just after the last frame's ACK: a few ms late at most.
    with session(robot_url) as dev:
        heard_ms = begin_quietly(dev, stepped_table(16, seed=4))
        # The wall-clock limit only ends a hung test: simavr runs faster than real time on an idle
        # machine and slower on a loaded one, and the assertions use the device's own clock.
        last_receiving, first_ready, events = watch_drop(dev, 180.0)
        st = dev.status()
    assert last_receiving - heard_ms <= g.UPLOAD_IDLE_TIMEOUT_MS + 20, last_receiving - heard_ms
    assert first_ready - heard_ms >= g.UPLOAD_IDLE_TIMEOUT_MS - 20, first_ready - heard_ms
    [event] = [e for e in events if e.code == g.EventCode.UPLOAD_TIMEOUT]
    assert event.detail == 58 and event.state == g.State.READY
    assert (st.state, st.table_crc32) == (g.State.READY, table_crc(old))


# Poll STATUS until the device leaves RECEIVING: (the last uptime it was RECEIVING, the first it
# was not, the EVENTs received meanwhile).
def watch_drop(dev: Device, timeout_s: float) -> tuple[int, int, list[g.Event]]:
    events: list[g.Event] = []
    last = 0
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        st = dev.status()
        events += [m for m in dev.take_messages(0.01) if isinstance(m, g.Event)]
        if st.state != g.State.RECEIVING:
            events += [m for m in dev.take_messages(0.05) if isinstance(m, g.Event)]
            return last, st.uptime_ms, events
        last = st.uptime_ms
    raise AssertionError(f"still RECEIVING after {timeout_s} s")


# UPLOAD_BEGIN and one UPLOAD_DATA of `table` on `dev`; returns the device's uptime just after.
def begin_quietly(dev: Device, table: bytes) -> int:
    dev.request(g.UploadBegin(len(table), table_crc(table)))
    dev.request(g.UploadData(table[:58]))
    return dev.status().uptime_ms


# Leave the robot RECEIVING (an upload begun, then the connection closed).
def leave_receiving(url: str, table: bytes) -> None:
    with session(url) as dev:
        begin_quietly(dev, table)
    assert status(url).state == g.State.RECEIVING


def test_the_twin_drops_a_quiet_upload_in_sim_time(tmp_path):
    from tests.sim.emu_helpers import open_emu
    from tests.sim.emu_helpers import session as emu_session
    from tests.sim.emu_helpers import upload as emu_upload
    from uktool.sim.emulator import UPLOAD_IDLE_US

    old, new = stepped_table(3), stepped_table(16, seed=5)
    port = open_emu(tmp_path / "emu.json")
    link, _ = emu_session(port)
    assert all(isinstance(r, g.Ack) for r in emu_upload(link, old))
    link.request(g.UploadBegin(len(new), table_crc(new)))
    link.request(g.UploadData(new[:58]))
    dev = port.device
    heard_us = max(dev.upload_heard_us, dev.ee_free_us)  # the chunk's EEPROM writes done
    link.request(g.StatusGet())  # STATUS does not keep it alive
    dev.run_until(heard_us + UPLOAD_IDLE_US - 1)
    assert dev.state == g.State.RECEIVING
    dev.run_until(heard_us + UPLOAD_IDLE_US)
    assert dev.state == g.State.READY
    link.take_async()
    st = link.request(g.StatusGet())
    events = [m for _, m in link.take_async() if isinstance(m, g.Event)]
    assert [(e.code, e.detail, e.state) for e in events] == [
        (g.EventCode.UPLOAD_TIMEOUT, 58, g.State.READY)
    ]
    assert (st.state, st.table_len, st.table_crc32) == (g.State.READY, len(old), table_crc(old))
    port.close()
