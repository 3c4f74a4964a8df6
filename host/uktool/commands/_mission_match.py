"""The check `report` and `export` make before they compare a run log with a mission."""

from __future__ import annotations

from pathlib import Path

from uktool.device.runlog import RunHeader
from uktool.mission.model import Mission
from uktool.planning.motion import Profile


# Refuse a mission that is not the one the log ran (its table CRC, compiled as `upload` and
# `run --mission` do, or its SHA-256 differs from the log's); with `force`, the warning to carry.
def check_mission(
    header: RunHeader,
    mission: Mission,
    profile: Profile,
    mission_path: Path,
    run_log: Path,
    force: bool,
) -> tuple[str, ...]:
    from uktool.device.upload import prepare_mission
    from uktool.errors import InputError
    from uktool.report.provenance import mismatch_text, mismatch_warning, mission_mismatches

    table = prepare_mission(mission, str(mission_path), profile)
    found = mission_mismatches(header, table.crc32, mission.sha256)
    if not found:
        return ()
    if not force:
        raise InputError(
            str(mission_path),
            "",
            f"is not the mission of {run_log}: {mismatch_text(found)}; give the mission that "
            "was run, or --force to compare anyway",
        )
    return (mismatch_warning(found, str(mission_path), str(run_log)),)
