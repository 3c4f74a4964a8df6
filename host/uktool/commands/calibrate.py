"""`uktool calibrate`: identify the motors on blocks, suggest gains, write a robot file."""

from __future__ import annotations

import json

import click

from uktool.commands._device_opts import port_option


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


@click.command("calibrate")
@port_option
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
def command(
    port: str | None,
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
    up first and restored afterwards (unless --push), also on errors and Ctrl-C."""
    from pathlib import Path

    from uktool.calibrate.document import robot_document
    from uktool.calibrate.procedure import Options, calibrate, summary
    from uktool.calibrate.session import CalibrationSession
    from uktool.device.session import Device
    from uktool.mission.robot import write_robot_file
    from uktool.wire.params import controller_to_raw

    ui = _TerminalUi(assume_yes, as_json)
    with Device.open(port) as dev:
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
