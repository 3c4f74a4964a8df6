"""`uktool check`: the wiring check, wheels off the ground (uktool.calibrate.wiring_check)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from uktool.commands._device_opts import device_options


class _CheckUi:
    """The person at the robot: prompts on the terminal, or the answers given with --saw."""

    def __init__(self, saw: list[dict], fix: bool, assume_yes: bool, quiet: bool) -> None:
        self.rounds, self.fix, self.assume_yes, self.quiet = saw, fix, assume_yes, quiet
        self.asked = 0  # answers taken so far: two per round (the check, the re-check)

    # Print a line unless --json.
    def say(self, text: str) -> None:
        if not self.quiet:
            click.echo(text)

    # Which wheel turned while an output was pulsed: from --saw, else asked until it parses.
    def saw(self, output: str):
        from uktool.calibrate.wiring import SAW_CHOICES, parse_seen
        from uktool.errors import InputError

        self.asked += 1
        if self.rounds:
            return self.rounds[min((self.asked - 1) // 2, len(self.rounds) - 1)][output]
        while True:
            text = click.prompt(
                f"  which wheel turned, and which way first? [{'/'.join(SAW_CHOICES)}]", err=True
            )
            try:
                return parse_seen(text, "answer", output)
            except InputError as exc:
                click.echo(f"  {exc.problem}", err=True)

    # Whether to write the polarity fix: only with --fix, or when asked on a terminal.
    def confirm_fix(self, before: int, after: int) -> bool:
        if self.assume_yes:
            return self.fix
        if not (self.fix or (not self.rounds and sys.stdin.isatty())):
            return False
        return click.confirm(
            f"write polarity {after} (now {before}) after backing up the parameters?",
            default=False,
            err=True,
        )


@click.command("check")
@device_options
@click.option(
    "--saw",
    "saw_texts",
    multiple=True,
    metavar="left=WHEEL-WAY,right=WHEEL-WAY",
    help="What you saw during each output's pulse, without prompts: e.g. "
    "left=left-forward,right=right-back (WHEEL-WAY: left-forward, left-back, right-forward, "
    "right-back or none). With --fix, a second --saw answers for the check after the fix.",
)
@click.option("--fix", is_flag=True, help="Offer to write the polarity fix (asks unless --yes).")
@click.option("--yes", "-y", "assume_yes", is_flag=True, help="Do not ask: with --fix, write it.")
@click.option(
    "--backup",
    "backup_path",
    type=click.Path(dir_okay=False),
    default="params-backup.json",
    show_default=True,
    help="Parameter backup written before a fix (uktool config restore).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the result as one JSON object.")
def command(
    port: str | None,
    baud: int,
    saw_texts: tuple[str, ...],
    fix: bool,
    assume_yes: bool,
    backup_path: str,
    as_json: bool,
) -> None:
    """Check the wiring with the wheels OFF THE GROUND: each motor output in turn is pulsed
    forward and back at low PWM, ramped up until an encoder counts; you say which wheel turned
    and which way. Names each fault and its fix (the wires, and the polarity parameter where it
    can fix it), and with --fix writes that parameter and checks again. Exit status 0: wired
    right; 4: a fault remains."""
    from uktool.calibrate.wiring import parse_saw
    from uktool.calibrate.wiring_check import check_wiring, result_document
    from uktool.device.session import Device
    from uktool.errors import CheckFailed, UsageError

    saw = [parse_saw(text) for text in saw_texts]
    if saw and fix and len(saw) < 2:
        raise UsageError("--fix with --saw needs a second --saw: what you see after the fix")
    ui = _CheckUi(saw, fix, assume_yes, as_json)
    with Device.open(port, baud=baud) as dev:
        ui.say("wheels OFF THE GROUND: each motor turns briefly, one at a time, both ways")
        if not saw and not assume_yes:
            click.prompt("  press Enter when they are", default="", show_default=False, err=True)
        result = check_wiring(dev, ui, Path(backup_path))
    if as_json:
        click.echo(json.dumps(result_document(result)))
    if not result.ok:
        faults = (result.recheck or result.diagnosis).findings
        raise CheckFailed(
            f"{dev.port}: the wiring check found {len(faults)} fault(s): "
            f"{', '.join(f.fault for f in faults)}"
        )
