"""pyserial URL handler for `emu://`: `serial.serial_for_url("emu://?mismatch=0.2")` opens an
in-process simulated robot (device.py). Opening the port powers the robot up (it reads its state
file); closing it powers it down.

Time. The device has its own simulated clock; how it relates to the wall clock is the `realtime`
option:

- `realtime=1` (default): simulated time is the wall-clock time since the port was opened, so a
  person watching `uktool run --port emu://` sees the robot move at its real pace and the host's
  wall-clock timeouts mean what they mean on a robot.
- `realtime=0`: simulated time never runs slower than the wall clock, and jumps ahead whenever the
  host waits in `read()`: the device runs until the bytes asked for have arrived (or the read's
  timeout has passed in simulated time), so a 26 s run takes as long as the host needs to digest
  its telemetry. A read that times out while the device is quiescent (not running, nothing in
  flight, no reply or EEPROM write pending) also waits its timeout on the wall clock, so a link
  layer's retransmission timers keep working. While the device is busy its simulated timers
  (link timeout, stall) run ahead of the host's wall-clock ones: test host keep-alive with
  `realtime=1`.
"""

from __future__ import annotations

import threading
import time
from typing import TYPE_CHECKING

import serial
from serial.serialutil import PortNotOpenError, SerialBase, SerialException

from uktool.holders import PortBusy
from uktool.sim.emulator import SimDevice
from uktool.sim.options import EmuOptions, parse_url
from uktool.sim.state import lock_state, resolve_state_path
from uktool.sim.urlhandler import register, url_to_open

if TYPE_CHECKING:
    from _typeshed import ReadableBuffer

register()

_IDLE_CHUNK_S = 1.0  # realtime=0, read without timeout: wall wait per idle second of sim time


class StateBusy(SerialException, PortBusy):
    """Another process has this emu:// state powered up (a SerialException for pyserial users)."""


class Serial(SerialBase):
    """A serial port whose other end is a SimDevice."""

    device: SimDevice
    options: EmuOptions

    # Power the simulated robot up.
    def open(self) -> None:
        # pyserial sets portstr and port together: the same string
        self.options = parse_url(url_to_open(self.is_open, self.port))
        path = resolve_state_path(self.options.name, self.options.state)
        try:
            self._state_lock = lock_state(path, str(self.port))
        except PortBusy as exc:
            raise StateBusy(exc.port, exc.holder) from None
        try:
            self.device = SimDevice(self.options, path)
        except BaseException:
            self._release()
            raise
        self._lock = threading.RLock()
        self._buf = bytearray()
        self._wall_last = time.monotonic()
        self._wall_origin = self._wall_last
        self.is_open = True

    # Nothing to reconfigure: the line rate is the `baud` option.
    def _reconfigure_port(self) -> None:
        pass

    # Power down: the state file already holds everything the robot keeps; free its lock.
    def close(self) -> None:
        self.is_open = False
        self._release()

    # Give the state's lock up (once).
    def _release(self) -> None:
        lock, self._state_lock = getattr(self, "_state_lock", None), None
        if lock is not None:
            lock.release()

    # pyserial calls this for URL ports; the options are parsed at open().
    def from_url(self, url: str) -> EmuOptions:
        return parse_url(url)

    # ---- clock --------------------------------------------------------------------------------

    # Move simulated time on with the wall clock (both modes), then collect arrived bytes.
    def _sync(self) -> None:
        wall = time.monotonic()
        if self.options.realtime:
            target = (wall - self._wall_origin) * 1e6
        else:
            target = self.device.now_us + (wall - self._wall_last) * 1e6
        self._wall_last = wall
        self.device.run_until(max(target, self.device.now_us))
        self._buf += self.device.host_read()

    # Simulated time now (µs since power-up), for tests and benchmarks.
    @property
    def sim_time_us(self) -> float:
        """The device's simulated clock in microseconds since the port was opened."""
        return self.device.now_us

    # ---- pyserial API -------------------------------------------------------------------------

    @property
    def in_waiting(self) -> int:
        """Bytes received and not read yet."""
        self._check_open()
        with self._lock:
            self._sync()
            return len(self._buf)

    @property
    def out_waiting(self) -> int:
        """Bytes written that have not reached the device yet."""
        self._check_open()
        with self._lock:
            self._sync()
            return self.device.to_device.pending(self.device.now_us)

    # Read up to `size` bytes, waiting at most `timeout` seconds (None: forever).
    def read(self, size: int = 1) -> bytes:
        self._check_open()
        if size <= 0:
            return b""
        with self._lock:
            self._sync()
        if len(self._buf) < size and self.timeout != 0:
            if self.options.realtime:
                self._wait_realtime(size)
            else:
                self._wait_fast(size)
        with self._lock:
            out = bytes(self._buf[:size])
            del self._buf[:size]
        return out

    # realtime=1: sleep on the wall clock until the bytes are there or the timeout expires.
    def _wait_realtime(self, size: int) -> None:
        deadline = None if self.timeout is None else time.monotonic() + self.timeout
        while True:
            with self._lock:
                self._sync()
                if len(self._buf) >= size:
                    return
                nxt = self.device.next_output_us()
                now_us = self.device.now_us
            wait = 0.002 if nxt is None else max(0.0, (nxt - now_us) / 1e6)
            if deadline is not None:
                left = deadline - time.monotonic()
                if left <= 0:
                    return
                wait = min(wait, left)
            time.sleep(max(wait, 0.0002))

    # realtime=0: run the device ahead until the bytes arrive. A read that times out while the
    # device is quiescent also waits its timeout on the wall clock (nothing could have happened
    # sooner on a robot either), so the host's retransmission timers stay meaningful.
    def _wait_fast(self, size: int) -> None:
        while True:
            chunk_s = _IDLE_CHUNK_S if self.timeout is None else self.timeout
            started = time.monotonic()
            with self._lock:
                deadline = self.device.now_us + chunk_s * 1e6
                while len(self._buf) < size and self.device.now_us < deadline:
                    # run to the end of the burst on the line (the host gets whole frames, as
                    # from a USB-serial adapter), or one control tick when the line is quiet
                    end = self.device.burst_end_us()
                    step = self.device.now_us + self.device.board.control_period_us
                    self.device.run_until(min(deadline, step if end is None else end))
                    self._buf += self.device.host_read()
                if len(self._buf) >= size:
                    self._wall_last = time.monotonic()
                    return
                idle = self.device.quiescent()
            if idle:
                time.sleep(max(0.0, chunk_s - (time.monotonic() - started)))
            with self._lock:
                self._wall_last = time.monotonic()  # the simulated clock already covered this
                if self.timeout is not None:
                    return

    # Send bytes to the device; they arrive at the line rate in simulated time.
    def write(self, data: ReadableBuffer) -> int:
        self._check_open()
        data = bytes(data)
        with self._lock:
            self._sync()
            self.device.host_write(data)
        return len(data)

    # Wait until everything written has reached the device.
    def flush(self) -> None:
        self._check_open()
        with self._lock:
            self._sync()
            end = self.device.to_device.free_at_us
            if not self.options.realtime:
                self.device.run_until(end)
                self._buf += self.device.host_read()
                return
            left = (end - self.device.now_us) / 1e6
        if left > 0:
            time.sleep(left)

    # Reset the simulated MCU now, as its RESET pin would: the robot reboots from its state file
    # (staged upload bytes and the session are lost, motors off, EVENT BOOT); bytes already on
    # the line still arrive.
    def reset_device(self) -> None:
        self._check_open()
        with self._lock:
            self._sync()
            self.device.boot(reset=True)

    # Drop what has been received and not read.
    def reset_input_buffer(self) -> None:
        self._check_open()
        with self._lock:
            self._sync()
            self._buf.clear()

    # Drop what has been written and not yet delivered.
    def reset_output_buffer(self) -> None:
        self._check_open()
        with self._lock:
            self._sync()
            self.device.to_device.clear()

    def _check_open(self) -> None:
        """Raise pyserial's error when the port is closed."""
        if not self.is_open:
            raise PortNotOpenError()

    # Modem lines do nothing: opening emu:// does not reset the simulated board (spec §8).
    def _update_dtr_state(self) -> None:
        pass

    def _update_rts_state(self) -> None:
        pass

    def _update_break_state(self) -> None:
        pass

    @property
    def cts(self) -> bool:
        """Always asserted."""
        return True

    @property
    def dsr(self) -> bool:
        """Always asserted."""
        return True

    @property
    def ri(self) -> bool:
        """Never ringing."""
        return False

    @property
    def cd(self) -> bool:
        """Always asserted."""
        return True


__all__ = ["Serial", "serial"]
