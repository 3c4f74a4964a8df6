"""Flash the firmware onto a board: write and verify a HEX with avrdude.

The HEX is the package's prebuilt image for the board (uktool/firmware_images/, or a checkout's
firmware/build/), one given with --hex, or, with --from-source, one built by make in the source
tree. The plan (`flash_plan`) is a pure function of its inputs; running it is the only I/O.
avrdude's own output is parsed into one clear error (`diagnose`), never shown as a traceback.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from uktool import progress
from uktool.device.ports import permission_hint
from uktool.errors import DeviceError, UkError, UsageError
from uktool.holders import busy_message, port_holder
from uktool.source_tree import Images, firmware_sources, images

if TYPE_CHECKING:
    from uktool.device.ports import PortInfo


@dataclass(frozen=True)
class BoardSpec:
    """How one kind of board is built and flashed through its bootloader."""

    name: str  # what the user types after --board
    build: str  # the image: the firmware Makefile target (build/<build>/firmware.hex)
    part: str  # avrdude -p
    programmer: str  # avrdude -c: the bootloader's protocol
    baud: int  # the bootloader's baud rate
    no_erase: bool  # avrdude -D: the bootloader cannot chip-erase (the Mega's stk500v2)
    description: str


BOARDS: dict[str, BoardSpec] = {
    "uno": BoardSpec(
        "uno", "uno", "atmega328p", "arduino", 115200, False, "Arduino Uno (optiboot, 115200 baud)"
    ),
    "nano": BoardSpec(
        "nano",
        "nano",
        "atmega328p",
        "arduino",
        115200,
        False,
        "Arduino Nano, new bootloader (optiboot, 115200 baud)",
    ),
    "nano-old": BoardSpec(
        "nano-old",
        "nano",
        "atmega328p",
        "arduino",
        57600,
        False,
        "Arduino Nano, old bootloader (ATmegaBOOT, 57600 baud)",
    ),
    "mega": BoardSpec(
        "mega",
        "mega",
        "atmega2560",
        "wiring",
        115200,
        True,
        "Arduino Mega 2560 (stk500v2 bootloader, 115200 baud)",
    ),
}

# USB ids that say which board it is; a bare USB-serial bridge (CH340, FTDI) does not.
BOARD_BY_USB_ID: dict[tuple[int, int], str] = {
    (0x2341, 0x0043): "uno",
    (0x2341, 0x0001): "uno",
    (0x2A03, 0x0043): "uno",
    (0x2341, 0x0010): "mega",
    (0x2341, 0x0042): "mega",
    (0x2A03, 0x0042): "mega",
}


@dataclass(frozen=True)
class FlashPlan:
    """What `uktool flash` will run: an optional build, then one avrdude command."""

    board: BoardSpec
    port: str
    hex_path: Path
    build_cmd: tuple[str, ...] | None  # set with --from-source only
    avrdude_cmd: tuple[str, ...]
    source: str  # where the HEX comes from, for the messages: "--hex", "packaged", ...


@dataclass(frozen=True)
class FlashResult:
    """What avrdude reported after a successful write."""

    bytes_written: int | None
    bytes_verified: int | None
    output: str


# The board named on the command line, or a UsageError listing the known ones.
def board_spec(name: str) -> BoardSpec:
    try:
        return BOARDS[name]
    except KeyError:
        raise UsageError(f"--board: unknown board {name!r}; known: {', '.join(BOARDS)}") from None


# Which board a serial port is, from its USB id; None when the id does not say.
def board_from_port(port: str, ports: Iterable[PortInfo] | None = None) -> str | None:
    from uktool.device.ports import list_ports

    for p in ports if ports is not None else list_ports():
        if p.device == port and p.vid is not None:
            return BOARD_BY_USB_ID.get((p.vid, p.pid)) if p.pid is not None else None
    return None


# The avrdude command that writes and verifies `hex_path` through the board's bootloader.
def avrdude_command(board: BoardSpec, port: str, hex_path: Path) -> tuple[str, ...]:
    cmd = ["avrdude", "-p", board.part, "-c", board.programmer, "-P", port, "-b", str(board.baud)]
    if board.no_erase:
        cmd.append("-D")
    cmd += ["-U", f"flash:w:{hex_path}:i"]  # avrdude reads the flash back and verifies by default
    return tuple(cmd)


# Put together the build and flash commands for one board and port (no I/O but a path lookup).
def flash_plan(
    board: BoardSpec,
    port: str,
    hex_path: Path | None,
    from_source: bool = False,
    found: Images | None = None,
) -> FlashPlan:
    if "://" in port:
        raise UsageError(
            f"--port {port}: flash needs a serial device such as /dev/ttyACM0 or "
            "COM3; emulators (emu://, socket://) run the firmware without flashing"
        )
    if hex_path is not None and from_source:
        raise UsageError("--hex and --from-source: choose one")
    if hex_path is not None:
        return FlashPlan(
            board, port, hex_path, None, avrdude_command(board, port, hex_path), "--hex"
        )
    if from_source:
        firmware_dir = firmware_sources("--from-source")
        built = firmware_dir / "build" / board.build / "firmware.hex"
        build = ("make", "-s", "-C", str(firmware_dir), board.build)
        cmd = avrdude_command(board, port, built)
        return FlashPlan(board, port, built, build, cmd, "built from source")
    found = images() if found is None else found
    image = found.path(board.build)
    source = "packaged" if found.packaged else "the checkout's build"
    return FlashPlan(board, port, image, None, avrdude_command(board, port, image), source)


# Refuse a plan that cannot work here before anything runs: no avrdude, no image, no toolchain.
def check_plan(plan: FlashPlan) -> None:
    if shutil.which("avrdude") is None:
        raise UkError(
            "avrdude not found: install it (Debian/Ubuntu: apt-get install avrdude; "
            "macOS: brew install avrdude; Windows: it ships with the Arduino IDE)"
        )
    if plan.build_cmd is not None:
        missing = [t for t in ("make", "avr-gcc") if shutil.which(t) is None]
        if missing:
            raise UkError(
                f"--from-source: {missing[0]} not found: install the AVR toolchain (Debian: "
                "apt-get install gcc-avr avr-libc arduino-core-avr make), or flash the "
                "packaged image (leave out --from-source)"
            )
        return
    if plan.hex_path.is_file():
        return
    if plan.source == "--hex":
        raise UsageError(f"--hex {plan.hex_path}: no such file")
    if plan.source == "packaged":
        raise UkError(f"packaged firmware image {plan.hex_path} is missing: reinstall uktool")
    raise UkError(
        f"no firmware image {plan.hex_path} in this checkout: build it with "
        f"`uktool flash --from-source` (or make -C firmware {plan.board.build}), or pass --hex FILE"
    )


# Build the firmware HEX with make in the source tree (--from-source; make is incremental).
def build_firmware(plan: FlashPlan) -> None:
    if plan.build_cmd is None:
        return
    with progress.waiting("flash: building the firmware", " ".join(plan.build_cmd)):
        proc = subprocess.run(plan.build_cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0 or not plan.hex_path.is_file():
        detail = _last_lines(proc.stderr or proc.stdout, 3) or f"no {plan.hex_path}"
        raise UkError(f"firmware build failed ({' '.join(plan.build_cmd)}): {detail}")


# Run avrdude; its failure becomes one DeviceError saying what went wrong and what to do.
def run_avrdude(plan: FlashPlan) -> FlashResult:
    check_plan(plan)
    holder = port_holder(plan.port)
    if holder is not None:  # avrdude would fight it for the bootloader's answers
        raise DeviceError(busy_message(plan.port, holder))
    step = f"flash: avrdude writing and verifying {plan.hex_path.name} on {plan.port}"
    try:
        with progress.waiting(step, "about a minute on an Uno"):
            proc = subprocess.run(
                plan.avrdude_cmd, capture_output=True, text=True, check=False, timeout=180
            )
    except subprocess.TimeoutExpired:
        raise DeviceError(
            f"avrdude on {plan.port} did not finish in 180 s; unplug the board, "
            "plug it in again and retry"
        ) from None
    output = proc.stdout + proc.stderr
    if proc.returncode != 0:
        raise DeviceError(diagnose(output, plan))
    return FlashResult(
        _bytes(output, r"(\d+) bytes of flash written"),
        _bytes(output, r"(\d+) bytes of flash verified"),
        output,
    )


# Turn avrdude's output after a failure into one line: the cause and the fix.
def diagnose(output: str, plan: FlashPlan) -> str:
    port, board = plan.port, plan.board
    low = output.lower()
    if "no such file or directory" in low and "port" in low:
        return f"{port}: no such port; is the board plugged in? (`uktool ports` lists them)"
    if "permission denied" in low:
        return permission_hint(port)
    if "resource busy" in low:
        return busy_message(port, port_holder(port))
    if "invalid device signature" in low:
        found = re.search(r"device signature = (0x[0-9a-f]+)", low)
        return (
            f"{port}: the chip is not an {board.part} (signature "
            f"{found.group(1) if found else 'unknown'}); pick the right --board "
            f"(known: {', '.join(BOARDS)})"
        )
    if "verification" in low and ("error" in low or "mismatch" in low):
        return (
            f"{port}: flash written but verification failed; check the USB cable and the "
            "board's power, then flash again"
        )
    if any(s in low for s in ("not in sync", "not responding", "timeout communicating")):
        return f"{port}: the {board.description} bootloader did not answer; " + _sync_hint(board)
    last = _last_lines("\n".join(ln for ln in output.splitlines() if "error" in ln.lower()), 1)
    return (
        f"avrdude failed on {port}: {last or _last_lines(output, 1) or 'no output'}; likely "
        f"causes: the wrong --board or bootloader ({_sync_hint(board)}), the port busy "
        "(close serial monitors), no permission (add yourself to the dialout group)"
    )


# What to try when the bootloader does not answer, for this board.
def _sync_hint(board: BoardSpec) -> str:
    if board.name == "nano":
        return "an older Nano (or clone) needs --board nano-old (57600 baud)"
    if board.name == "nano-old":
        return "a Nano with the new bootloader needs --board nano (115200 baud)"
    if board.name == "uno":
        return (
            "a Nano or a clone with the old bootloader needs --board nano-old (57600 baud); "
            "else check --port, close any program using the port, and press reset as "
            "avrdude starts"
        )
    return (
        "check --port and --board, close any program using the port, and press the board's "
        "reset button just as avrdude starts if auto-reset does not work"
    )


# The number in the first match of `pattern` (avrdude's byte counts), or None.
def _bytes(output: str, pattern: str) -> int | None:
    found = re.search(pattern, output)
    return int(found.group(1)) if found else None


# The last `n` non-empty lines of a text, joined by ' / '.
def _last_lines(text: str, n: int) -> str:
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    return " / ".join(lines[-n:])


# After a flash: open the freshly booted device and store the motor driver it drives.
def set_driver(port: str, driver: str) -> int:
    from uktool.device.session import Device
    from uktool.wire.generated import PARAM_VALUES

    values = PARAM_VALUES["driver"]
    if driver not in values:
        raise UsageError(f"--driver: unknown driver {driver!r}; known: {', '.join(values)}")
    with Device.open(port) as dev:
        return dev.param_set("driver", values[driver])
