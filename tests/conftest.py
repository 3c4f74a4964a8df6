"""Targets shared by the protocol and end-to-end suites: the Python emulator and the firmware
on simavr. A test asks for `robot_factory` and is run once per target."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TARGETS = ("python", "avr")


@dataclass
class Robot:
    """A running emulated robot: the port URL to give uktool, and (avr) the harness."""

    target: str
    url: str
    harness: object | None = None


# Skip (with the reason) when the avr target cannot run here; CI installs everything.
def avr_unavailable() -> str | None:
    from uktool.sim.avr import unavailable

    return unavailable()


@contextlib.contextmanager
def start_robot(
    target: str, workdir: Path, *, name: str = "t", realtime: int = 0, **plant: object
) -> Iterator[Robot]:
    """Power up one emulated robot; power it down afterwards.

    Plant options use the emu:// option names on both targets (mismatch, mismatch_left,
    mismatch_right, gain, tau, deadband, friction, block, block_at, ...; docs/emulators.md).
    `realtime=1` paces the Python emulator to the wall clock (simavr runs faster than real time
    either way, which is what wall-clock host timers need)."""
    pairs = [(k, str(v)) for k, v in plant.items()]
    if target == "python":
        opts = [("realtime", str(realtime)), ("state", str(workdir / f"emu-{name}.json")), *pairs]
        yield Robot(target, f"emu://{name}?" + "&".join(f"{k}={v}" for k, v in opts))
        return
    from uktool.sim.avr import AvrRobot, build, default_firmware
    from uktool.sim.options import options_from_pairs

    reason = avr_unavailable()
    if reason:
        pytest.skip(f"avr target: {reason}")
    build()
    params = options_from_pairs(pairs, source="test plant").plant
    with AvrRobot(
        elf=default_firmware(), plant=params, eeprom_path=workdir / f"eeprom-{name}.bin"
    ) as harness:
        yield Robot(target, harness.url, harness)


@pytest.fixture(
    params=[pytest.param(t, marks=[pytest.mark.avr] if t == "avr" else []) for t in TARGETS]
)
def target(request) -> str:
    """The name of the target the test runs against."""
    return request.param


@pytest.fixture
def robot_factory(target, tmp_path):
    """Start robots of the current target: `with robot_factory(mismatch=0.2) as robot: ...`."""

    def factory(**kwargs):
        return start_robot(target, tmp_path, **kwargs)

    return factory
