"""`uktool calibrate`: identify the motors on blocks, suggest gains, write a robot file."""

from __future__ import annotations

import json
from pathlib import Path

import click

from uktool.commands._device_opts import device_options


# Refuse an --out whose directory cannot take it before the robot moves: a measurement of
# minutes is not lost to a typo at its end.
def check_writable(path: Path) -> None:
    import os

    from uktool.errors import UsageError

    folder = path.parent
    if not folder.is_dir():
        raise UsageError(f"--out {path}: {folder} is not a directory (nothing was measured)")
    if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise UsageError(f"--out {path}: cannot write there (nothing was measured)")


class _TerminalUi:
    """The person at the robot, through prompts on the terminal (or fixed answers with --yes)."""

    def __init__(self, assume_yes: bool, quiet: bool):
        self.assume_yes, self.quiet = assume_yes, quiet
        self.counting = False  # a live counts line is open on stderr

    # Print a line unless --json.
    def say(self, text: str) -> None:
        if self.counting:
            click.echo(err=True)
            self.counting = False
        if not self.quiet:
            click.echo(text)

    # Ask whether a wheel turned forward (assumed so with --yes).
    def turned_forward(self, wheel: str) -> bool:
        if self.assume_yes:
            return True
        return click.confirm(
            f"Did the {wheel.upper()} wheel turn forward (the way that drives the robot ahead)?",
            default=True,
            err=True,
        )

    # Wait until the person has turned the wheel and pressed Enter.
    def wait_turns(self, wheel: str, turns: int) -> None:
        click.echo(
            f"Mark the {wheel.upper()} tyre, turn the wheel forward by hand exactly "
            f"{turns} turn(s), then press Enter.",
            err=True,
        )
        if not self.assume_yes:
            input()

    # Live counts while turning.
    def show_counts(self, left: int, right: int) -> None:
        if not self.quiet:
            click.echo(f"\r  counts: left {left:+7d}  right {right:+7d}", nl=False, err=True)
            self.counting = True


@click.group("calibrate", invoke_without_command=True)
@device_options
@click.option(
    "--out",
    "out_path",
    type=click.Path(dir_okay=False),
    help="Write the robot profile YAML here (missions include it).",
)
@click.option(
    "--push",
    is_flag=True,
    help="Keep the identified ff, dead band, gains and polarity on the device.",
)
@click.option(
    "--turns",
    type=click.IntRange(1, 100),
    default=None,
    help="Measure counts per revolution: you turn each wheel this many times by hand.",
)
@click.option(
    "--wheel-radius",
    "wheel_radius_m",
    type=click.FloatRange(min=0, min_open=True),
    help="Wheel radius in m, written to the profile.",
)
@click.option(
    "--track-width",
    "track_width_m",
    type=click.FloatRange(min=0, min_open=True),
    help="Distance between the wheels in m, written to the profile.",
)
@click.option(
    "--closed-loop-ms",
    type=click.FloatRange(min=0, min_open=True),
    help="Closed-loop time constant for the suggested gains (default: the motor's).",
)
@click.option(
    "--hold-ticks",
    type=click.IntRange(5, 1000),
    default=None,
    help="Ticks per sweep level (default: four motor time constants).",
)
@click.option(
    "--backup",
    "backup_path",
    type=click.Path(dir_okay=False),
    default="params-backup.json",
    show_default=True,
    help="Parameter backup written before anything changes (uktool config restore).",
)
@click.option(
    "--yes",
    "-y",
    "assume_yes",
    is_flag=True,
    help="Do not ask: assume the wheels turned forward (and no hand turning waits).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the profile as one JSON object.")
@click.pass_context
def command(
    ctx: click.Context,
    port: str | None,
    baud: int,
    out_path: str | None,
    push: bool,
    turns: int | None,
    wheel_radius_m: float | None,
    track_width_m: float | None,
    closed_loop_ms: float | None,
    hold_ticks: int | None,
    backup_path: str,
    assume_yes: bool,
    as_json: bool,
) -> None:
    """Calibrate the robot ON BLOCKS (wheels off the ground): encoder directions, counts per
    revolution, a PWM sweep per wheel and direction, a step response and coast-downs; fit gain,
    dead band, friction and time constant; suggest PI gains. The device's parameters are backed
    up first and restored afterwards (unless --push), also on errors and Ctrl-C.

    `uktool calibrate odometry` measures the wheel radii and track on the floor instead."""
    if ctx.invoked_subcommand is not None:
        return
    from uktool.calibrate.document import robot_document
    from uktool.calibrate.procedure import Options, calibrate, summary
    from uktool.calibrate.session import CalibrationSession
    from uktool.device.session import Device
    from uktool.mission.robot import write_robot_file
    from uktool.wire.params import controller_to_raw

    if out_path:
        check_writable(Path(out_path))
    ui = _TerminalUi(assume_yes, as_json)
    with Device.open(port, baud=baud) as dev:
        assert dev.info is not None
        lam = (
            closed_loop_ms / 1000 / (dev.info.control_period_us * 1e-6) if closed_loop_ms else None
        )
        opts = Options(turns=turns, hold_ticks=hold_ticks, lam_ticks=lam)
        with CalibrationSession(dev, Path(backup_path)) as session:
            ui.say(f"parameters backed up to {backup_path}")
            cal = calibrate(session, ui, opts)
            doc = robot_document(cal, wheel_radius_m, track_width_m, dev.port)
            if push:
                raw = controller_to_raw(doc["controller"], "calibration")
                raw["counts_per_rev"] = cal.counts_per_rev
                session.push(raw)
    for w in cal.wheels.values():
        ui.say(summary(w))
    assert cal.gains is not None
    ui.say(
        f"gains: kp {cal.gains.kp:.3f}, ki {cal.gains.ki:.3f}, kx {cal.gains.kx:.3f} "
        f"({cal.gains.rule})"
    )
    if out_path:
        write_robot_file(Path(out_path), doc)
        ui.say(f"profile written to {out_path}")
    ui.say(
        "controller values written to the device"
        if push
        else "device parameters restored (use --push to keep the calibrated values)"
    )
    if as_json:
        click.echo(json.dumps(doc))


class _FloorUi:
    """The person at the floor marks: ready before each run, the end position after it."""

    def __init__(self, assume_yes: bool, quiet: bool):
        self.assume_yes, self.quiet = assume_yes, quiet

    # Print a line unless --json.
    def say(self, text: str) -> None:
        if not self.quiet:
            click.echo(text)

    # Wait for the robot to be on the start mark (no wait with --yes).
    def ready(self, name: str, total: int, index: int) -> None:
        self.say(f"run {index} of {total}: {_describe(name)}")
        if not self.assume_yes:
            click.prompt(
                "  place the robot on the start mark, facing along +x, then press Enter",
                default="",
                show_default=False,
                err=True,
            )

    # Ask for a run's end position until it parses (the message says what was wrong).
    def typed_end(self, name: str, parse):
        from uktool.errors import InputError

        while True:
            text = click.prompt(
                f"  {name}: where did the centre of the axle stop? x y in mm "
                "(x forward from the mark, y to the left; optionally the heading in degrees)",
                err=True,
            )
            try:
                return parse(text)
            except InputError as exc:
                click.echo(f"  {exc}", err=True)


# "square, clockwise" and the like for a run name.
def _describe(name: str) -> str:
    kind = name.split("-")[0]
    return {"cw": "square, turning right", "ccw": "square, turning left"}.get(kind, "straight")


@command.command("odometry")
@click.argument("mission_path", metavar="MISSION", type=click.Path(exists=True, dir_okay=False))
@device_options
@click.option(
    "--out",
    "out_path",
    type=click.Path(dir_okay=False),
    required=True,
    help="The robot file to write the effective radii and track to (updated in place "
    "when it exists: its other sections are kept).",
)
@click.option(
    "--side",
    "side_m",
    type=float,
    default=1.0,
    show_default=True,
    help="Side of the squares, m (0.5..4).",
)
@click.option(
    "--runs", type=int, default=5, show_default=True, help="Squares in each direction (1..20)."
)
@click.option(
    "--straight",
    "straight_m",
    type=float,
    default=1.0,
    show_default=True,
    help="Length of the straight run that gives the scale, m.",
)
@click.option(
    "--truth",
    "truth_path",
    type=click.Path(dir_okay=False),
    help="Read each run's end from this truth CSV (what an emulator on a world or the "
    "overhead camera writes) instead of asking.",
)
@click.option(
    "--measured",
    "measured_path",
    type=click.Path(exists=True, dir_okay=False),
    help="The runs were driven before: read every end from this YAML file (unit, cw, "
    "ccw, straight) and drive nothing.",
)
@click.option(
    "--tables",
    "tables_dir",
    type=click.Path(file_okay=False),
    help="Also write the runs' tables here (cw.ukt, ccw.ukt, straight.ukt).",
)
@click.option(
    "--logs",
    "logs_dir",
    type=click.Path(file_okay=False),
    help="Write each run's log here (NAME.csv).",
)
@click.option(
    "--yes",
    "-y",
    "assume_yes",
    is_flag=True,
    help="Do not wait for the robot to be placed before each run.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the fit as one JSON object.")
def odometry(
    mission_path: str,
    port: str | None,
    baud: int,
    out_path: str,
    side_m: float,
    runs: int,
    straight_m: float,
    truth_path: str | None,
    measured_path: str | None,
    tables_dir: str | None,
    logs_dir: str | None,
    assume_yes: bool,
    as_json: bool,
) -> None:
    """UMBmark on the floor: squares of side L driven clockwise and counter-clockwise, RUNS
    times each, and a straight, all with the robot's current geometry (the mission's robot).
    From where each run ended, fit the wheels' effective radii and the effective track, and
    write them to the robot file that missions include. Nothing is written when the
    measurements do not hold together."""
    from uktool.calibrate.procedure_odometry import Request, calibrate_odometry

    check_writable(Path(out_path))
    ui = _FloorUi(assume_yes, as_json)
    request = Request(
        Path(mission_path),
        port,
        Path(out_path),
        side_m,
        runs,
        straight_m,
        Path(truth_path) if truth_path else None,
        Path(measured_path) if measured_path else None,
        Path(tables_dir) if tables_dir else None,
        Path(logs_dir) if logs_dir else None,
        baud,
    )
    result = calibrate_odometry(request, ui)
    if as_json:
        click.echo(json.dumps(result))
