"""File I/O for tables: read a .ukt with clear errors, write one atomically."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from uktool.errors import InputError
from uktool.trajectory.format import Table, decode_table


# Read and decode a .ukt file; every problem is an InputError naming the file.
def read_table_file(path: str | Path) -> tuple[Table, bytes]:
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise InputError(str(path), "", f"cannot read: {exc.strerror or exc}") from None
    return decode_table(data, str(path)), data


# Write bytes to `path` via a temporary file in the same directory and an atomic rename.
def write_atomic(path: str | Path, data: bytes) -> Path:
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise InputError(str(path), "", f"cannot write: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise InputError(str(path), "", f"cannot write: {exc.strerror or exc}") from None
    return target
