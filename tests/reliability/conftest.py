"""Rigs for the reliability suite: one emulated robot per target with a way to see its motors.

- python: the emu:// device in simulated time (realtime=0); the test reaches the SimDevice to
  step its clock and read the duty the plant is driven with.
- avr: the firmware ELF on simavr with a 1 kHz ground-truth log (PWM duty, wheel rates) and the
  harness's UART figures (the simulated cycle of the last byte sent to the MCU).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import avr_unavailable

F_CPU = 16_000_000
TICK_S = 0.010


@dataclass
class Rig:
    """One robot: its port URL, and the means to look at its motors."""

    target: str
    url: str
    workdir: Path
    harness: Any = None  # AvrRobot (avr)

    # The SimDevice behind an open Device (python only).
    @staticmethod
    def emu(dev: Any) -> Any:
        stream = dev.stream
        return getattr(stream, "inner", stream).device

    # The avr rig's UART log (complete once the harness has stopped).
    def uart_log(self) -> list[Any]:
        from uktool.sim.avr import read_uart_log

        return read_uart_log(self.harness.uart_log_path)

    # Stop the avr harness; returns (truth columns, stats).
    def finish(self) -> tuple[Any, dict]:
        self.harness.stop()
        return self.harness.truth(), self.harness.stats()


@contextlib.contextmanager
def make_rig(
    target: str,
    workdir: Path,
    *,
    block: str | None = None,
    block_at_s: float = 0.0,
    eeprom_ms: float | None = None,
    name: str = "r",
    reset_after_eeprom_writes: int | None = None,
    realtime: int = 0,
) -> Iterator[Rig]:
    """Power up a robot of `target` (a blocked wheel from `block_at_s` if `block`).

    `eeprom_ms` is the time to program one EEPROM byte; by default an Uno's 3.3 ms on the Python
    emulator and simavr's instant writes on avr. The avr rig logs every UART byte with its cycle
    (Rig.uart_log()).
    """
    if target == "python":
        ms = 3.3 if eeprom_ms is None else eeprom_ms
        q = f"realtime={realtime}&state={workdir}/emu-{name}.json&eeprom_ms={ms}"
        if block:
            q += f"&block={block}&block_at={block_at_s}"
        yield Rig(target, f"emu://{name}?{q}", workdir)
        return
    reason = avr_unavailable()
    if reason:
        pytest.skip(f"avr target: {reason}")
    from uktool.sim.avr import AvrRobot, build, default_firmware
    from uktool.sim.plant import PlantParams

    build()
    at = (
        block_at_s if block in ("left", "both") else None,
        block_at_s if block in ("right", "both") else None,
    )
    robot = AvrRobot(
        elf=default_firmware(),
        plant=PlantParams(block_at_s=at),
        eeprom_path=workdir / f"eeprom-{name}.bin",
        truth_path=workdir / f"truth-{name}.csv",
        truth_rate_hz=1000.0,
        reset_after_eeprom_writes=reset_after_eeprom_writes,
        eeprom_write_us=1000.0 * (eeprom_ms or 0.0),
        uart_log_path=workdir / f"uart-{name}.log",
    )
    with robot:
        yield Rig(target, robot.url, workdir, robot)


@pytest.fixture
def rig_factory(target, tmp_path):
    """`with rig_factory(block="left", block_at_s=1.0) as rig: ...` on the current target."""

    def factory(**kwargs):
        return make_rig(target, tmp_path, **kwargs)

    return factory


# Step a SimDevice's clock in `step_us` steps until `until()` or `limit_us`; returns the time.
def step_until(emu: Any, until, limit_us: float, step_us: float = 100.0) -> float:
    end = emu.now_us + limit_us
    while not until() and emu.now_us < end:
        emu.run_until(emu.now_us + step_us)
        emu.host_read()  # the host is gone: its bytes fall on the floor
    return emu.now_us


# Start of the final stretch of the truth log in which both duties are 0 (None: never off).
def motors_off_since(truth: Any) -> float | None:
    t, dl, dr = truth["t_s"], truth["duty_left"], truth["duty_right"]
    off = None
    for i in range(len(t) - 1, -1, -1):
        if dl[i] != 0 or dr[i] != 0:
            break
        off = t[i]
    return off


# Largest |duty| of either motor in the truth log between t0_s and t1_s.
def max_duty(truth: Any, t0_s: float, t1_s: float) -> float:
    rows = zip(truth["t_s"], truth["duty_left"], truth["duty_right"], strict=True)
    return max((max(abs(a), abs(b)) for t, a, b in rows if t0_s <= t <= t1_s), default=0.0)
