"""Reading a mission's YAML sources, and showing their values in error messages."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from uktool.errors import InputError


# A value as it appears in messages.
def show(value: Any) -> str:
    return "nothing" if value is None else repr(value) if isinstance(value, str) else str(value)


# Read a YAML file; errors name the file (and the line of a syntax error).
def read_yaml(path: Path, source: str) -> Any:
    import yaml

    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(source, "", f"cannot read the file ({exc.strerror})") from None
    try:
        return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark else ""
        problem = getattr(exc, "problem", None) or "invalid YAML"
        raise InputError(source, "", f"{where}{problem}") from None
