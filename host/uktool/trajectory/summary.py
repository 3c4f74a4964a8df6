"""Figures of a table for people and for `--json`: sizes, segments, duration, errors, CRC."""

from __future__ import annotations

import math
import zlib

from uktool.trajectory.compiler import CompileResult
from uktool.trajectory.executor import replay
from uktool.trajectory.format import FORMAT_VERSION, Table, decode_table, encode_table

RAW_BYTES_PER_TICK = 8  # a naive table: two 32-bit rates per tick


# Fields every summary shares: size, segment counts, duration, CRC, header, layout; for a table
# of an older version, the size and CRC of the version 3 table an upload sends instead.
def table_fields(table: Table, data: bytes) -> dict:
    h = table.header
    layout = table.layout if table.layout is not None else decode_table(data).layout
    assert layout is not None
    codes = layout.codes
    out = {
        "size_bytes": len(data),
        "segments": len(table.left) + len(table.right),
        # per stream: the wheels', or with channels the mean's ("left") and the half-difference's
        "segments_per_wheel": {"left": len(table.left), "right": len(table.right)},
        "streams": list(h.stream_names),
        "duration_s": h.total_ticks * h.period_us * 1e-6,
        "total_ticks": h.total_ticks,
        "crc32": zlib.crc32(data[:-4]),
        "crc32_hex": f"0x{zlib.crc32(data[:-4]):08x}",
        "header": {
            "format_version": data[4],
            "header_bytes": layout.header_bytes,
            "k_ticks": codes.k_ticks if codes else None,
            "k_slope": codes.k_slope if codes else None,
            "k_curve": codes.k_curve if codes else None,
            "period_us": h.period_us,
            "counts_per_rev": h.counts_per_rev,
            "wheel_radius_um": h.wheel_radius_um,
            "right_radius_delta_um": h.right_radius_delta_um,
            "track_width_um": h.track_width_um,
            "total_ticks": h.total_ticks,
            "slope_shift": h.slope_shift,
            "curve_shift": h.curve_shift,
            "channels": h.channels,
        },
        "bits_per_wheel": {"left": layout.wheel_bits[0], "right": layout.wheel_bits[1]},
        "raw_100hz_equivalent_bytes": math.ceil(h.total_ticks * h.period_us / 10_000)
        * RAW_BYTES_PER_TICK,
    }
    if data[4] != FORMAT_VERSION:
        sent = encode_table(table)
        out["device_table"] = {
            "format_version": FORMAT_VERSION,
            "size_bytes": len(sent),
            "crc32": zlib.crc32(sent[:-4]),
            "crc32_hex": f"0x{zlib.crc32(sent[:-4]):08x}",
        }
    return out


# Summary of a compile: the table's fields plus its replay errors against the plan.
def compile_summary(result: CompileResult, tolerance_mps: float) -> dict:
    out = table_fields(result.table, result.data)
    out.update(
        {
            "tolerance_mmps": tolerance_mps * 1000,
            "max_rate_error_mmps": result.max_rate_error_mmps,
            "travel_error_counts": result.travel_error_counts,
            "segment_end_travel_error_counts": result.segment_end_travel_error_counts,
            "final_travel_error_counts": result.final_travel_error_counts,
        }
    )
    return out


# Summary of a table file alone: what the replay does, in counts and SI units.
def inspect_summary(table: Table, data: bytes) -> dict:
    out = table_fields(table, data)
    h = table.header
    run = replay(table)
    out["crc_ok"] = True
    out["max_rate_error_mmps"] = None  # no plan to compare with
    out["travel_error_counts"] = {"left": None, "right": None}
    out["wheels"] = {}
    for side in ("left", "right"):
        radius_um = h.wheel_radius_left_um if side == "left" else h.wheel_radius_right_um
        counts_to_m = 2 * math.pi * radius_um * 1e-6 / h.counts_per_rev
        per_tick_to_mps = counts_to_m / (h.period_us * 1e-6)
        rates = run[side]["rate_q16"]
        out["wheels"][side] = {
            "travel_counts": run[side]["position_q16"][-1] / 65536,
            "travel_m": run[side]["position_q16"][-1] / 65536 * counts_to_m,
            "speed_min_mps": min(rates) / 65536 * per_tick_to_mps,
            "speed_max_mps": max(rates) / 65536 * per_tick_to_mps,
        }
    out["segment_list"] = {
        side: [s.as_json() for s in table.wheel(side)] for side in ("left", "right")
    }
    return out


# "wheel radius 32.5 mm", or "wheel radii left 32.4, right 32.6 mm" when they differ.
def _radii_text(h: dict) -> str:
    left, delta = h["wheel_radius_um"], h.get("right_radius_delta_um", 0)
    if not delta:
        return f"wheel radius {left / 1000:g} mm"
    return f"wheel radii left {left / 1000:g}, right {(left + delta) / 1000:g} mm"


# "format 3, 22-byte header, orders k_ticks 8 k_slope 7 k_curve 5; bits left 512, right 534"
# (with channels: "...; channels; segment bits mean 40, half-difference 534").
def _layout_text(s: dict) -> str:
    h, bits = s["header"], s["bits_per_wheel"]
    first, second = s["streams"]
    text = f"format {h['format_version']}, {h['header_bytes']}-byte header"
    if h.get("k_ticks") is not None:
        text += f", orders k_ticks {h['k_ticks']} k_slope {h['k_slope']} k_curve {h['k_curve']}"
    if h.get("channels"):
        text += "; channels (each wheel the mean plus or minus the half-difference)"
    return text + f"; segment bits {first} {bits['left']}, {second} {bits['right']}"


# Human-readable lines of a summary (compile or inspect).
def format_summary(s: dict) -> str:
    h = s["header"]
    first, second = s["streams"]
    per = s["segments_per_wheel"]
    lines = [
        f"{s['size_bytes']} bytes, {s['segments']} segments ({first} {per['left']}, "
        f"{second} {per['right']}), crc32 {s['crc32_hex']}",
        f"{s['duration_s']:.3f} s = {s['total_ticks']} ticks of {h['period_us']} us, "
        f"{h['counts_per_rev']} counts/rev, {_radii_text(h)}, "
        f"track {h['track_width_um'] / 1000:g} mm",
        _layout_text(s),
        f"raw 100 Hz table of two 32-bit rates: {s['raw_100hz_equivalent_bytes']} bytes "
        f"({s['raw_100hz_equivalent_bytes'] / s['size_bytes']:.0f}x larger)",
    ]
    if "device_table" in s:
        d = s["device_table"]
        lines.append(
            f"uploads as format {d['format_version']}: {d['size_bytes']} bytes, crc32 "
            f"{d['crc32_hex']} (the CRC the device reports)"
        )
    if s.get("max_rate_error_mmps") is not None:
        t = s["travel_error_counts"]
        lines.append(
            f"replay vs plan: rate error <= {s['max_rate_error_mmps']:.4f} mm/s "
            f"(tolerance {s['tolerance_mmps']:g}), travel error <= "
            f"{t['left']:.3f} / {t['right']:.3f} counts (left / right)"
        )
    for side, w in s.get("wheels", {}).items():
        lines.append(
            f"{side:>5} wheel: {w['travel_m']:.4f} m, speed {w['speed_min_mps']:.4f} .. "
            f"{w['speed_max_mps']:.4f} m/s"
        )
    return "\n".join(lines)


# One line per segment (for `uktool inspect --segments`).
def format_segments(s: dict) -> str:
    lines = []
    width = max(len(name) for name in s["streams"])
    for side, name in zip(("left", "right"), s["streams"], strict=True):
        for n, seg in enumerate(s["segment_list"][side]):
            args = " ".join(f"{k}={seg[k]}" for k in ("slope", "curve") if k in seg)
            lines.append(
                f"{name:>{width}} {n:4d} {seg['kind']:<11} {seg['ticks']:6d} ticks {args}".rstrip()
            )
    return "\n".join(lines)
