"""The `uktool` command line: a click group whose commands live in uktool.commands."""

from __future__ import annotations

import importlib
import pkgutil
import signal
import sys

import click

from uktool import __version__, commands, progress
from uktool.errors import EstopRequested, UkError


# Build the command group from every module in uktool.commands that defines `command`.
def _build_group() -> click.Group:
    group = click.Group(
        name="uktool",
        help="Plan constrained motion, compile it, and run it on a differential-drive robot.",
    )
    group = click.version_option(__version__, prog_name="uktool")(group)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        cmd = getattr(module, "command", None)
        if isinstance(cmd, click.Command):
            group.add_command(cmd)
    return group


cli = _build_group()
# A file or directory given on the command line that the OS refuses: bad input (exit 2), one line.
PATH_ERRORS = (
    FileNotFoundError,
    NotADirectoryError,
    IsADirectoryError,
    PermissionError,
    FileExistsError,
)


# Run the CLI, turning uktool's own errors into one line on stderr and an exit status.
# Long steps show their progress on stderr (uktool.progress) while a command runs.
def main(argv: list[str] | None = None) -> None:
    shown = progress.StderrProgress(sys.stderr)
    previous = progress.install(shown)
    usr1 = _on_estop_request()
    try:
        cli.main(args=argv, prog_name="uktool", standalone_mode=False)
    except EstopRequested:
        shown.finish()
        click.echo("uktool: ESTOP asked for by `uktool estop`: sent ESTOP, motors off", err=True)
        sys.exit(130)
    except UkError as exc:
        shown.finish()
        click.echo(f"uktool: {exc}", err=True)
        sys.exit(exc.exit_code)
    except PATH_ERRORS as exc:
        if exc.filename is None:
            raise
        shown.finish()  # an output path that cannot be made (`--log dir/x.csv` with no dir)
        click.echo(f"uktool: {exc.filename}: {exc.strerror or exc}", err=True)
        sys.exit(2)
    except click.exceptions.Abort:
        click.echo("uktool: aborted", err=True)
        sys.exit(130)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    finally:
        shown.finish()
        progress.install(previous)
        if usr1 is not None:
            signal.signal(signal.SIGUSR1, usr1)


# SIGUSR1 (sent by `uktool estop` when this process holds the port) raises EstopRequested in the
# main thread, so the open Device sends ESTOP as it closes; returns the handler it replaced (None
# where there is no SIGUSR1 or this is not the main thread).
def _on_estop_request():
    def raise_estop(signum, frame):
        raise EstopRequested()

    sig = getattr(signal, "SIGUSR1", None)
    try:
        return signal.signal(sig, raise_estop) if sig is not None else None
    except ValueError:  # not the main thread
        return None
