"""Start, talk to and stop the simavr virtual robot (uk_sim: firmware/sim/build/uk_sim in a
checkout, built by make; compiled once into the user's cache by an installed uktool,
uktool.sim.harness_build).

with AvrRobot(elf, plant=PlantParams(), truth_path=tmp / "truth.csv") as robot:
    port = serial.serial_for_url(robot.url)      # socket://127.0.0.1:PORT or a pty path
    ...
truth = robot.truth()                            # plant ground truth, after stop
stats = robot.stats()                            # tick cycles, speed, UART counters

With `world=PATH` the robot under the firmware is a world file's (uktool.world.model): its MuJoCo
model (`physics: mujoco`, uk_sim --mjcf) or the ideal plant with its geometry and motors
(`physics: ideal`); `world_truth_path` gets the truth CSV of every run (uktool.world.truth).
"""

from __future__ import annotations

import csv
import fcntl
import json
import os
import shutil
import signal
import subprocess
import tempfile
import threading
import weakref
from dataclasses import dataclass, field
from pathlib import Path

from uktool import progress
from uktool.errors import DeviceError, InputError, UsageError
from uktool.sim import harness_build
from uktool.sim.body import ideal_params, nominal_of
from uktool.sim.plant import PlantParams
from uktool.source_tree import FIRMWARE_DIR, PACKAGED_HARNESS, images, is_checkout
from uktool.world.model import load_world
from uktool.world.physics import world_xml

SIM_DIR = FIRMWARE_DIR / "sim"
HARNESS = SIM_DIR / "build" / "uk_sim"
TEST_FIRMWARE = SIM_DIR / "build" / "testfw.elf"
PLANT_DRIVER = SIM_DIR / "build" / "plant_driver"


def tools_missing() -> str | None:
    """Why the harness cannot be built here (a missing tool), or None when it can."""
    if not is_checkout():
        return harness_build.missing()
    for tool in ("make", "gcc", "avr-gcc", "pkg-config"):
        if shutil.which(tool) is None:
            return f"{tool} not found"
    if subprocess.run(["pkg-config", "--exists", "simavr"], check=False).returncode != 0:
        return "libsimavr-dev not installed (pkg-config simavr)"
    return None


def mujoco_missing() -> str | None:
    """Why the built harness cannot run a world's MuJoCo model (--mjcf), or None when it can."""
    if not is_checkout():
        if harness_build.plan(PACKAGED_HARNESS).mujoco:
            return None
        return "uk_sim built without MuJoCo (pip install mujoco==4.1.0)"
    flags = SIM_DIR / "build" / "mujoco.flags"
    if "-DUK_HAVE_MUJOCO" not in (flags.read_text() if flags.is_file() else ""):
        return "uk_sim built without MuJoCo (pip install mujoco==4.1.0 into .venv, then make)"
    return None


def harness() -> Path:
    """The uk_sim binary this uktool runs: the checkout's make build, or the cached one."""
    return HARNESS if is_checkout() else harness_build.plan(PACKAGED_HARNESS).binary


def build() -> None:
    """Build the harness: in a checkout the harness, the plant driver and the test firmware
    (make -C firmware/sim; a lock file serialises parallel test workers), else uk_sim alone
    into the user's cache (once)."""
    if not is_checkout():
        harness_build.ensure_built(PACKAGED_HARNESS)
        return
    (SIM_DIR / "build").mkdir(exist_ok=True)
    with (
        open(SIM_DIR / "build" / ".lock", "w") as lock,
        progress.waiting("building the simavr harness", f"make -C {SIM_DIR}"),
    ):
        fcntl.flock(lock, fcntl.LOCK_EX)
        result = subprocess.run(
            ["make", "-s", "-C", str(SIM_DIR)], capture_output=True, text=True, check=False
        )
    if result.returncode != 0:
        raise DeviceError(f"make -C {SIM_DIR} failed:\n{result.stderr.strip()}")


@dataclass(frozen=True)
class Truth:
    """The plant's ground truth as columns (one entry per logged row), units in the names."""

    columns: dict[str, list[float]]

    def __getitem__(self, name: str) -> list[float]:
        """One column by its CSV header name, e.g. "angle_left_rad"."""
        return self.columns[name]

    def last(self) -> dict[str, float]:
        """The last row (the state when the harness stopped)."""
        return {k: v[-1] for k, v in self.columns.items()}


def read_truth(path: Path) -> Truth:
    """Read a ground-truth CSV written by uk_sim --truth."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return Truth({name: [float(r[i]) for r in body] for i, name in enumerate(header)})


@dataclass
class AvrRobot:
    """The firmware ELF running on simavr with the plant on its pins, as a context manager."""

    elf: Path
    plant: PlantParams = field(default_factory=PlantParams)
    eeprom_path: Path | None = None
    truth_path: Path | None = None
    truth_rate_hz: float = 100.0
    pty: bool = False
    tcp_port: int = 0
    realtime: bool = False
    driver: str = "l298n"  # "tb6612": motors off unless STBY (PD6) is high
    stop_at_cycle: int | None = None
    duration_s: float | None = None
    stop_after_eeprom_writes: int | None = None
    reset_after_eeprom_writes: int | None = None
    eeprom_write_us: float = 0.0  # programming time per EEPROM byte (a real ATmega328P: ~3,400)
    uart_log_path: Path | None = None  # every UART byte with its cycle (read_uart_log)
    world: Path | None = None  # world file: the true robot under the firmware (docs/emulators.md)
    world_truth_path: Path | None = None  # the truth CSV of each run (uktool.world.truth)
    extra_args: tuple[str, ...] = ()
    inherit_fds: tuple[int, ...] = ()  # kept open in uk_sim (an EEPROM lock outlives its parent)
    url: str = ""
    _proc: subprocess.Popen[str] | None = None
    _stderr: list[str] = field(default_factory=list)
    _workdir: Path | None = None
    _stderr_thread: threading.Thread | None = None

    def command(self) -> list[str]:
        """The uk_sim command line for these settings (writes the world's MJCF, if any)."""
        args = [str(harness()), str(self.elf), *self._plant_args()]
        args += ["--pty"] if self.pty else ["--port", str(self.tcp_port)]
        args += ["--stats", str(self.stats_path), "--driver", self.driver]
        if self.eeprom_path is not None:
            args += ["--eeprom", str(self.eeprom_path)]
        if self.truth_path is not None:
            args += ["--truth", str(self.truth_path), "--truth-rate", repr(self.truth_rate_hz)]
        if self.realtime:
            args.append("--realtime")
        if self.stop_at_cycle is not None:
            args += ["--stop-at-cycle", str(self.stop_at_cycle)]
        if self.duration_s is not None:
            args += ["--duration", repr(self.duration_s)]
        if self.stop_after_eeprom_writes is not None:
            args += ["--stop-after-eeprom-writes", str(self.stop_after_eeprom_writes)]
        if self.reset_after_eeprom_writes is not None:
            args += ["--reset-after-eeprom-writes", str(self.reset_after_eeprom_writes)]
        if self.eeprom_write_us:
            args += ["--eeprom-write-us", repr(self.eeprom_write_us)]
        if self.uart_log_path is not None:
            args += ["--uart-log", str(self.uart_log_path)]
        if self.world_truth_path is not None:
            args += ["--world-truth", str(self.world_truth_path)]
        return args + list(self.extra_args)

    def _plant_args(self) -> list[str]:
        """The plant options: the ideal plant's, or the world's (its MJCF written beside stats)."""
        if self.world is None:
            return self.plant.harness_args()
        world = load_world(self.world, nominal_of(self.plant))
        if world.physics == "ideal":
            return ideal_params(self.plant, world).harness_args()
        if any(at is not None for at in self.plant.block_at_s):
            raise InputError(str(self.world), "physics", "block needs the ideal plant, not mujoco")
        mjcf = self.stats_path.with_name("world.xml")
        mjcf.write_text(world_xml(world))  # the model and rest state the Python emulator runs
        return [*self.plant.harness_args(), "--mjcf", str(mjcf)]

    @property
    def stats_path(self) -> Path:
        """Where uk_sim writes its JSON stats."""
        if self._workdir is None:
            self._workdir = Path(tempfile.mkdtemp(prefix="uk_sim_"))
            weakref.finalize(self, shutil.rmtree, self._workdir, True)
        return self._workdir / "stats.json"

    def start(self, timeout_s: float = 10.0) -> str:
        """Build if needed, start uk_sim and return the port URL it announces."""
        if not Path(self.elf).is_file():
            raise UsageError(f"firmware ELF not found: {self.elf}")
        build()
        self._proc = subprocess.Popen(
            self.command(),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            pass_fds=self.inherit_fds,
        )
        self._stderr_thread = threading.Thread(target=self._drain_stderr, daemon=True)
        self._stderr_thread.start()
        line = self._read_url_line(timeout_s)
        if not line:
            self.stop(timeout_s)
            own = [ln for ln in self.stderr.splitlines() if ln.startswith("uk_sim: ")]
            why = own[0].removeprefix("uk_sim: ") if own else self.stderr.strip()
            raise DeviceError(f"uk_sim did not start: {why}")
        self.url = line
        return line

    def _read_url_line(self, timeout_s: float) -> str:
        """First stdout line of the harness, or "" on timeout/exit."""
        assert self._proc is not None and self._proc.stdout is not None
        stdout = self._proc.stdout
        out: list[str] = []
        reader = threading.Thread(target=lambda: out.append(stdout.readline()))
        reader.daemon = True
        reader.start()
        reader.join(timeout_s)
        return out[0].strip() if out else ""

    def _drain_stderr(self) -> None:
        """Collect the harness's stderr so its pipe never fills."""
        assert self._proc is not None and self._proc.stderr is not None
        for line in self._proc.stderr:
            self._stderr.append(line)

    @property
    def stderr(self) -> str:
        """Everything the harness printed on stderr so far."""
        return "".join(self._stderr)

    @property
    def running(self) -> bool:
        """True while the harness process is alive."""
        return self._proc is not None and self._proc.poll() is None

    def wait(self, timeout_s: float) -> int:
        """Wait for the harness to stop by itself (a stop option); returns its exit status."""
        assert self._proc is not None
        rc = self._proc.wait(timeout=timeout_s)
        if self._stderr_thread is not None:
            self._stderr_thread.join(timeout=timeout_s)
        return rc

    def stop(self, timeout_s: float = 10.0) -> int:
        """SIGTERM, wait for the clean exit (EEPROM saved, stats written); returns the status."""
        if self._proc is None:
            return 0
        if self._proc.poll() is None:
            self._proc.send_signal(signal.SIGTERM)
            try:
                self._proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
                raise DeviceError(f"uk_sim did not exit within {timeout_s} s of SIGTERM") from None
        if self._stderr_thread is not None:
            self._stderr_thread.join(timeout=timeout_s)
        if self._proc.stdout is not None:
            self._proc.stdout.close()
        return self._proc.returncode

    def reset(self) -> None:
        """Reset the MCU now (SIGUSR1: as its RESET pin would; plant and EEPROM are kept)."""
        assert self._proc is not None
        self._proc.send_signal(signal.SIGUSR1)

    def truth(self) -> Truth:
        """The ground-truth log (complete after stop)."""
        if self.truth_path is None:
            raise UsageError("AvrRobot was started without truth_path")
        return read_truth(self.truth_path)

    def stats(self) -> dict:
        """The harness's last stats report: tick cycles, speed, UART and EEPROM counters."""
        return json.loads(self.stats_path.read_text())

    def __enter__(self) -> AvrRobot:
        """Start the harness."""
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        """Stop the harness."""
        self.stop()


@dataclass(frozen=True)
class UartByte:
    """One byte of a uk_sim --uart-log: its cycle, direction and value."""

    cycle: int
    to_mcu: bool  # True: handed to the MCU's receiver; False: transmitted by the firmware
    value: int


def read_uart_log(path: Path) -> list[UartByte]:
    """The bytes of a uk_sim --uart-log file, in order."""
    out = []
    for line in path.read_text().splitlines():
        cycle, direction, value = line.split()
        out.append(UartByte(int(cycle), direction == "r", int(value, 16)))
    return out


def unavailable() -> str | None:
    """Why the simavr robot cannot run here (a missing tool or an unbuilt firmware), or None."""
    missing = tools_missing()
    if missing:
        return missing
    if default_firmware() is None:
        return "firmware ELF not built (make -C firmware uno)"
    return None


def default_firmware() -> Path | None:
    """The Uno ELF: $UKTOOL_AVR_ELF, else the package's image, else the checkout's build (make -C
    firmware uno); None when there is none."""
    env = os.environ.get("UKTOOL_AVR_ELF")
    if env:
        return Path(env)
    elf = images().path("uno", "elf")
    return elf if elf.is_file() else None
