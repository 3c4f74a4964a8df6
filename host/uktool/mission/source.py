"""Reading a mission's YAML sources, and showing their values in error messages."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from uktool.errors import InputError


# A value as it appears in messages.
def show(value: Any) -> str:
    return "nothing" if value is None else repr(value) if isinstance(value, str) else str(value)


# The bytes of a file; errors name the file.
def read_bytes(path: Path, source: str) -> bytes:
    try:
        return path.read_bytes()
    except OSError as exc:
        raise InputError(source, "", f"cannot read the file ({exc.strerror})") from None


# Read a YAML file; errors name the file (and the line of a syntax error).
def read_yaml(path: Path, source: str) -> Any:
    return parse_yaml(read_bytes(path, source), source)


# Parse the bytes of a YAML document (UTF-8); errors name the file.
def parse_yaml(raw: bytes, source: str) -> Any:
    import yaml

    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(source, "", f"not UTF-8 text (byte {exc.start})") from None
    try:
        return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark else ""
        problem = getattr(exc, "problem", None) or "invalid YAML"
        raise InputError(source, "", f"{where}{problem}") from None
