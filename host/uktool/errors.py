"""Error types that the command line turns into one clear line and an exit status."""

from __future__ import annotations


class UkError(Exception):
    """Base of every error uktool reports to a user (exit status 1 unless stated)."""

    exit_code = 1


FIELD_LIMIT = 200  # longest field name an InputError prints (a YAML key can be any text)
PROBLEM_LIMIT = 500  # longest problem text (callers show values in excerpts of 200 characters)


# Text cut to at most `limit` characters, ending in "…" when cut.
def _bounded(text: str, limit: int) -> str:
    return text if len(text) <= limit else text[: limit - 1] + "…"


class InputError(UkError):
    """Bad input from a file: names the file, the field path and the value (exit status 2).

    The field and the problem are cut to FIELD_LIMIT and PROBLEM_LIMIT characters: whatever a
    file holds, the message stays one short line.
    """

    exit_code = 2

    def __init__(self, source: str, field: str, problem: str):
        field, problem = _bounded(field, FIELD_LIMIT), _bounded(problem, PROBLEM_LIMIT)
        self.source = source
        self.field = field
        self.problem = problem
        super().__init__(f"{source}: {field}: {problem}" if field else f"{source}: {problem}")


class UsageError(UkError):
    """A command-line argument that cannot be used (exit status 2)."""

    exit_code = 2


class DeviceError(UkError):
    """The device refused, faulted or could not be reached (exit status 3)."""

    exit_code = 3


class PortBusyError(DeviceError):
    """A port another process holds; `holder` (uktool.holders.Holder) names it where the OS can
    tell, else None."""

    def __init__(self, message: str, holder: object | None = None):
        super().__init__(message)
        self.holder = holder


class CheckFailed(UkError):
    """A check ran to its end and a fault it found remains, e.g. in the wiring (exit status 4)."""

    exit_code = 4


class Interrupted(UkError):
    """The person pressed Ctrl-C and the command stopped safely; says what the device holds
    (exit status 130, as for SIGINT)."""

    exit_code = 130


class EstopRequested(BaseException):
    """Another uktool asked this one (SIGUSR1, from `uktool estop`) to cut the motors now: raised
    in the main thread wherever it is, so that the open Device sends ESTOP on its way out. A
    BaseException, so no `except Exception` on the way swallows it."""
