"""Preparing an upload: a .ukt or a mission made into a checked table, checked against a device.

Commands call these functions; all device I/O goes through uktool.device.session.Device.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from uktool.device.capacity import Capacity
from uktool.device.session import Device
from uktool.errors import DeviceError, InputError
from uktool.mission.model import fill_wheel_radii
from uktool.wire.crc import table_crc32

if TYPE_CHECKING:
    from uktool.mission.model import Mission
    from uktool.planning.motion import Profile


@dataclass(frozen=True)
class PreparedTable:
    """A checked table ready to upload, and where it came from."""

    data: bytes
    source: str  # the file given on the command line
    mission: Mission | None  # the Mission when compiled from one
    period_us: int
    counts_per_rev: int
    wheel_radius_m: float
    track_width_m: float
    device_params: dict[str, int]  # raw parameter values to set before running
    source_sha256: str | None = None  # of the file's bytes, from the one read that prepared it
    profile: Profile | None = None  # the plan a mission's table was compiled from
    wheel_radius_left_m: float = 0.0  # each wheel's effective radius (0: wheel_radius_m)
    wheel_radius_right_m: float = 0.0
    note: str | None = None  # one line to tell the user (a file converted to today's format)

    def __post_init__(self) -> None:
        fill_wheel_radii(self)

    @property
    def crc32(self) -> int:
        """CRC-32 of the table (what the device reports once it holds it)."""
        return table_crc32(self.data)


# Read a .ukt or plan and compile a mission into a table; nothing touches a device here.
def prepare_table(
    path: str | Path, tolerance_mmps: float | None = None, capacity_bytes: int | None = None
) -> PreparedTable:
    path = Path(path)
    if path.suffix == ".ukt":
        from uktool.trajectory.files import read_table_file
        from uktool.trajectory.format import FORMAT_VERSION, encode_table

        table, data = read_table_file(path)
        sha = hashlib.sha256(data).hexdigest()
        note = None
        if data[4] != FORMAT_VERSION:  # a version 1 or 2 file: the same table in version 3
            old = len(data)
            try:
                data = encode_table(table)
            except ValueError as exc:  # a version 2 payload outside version 3's int32
                raise InputError(
                    str(path),
                    "table",
                    f"format {data[4]} table cannot be sent as format "
                    f"{FORMAT_VERSION} ({exc}): compile its mission again",
                ) from None
            note = (
                f"{path} is format {table.layout.version if table.layout else '?'}: sending the "
                f"same table as format {FORMAT_VERSION} ({old} -> {len(data)} bytes, CRC "
                f"0x{table_crc32(data):08x})"
            )
        h = table.header
        left, right = h.wheel_radius_left_um * 1e-6, h.wheel_radius_right_um * 1e-6
        return PreparedTable(
            data,
            str(path),
            None,
            h.period_us,
            h.counts_per_rev,
            (left + right) / 2,
            h.track_width_um * 1e-6,
            {},
            sha,
            wheel_radius_left_m=left,
            wheel_radius_right_m=right,
            note=note,
        )
    from uktool.mission.load import load_mission

    return prepare_mission(load_mission(path), str(path), None, tolerance_mmps, capacity_bytes)


# Compile a loaded mission (planning it unless its profile is given) into a table to upload.
def prepare_mission(
    m: Mission,
    path: str,
    profile: Profile | None = None,
    tolerance_mmps: float | None = None,
    capacity_bytes: int | None = None,
) -> PreparedTable:
    from uktool.planning.planner import plan
    from uktool.trajectory.compiler import CompileOptions, compile_profile, period_us_for

    params = device_params(m.controller, m.source)
    tolerance_mps = tolerance_mmps / 1000 if tolerance_mmps else m.table.tolerance_mps
    period_us = period_us_for(m.control.rate_hz, m.source)
    options = CompileOptions(
        period_us=period_us,
        tolerance_mps=tolerance_mps,
        capacity_bytes=capacity_bytes,
        source=m.source,
    )
    if profile is None:
        profile = plan(m)
    result = compile_profile(profile, options)
    r = m.robot
    params.setdefault("counts_per_rev", r.counts_per_rev)
    return PreparedTable(
        result.data,
        path,
        m,
        period_us,
        r.counts_per_rev,
        r.wheel_radius_m,
        r.track_width_m,
        params,
        m.sha256 or None,
        profile,
        r.wheel_radius_left_m,
        r.wheel_radius_right_m,
    )


# Mission `controller:` values (real units) as raw device parameter values, range-checked.
def device_params(controller: Mapping[str, float | None], source: str) -> dict[str, int]:
    from uktool.wire.params import controller_to_raw

    return controller_to_raw(controller, source)


# Check a prepared table's control period against the device's, and a .ukt's encoder resolution
# (a mission's is set with its parameters), before sending anything (a stored or streamed run).
def check_matches_device(prepared: PreparedTable, dev: Device) -> None:
    info = dev.info
    if info is not None and prepared.period_us != info.control_period_us:
        raise DeviceError(
            f"{prepared.source}: table is for a {prepared.period_us} µs control "
            f"period, {dev.port} runs at {info.control_period_us} µs; set "
            f"control.rate to {1e6 / info.control_period_us:g} Hz and recompile"
        )
    if prepared.mission is None:  # a .ukt: its encoder resolution must be the device's
        device_cpr = dev.param_get("counts_per_rev")
        if prepared.counts_per_rev != device_cpr:
            raise DeviceError(
                f"{prepared.source}: table is compiled for {prepared.counts_per_rev}"
                f" counts/rev, {dev.port} is set to {device_cpr}; recompile it, or "
                f"`uktool config set counts_per_rev {prepared.counts_per_rev}`"
            )


# Check a prepared table against what the device says it can take, before sending anything.
def check_fits(prepared: PreparedTable, dev: Device, tolerance_mmps: float | None) -> None:
    info = dev.info
    if info is None:
        return
    check_matches_device(prepared, dev)
    # the most the device takes: beside the stored table, or in its place (upload --replace)
    most = Capacity(info.table_capacity_bytes, dev.status().table_len).most_bytes
    if len(prepared.data) > most:
        if prepared.mission is not None:  # recompile (not replan) against it for the hint
            prepare_mission(
                prepared.mission, prepared.source, prepared.profile, tolerance_mmps, most
            )
        raise DeviceError(
            f"{prepared.source}: table of {len(prepared.data)} bytes exceeds "
            f"{dev.port}'s capacity of {most} bytes"
        )


# Set the parameters a table needs (encoder resolution, mission gains) where they differ.
def apply_params(dev: Device, params: dict[str, int]) -> dict[str, int]:
    changed = {}
    for name, value in params.items():
        if dev.param_get(name) != value:
            changed[name] = dev.param_set(name, value)
    return changed
