"""`uktool emulate`: serve an emulated robot to other processes and print the port to use."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import click

from uktool.sim.urlhandler import register

if TYPE_CHECKING:
    from uktool.holders import LockFile

register()  # the CLI imports every command module, so `--port emu://` works in every command


# Collect the plant and device options given as flags and as -o KEY=VALUE.
def _pairs(flags: dict[str, object], extra: tuple[str, ...]) -> list[tuple[str, str]]:
    from uktool.errors import UsageError

    pairs = [(k, str(v)) for k, v in flags.items() if v is not None]
    for item in extra:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UsageError(f"-o {item!r}: expected KEY=VALUE (see docs/emulators.md)")
        pairs.append((key, value))
    return pairs


@click.command("emulate")
@click.option(
    "--target",
    type=click.Choice(["python", "avr"]),
    default="python",
    show_default=True,
    help="python: the simulated device; avr: the firmware on simavr",
)
@click.option(
    "--tcp",
    "tcp_port",
    type=click.IntRange(0, 65535),
    default=None,
    help="serve on this TCP port of 127.0.0.1 (0 = any free port; the default)",
)
@click.option("--pty", is_flag=True, help="serve on a pseudo-terminal instead of TCP")
@click.option(
    "--name",
    default="default",
    show_default=True,
    help="robot name: selects the state file emu-NAME.json",
)
@click.option("--board", type=click.Choice(["uno", "nano", "mega"]), default=None)
@click.option("--state", default=None, help="state file (python) or EEPROM file (avr)")
@click.option("--mismatch", type=float, default=None, help="gain mismatch: left 1+m, right 1-m")
@click.option("--seed", type=int, default=None, help="seed of the line noise")
@click.option("--gain", type=float, default=None, help="motor gain, rad/s per unit duty")
@click.option("--tau", type=float, default=None, help="motor time constant, s")
@click.option("--deadband", type=float, default=None, help="motor dead band, duty")
@click.option("--friction", type=float, default=None, help="Coulomb friction, rad/s")
@click.option(
    "--block",
    type=click.Choice(["left", "right", "both"]),
    default=None,
    help="block a wheel (stall) from --block-at on",
)
@click.option("--block-at", type=float, default=None, help="time of the block, s")
@click.option(
    "--world",
    type=click.Path(dir_okay=False),
    default=None,
    help="world file: the true robot and floor under the emulator (docs/emulators.md)",
)
@click.option(
    "--truth",
    type=click.Path(dir_okay=False),
    default=None,
    help="write the true pose and wheel slip at every control tick of each run to this CSV",
)
@click.option(
    "-o",
    "--option",
    "extra",
    multiple=True,
    metavar="KEY=VALUE",
    help="any emu:// option (docs/emulators.md), repeatable",
)
@click.option(
    "--firmware",
    type=click.Path(dir_okay=False),
    default=None,
    help="avr: firmware ELF (default: $UKTOOL_AVR_ELF, else the packaged Uno image, else the "
    "checkout's firmware/build/uno/firmware.elf)",
)
def command(
    target: str,
    tcp_port: int | None,
    pty: bool,
    name: str,
    firmware: str | None,
    extra: tuple[str, ...],
    **flags: object,
) -> None:
    """Serve an emulated robot: prints socket://127.0.0.1:PORT or the pty path, then runs."""
    from uktool.errors import UsageError
    from uktool.sim.options import options_from_pairs

    if pty and tcp_port is not None:
        raise UsageError("choose --tcp PORT or --pty, not both")
    opts = options_from_pairs(_pairs(flags, extra), name=name, source="uktool emulate")
    if target == "python":
        _serve_python(opts, tcp_port or 0, pty)
    else:
        _serve_avr(opts, tcp_port or 0, pty, firmware)


# Install SIGINT/SIGTERM handlers that ask the serving loop to stop; returns the flag reader.
def _stop_flag():
    import signal

    stop = {"now": False}

    def handler(signum, frame) -> None:
        stop["now"] = True

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return lambda: stop["now"]


# Lock an emulator's state or EEPROM file for this process; a held one is a one-line DeviceError.
def _lock_or_busy(path: Path | None, port: str) -> LockFile | None:
    from uktool.errors import DeviceError
    from uktool.holders import PortBusy
    from uktool.sim.state import lock_state

    try:  # no other process may power this robot up while it is served
        return lock_state(path, port)
    except PortBusy as exc:
        raise DeviceError(str(exc)) from None


# Give up a lock _lock_or_busy took (None: an in-memory state, nothing to release).
def _release(lock: LockFile | None) -> None:
    if lock is not None:
        lock.release()


# The lock's descriptor for a child to inherit (none without a lock).
def _lock_fds(lock: LockFile | None) -> tuple[int, ...]:
    fd = lock.fileno() if lock is not None else None
    return () if fd is None else (fd,)


# Serve the Python simulated device in real time until a signal arrives.
def _serve_python(opts, tcp_port: int, pty: bool) -> None:
    from uktool.sim.emulator import SimDevice
    from uktool.sim.server import PtyEndpoint, TcpEndpoint, serve
    from uktool.sim.state import resolve_state_path

    path = resolve_state_path(opts.name, opts.state)
    lock = _lock_or_busy(path, f"emu://{opts.name}")
    endpoint = PtyEndpoint() if pty else TcpEndpoint(tcp_port)
    device = SimDevice(opts, path)
    click.echo(endpoint.url)
    click.echo(
        f"uktool: Python emulator ({opts.board}, state {path or 'in memory'}) on "
        f"{endpoint.url}; Ctrl-C to stop",
        err=True,
    )
    try:
        serve(device, endpoint, _stop_flag())
    finally:
        _release(lock)


# Start the simavr virtual robot with the same plant and wait for a signal.
def _serve_avr(opts, tcp_port: int, pty: bool, firmware: str | None) -> None:
    import time

    from uktool.errors import UkError, UsageError
    from uktool.sim.avr import AvrRobot, default_firmware, tools_missing
    from uktool.sim.state import default_state_path

    why = tools_missing()
    if why:
        raise UkError(f"emulate --target avr: {why}")
    elf = Path(firmware) if firmware else default_firmware()
    if elf is None:
        raise UsageError(
            "emulate --target avr: no firmware ELF (this checkout has not built one): "
            "`make -C firmware uno`, or pass --firmware ELF"
        )
    eeprom = (
        Path(opts.state)
        if opts.state
        else default_state_path(opts.name).with_name(f"emu-avr-{opts.name}.eeprom")
    )
    eeprom.parent.mkdir(parents=True, exist_ok=True)
    lock = _lock_or_busy(eeprom, f"EEPROM {eeprom}")
    robot = AvrRobot(
        elf,
        plant=opts.plant,
        eeprom_path=eeprom,
        pty=pty,
        tcp_port=tcp_port,
        realtime=opts.realtime,
        world=Path(opts.world) if opts.world else None,
        world_truth_path=Path(opts.truth) if opts.truth else None,
        inherit_fds=_lock_fds(lock),  # uk_sim holds the EEPROM's lock too, should we be killed
    )
    try:
        url = robot.start()
    except BaseException:
        _release(lock)
        raise
    click.echo(url)
    click.echo(
        f"uktool: simavr robot ({elf.name}, EEPROM {eeprom}) on {url}; Ctrl-C to stop", err=True
    )
    should_stop = _stop_flag()
    try:
        while not should_stop() and robot.running:
            time.sleep(0.05)
    finally:
        robot.stop()
        _release(lock)
