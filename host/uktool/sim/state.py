"""The simulated device's EEPROM: its stored table and parameters, kept in a small JSON file.

`uktool upload … --port emu://` and a later `uktool run --port emu://` are two processes; the
stored table and the parameters survive between them the way they survive a power cycle on the
robot. The file lives at `$XDG_CACHE_HOME/uktool/emu-<name>.json` (or `~/.cache/uktool/...`),
`$UKTOOL_EMU_STATE` replaces that path, and the URL option `?state=PATH` replaces both; the value
`none` keeps the state in memory only. Writes are atomic (temporary file + rename), so a reader
never sees half a file.

A file that is valid JSON of this format but whose table fails its CRC-32 or whose parameters are
out of range is treated as the firmware treats corrupt EEPROM: the part is discarded and the device
boots with the TABLE_CORRUPT / PARAMS_CORRUPT fault bit. The ESTOP latch (`estop_latched`) reads as
the firmware's does: absent (an older file, a new board) or `false` is released, `true` and any
other value (a damaged field) is latched, the safe reading. A file that is not a state file at
all is refused with an InputError, so a mistyped `state=` never overwrites someone's data.

One process at a time powers a robot up from a state file: it holds PATH.lock (an flock, with
its PID and command line in the file; uktool.holders.LockFile), and a second one is refused with
"emu://… is busy (used by PID 1234 `uktool run …`)"; handles opened within the holding process
share its lock. A dead process's lock is taken over.
"""

from __future__ import annotations

import json
import os
import tempfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from uktool.errors import InputError
from uktool.holders import LockFile

FORMAT = "uktool-emulator-state"
VERSION = 1
MEMORY = "none"  # the state= value that disables persistence


@dataclass
class StoredState:
    """What the EEPROM holds: the committed table (or None) and the parameter values by name."""

    table: bytes | None = None
    params: dict[str, int] = field(default_factory=dict)
    estop_latched: bool = False


@dataclass(frozen=True)
class LoadedState:
    """A state read at boot, with the corruption found while reading it."""

    state: StoredState
    table_corrupt: bool = False
    params_corrupt: bool = False


# Where the state of the emulator called `name` lives unless an option says otherwise.
def default_state_path(name: str) -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "uktool" / f"emu-{name or 'default'}.json"


# Resolve the state location: explicit option, else $UKTOOL_EMU_STATE, else the cache file.
def resolve_state_path(name: str, option: str | None) -> Path | None:
    choice = option if option else os.environ.get("UKTOOL_EMU_STATE")
    if choice:
        return None if choice.lower() == MEMORY else Path(choice).expanduser()
    return default_state_path(name)


# Take the state's lock for this process (PortBusy names the holder); None for an in-memory state.
def lock_state(path: Path | None, port: str) -> LockFile | None:
    if path is None:
        return None
    return LockFile(path.with_name(path.name + ".lock"), port).acquire()


# Read the state file at `path`; a missing file is an empty EEPROM (no table, default params).
def load_state(path: Path | None, param_ranges: dict[str, tuple[int, int]]) -> LoadedState:
    if path is None or not path.exists():
        return LoadedState(StoredState())
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(str(path), "", f"not a uktool emulator state file ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise InputError(
            str(path),
            "format",
            f"expected {FORMAT!r}, got {_peek(doc)!r}; choose another ?state= file",
        )
    if doc.get("version") != VERSION:
        raise InputError(str(path), "version", f"expected {VERSION}, got {doc.get('version')!r}")
    table, table_bad = _read_table(doc)
    params, params_bad = _read_params(doc.get("params"), param_ranges)
    latched = doc.get("estop_latched", False) is not False  # damaged: latched
    return LoadedState(StoredState(table, params, latched), table_bad, params_bad)


# The `format` value of a parsed document, for the error message.
def _peek(doc: object) -> object:
    return doc.get("format") if isinstance(doc, dict) else type(doc).__name__


# The stored table if its hex decodes and its recorded CRC-32 matches; else (None, corrupt?).
def _read_table(doc: dict) -> tuple[bytes | None, bool]:
    text = doc.get("table_hex")
    if text is None:
        return None, False
    try:
        table = bytes.fromhex(text)
    except (TypeError, ValueError):
        return None, True
    if not table or doc.get("table_crc32") != zlib.crc32(table):
        return None, True
    return table, False


# Parameter values if every one is an int within its range; else ({}, corrupt?).
def _read_params(raw: object, ranges: dict[str, tuple[int, int]]) -> tuple[dict[str, int], bool]:
    if raw is None:
        return {}, False
    if not isinstance(raw, dict):
        return {}, True
    out: dict[str, int] = {}
    for name, value in raw.items():
        lo_hi = ranges.get(name)
        if lo_hi is None or isinstance(value, bool) or not isinstance(value, int):
            return {}, True
        if not lo_hi[0] <= value <= lo_hi[1]:
            return {}, True
        out[name] = value
    return out, False


# Write the state atomically: a temporary file in the same directory, fsync, then rename.
def save_state(path: Path | None, state: StoredState) -> None:
    if path is None:
        return
    doc = {
        "format": FORMAT,
        "version": VERSION,
        "table_hex": state.table.hex() if state.table is not None else None,
        "table_crc32": zlib.crc32(state.table) if state.table is not None else None,
        "params": dict(sorted(state.params.items())),
        "estop_latched": state.estop_latched,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(doc, fh, indent=1)
            fh.write("\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
