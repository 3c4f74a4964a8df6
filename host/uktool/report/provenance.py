"""Whether a run log and a mission belong together: the table CRC and the mission's SHA-256.

A run log's header records the CRC32 of the table that ran and the SHA-256 of the mission file it
was compiled from (uktool.device.runlog); `uktool report` compiles the mission it is given and
refuses a pair whose values differ (`--force` compares anyway, with `mismatch_warning` on the
report). Pure: the caller compiles the mission and reads both files.
"""

from __future__ import annotations

from dataclasses import dataclass

from uktool.device.runlog import RunHeader


@dataclass(frozen=True)
class Mismatch:
    """One value the mission and the run log disagree on."""

    what: str  # "table CRC" or "mission SHA-256"
    mission: str  # the value from the mission given to the report
    log: str  # the value recorded in the run log


# The values in which a compiled mission differs from what the log recorded. The SHA-256 is
# compared only when the log has one of a mission file (a run of a .ukt table records the
# table file's hash; a run without --mission records none): then the table CRC alone decides.
def mission_mismatches(header: RunHeader, table_crc32: int, mission_sha256: str) -> list[Mismatch]:
    found = []
    if table_crc32 != header.table_crc32:
        found.append(Mismatch("table CRC", f"0x{table_crc32:08x}", f"0x{header.table_crc32:08x}"))
    logged = header.mission_sha256
    of_table = (header.mission or "").lower().endswith(".ukt")
    if logged and not of_table and logged != mission_sha256:
        found.append(Mismatch("mission SHA-256", mission_sha256, logged))
    return found


# "table CRC 0x… (mission) != 0x… (log), …": every value that differs, one line.
def mismatch_text(found: list[Mismatch]) -> str:
    return ", ".join(f"{m.what} {m.mission} (mission) != {m.log} (log)" for m in found)


# The warning a forced report carries.
def mismatch_warning(found: list[Mismatch], mission_file: str, log_file: str) -> str:
    return (
        f"{mission_file} is not the mission of {log_file}: {mismatch_text(found)}; compared "
        "anyway (--force), so these errors may measure the run against the wrong plan"
    )
