"""The robot file: what `uktool calibrate --out robot.yaml` writes and a mission's `include:` reads.

    robot:        counts_per_rev (and wheel_radius, track_width when given)
    controller:   kp, ki, kx, ff_left, ff_right, deadband_left, deadband_right, polarity
    calibration:  what was identified, per wheel and direction, and the gain rule (informative;
                  a mission's `include:` reads only robot and controller)

Both directions are here: `read_robot_file` (checked, errors name the file) and
`write_robot_file` (atomic, with a comment saying how to include it).
"""

from __future__ import annotations

from pathlib import Path

from uktool.errors import InputError
from uktool.mission.source import read_yaml, show

INCLUDED_SECTIONS = ("robot", "controller")  # what an include contributes
SECTIONS = (*INCLUDED_SECTIONS, "calibration")  # what a robot file may hold
ROBOT_KEYS = (
    "track_width",
    "wheel_radius",
    "counts_per_rev",
    "max_wheel_speed",
    "max_wheel_accel",
    "masses",
    "inertias",
    "wheel1",
    "mass",
    "inertia",
    "wheel_inertia",
)


# One included robot file (a `uktool calibrate --out` file): its robot and controller maps.
def read_robot_file(path: Path, source: str) -> dict[str, dict]:
    from uktool.wire.params import controller_to_raw

    data = read_yaml(path, source)
    if not isinstance(data, dict):
        raise InputError(source, "", f"a robot profile must be a mapping, got {show(data)}")
    out: dict[str, dict] = {}
    for key, value in data.items():
        if key not in SECTIONS:
            raise InputError(source, str(key), f"a robot profile holds only {', '.join(SECTIONS)}")
        if key in INCLUDED_SECTIONS:
            if not isinstance(value, dict):
                raise InputError(source, key, f"must be a mapping, got {show(value)}")
            out[key] = value
    for key in out.get("robot", {}):
        if key not in ROBOT_KEYS:
            raise InputError(
                source,
                f"robot.{key}",
                f"not a robot field a profile may set (known: {', '.join(ROBOT_KEYS)})",
            )
    controller_to_raw(out.get("controller", {}), source)  # names and ranges, naming this file
    return out


# Write a robot file document (through a temporary file and a rename).
def write_robot_file(path: Path, doc: dict) -> None:
    import yaml

    head = (
        "# Robot profile written by `uktool calibrate`. Include it in a mission with\n"
        f"#   include: {path.name}\n"
        "# The mission's own robot and controller values override these.\n"
    )
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(head + yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    tmp.replace(path)
