#!/usr/bin/env python3
"""Turn protocol/vectors/*.json into a C++ include for the firmware unit tests.

Usage: gen_vectors.py VECTORS_DIR OUT.inc
The include defines GOLDEN_FRAMES, BAD_STREAMS and GOLDEN_TABLES (types in tests/golden.h).
A missing vector file gives empty arrays, so the tests say how many vectors they checked.
"""

import json
import sys
from pathlib import Path


# A C array initialiser for a byte string (never empty: C++ has no zero-length arrays).
def c_bytes(data: bytes) -> str:
    return "{" + ", ".join(str(b) for b in (data or b"\0")) + "}"


# A C string literal (ASCII names only).
def c_str(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


# C++ lines for frames.json.
def frames(doc: dict) -> list[str]:
    out, rows = [], []
    for i, f in enumerate(doc.get("frames", [])):
        payload = bytes.fromhex(f["payload_hex"])
        wire = bytes.fromhex(f["wire_hex"])
        out.append(f"static const uint8_t GF{i}_P[] = {c_bytes(payload)};")
        out.append(f"static const uint8_t GF{i}_W[] = {c_bytes(wire)};")
        rows.append(f"    {{{c_str(f['name'])}, {f['type']}, {f['seq']}, GF{i}_P, {len(payload)}, "
                    f"GF{i}_W, {len(wire)}}},")
    out.append("static const GoldenFrame GOLDEN_FRAMES[] = {")
    out += rows or ['    {"", 0, 0, nullptr, 0, nullptr, 0},']
    out.append("};")
    out.append(f"static const size_t GOLDEN_FRAME_COUNT = {len(rows)};")
    return out


# C++ lines for bad_frames.json.
def bad_streams(doc: dict) -> list[str]:
    out, rows = [], []
    for i, case in enumerate(doc.get("cases", [])):
        stream = bytes.fromhex(case["stream_hex"])
        exp = case["expect"]
        out.append(f"static const uint8_t BS{i}_S[] = {c_bytes(stream)};")
        frame_rows = []
        for j, fr in enumerate(exp["frames"]):
            payload = bytes.fromhex(fr["payload_hex"])
            out.append(f"static const uint8_t BS{i}_F{j}[] = {c_bytes(payload)};")
            frame_rows.append(f"{{{fr['type']}, {fr['seq']}, BS{i}_F{j}, {len(payload)}}}")
        out.append(f"static const ExpectedFrame BS{i}_E[] = {{"
                   + (", ".join(frame_rows) or "{0, 0, nullptr, 0}") + "};")
        rows.append(f"    {{{c_str(case['name'])}, BS{i}_S, {len(stream)}, BS{i}_E, "
                    f"{len(frame_rows)}, {exp['bad_crc']}, {exp['bad_frame']}}},")
    out.append("static const BadStream BAD_STREAMS[] = {")
    out += rows or ['    {"", nullptr, 0, nullptr, 0, 0, 0},']
    out.append("};")
    out.append(f"static const size_t BAD_STREAM_COUNT = {len(rows)};")
    return out


KINDS = {"SLOPE": 0, "CURVE": 1, "KEEP": 2, "SLOPE_CURVE": 3}
HEADER_FIELDS = ("format_version", "header_bytes", "slope_shift", "curve_shift", "k_ticks",
                 "k_slope", "k_curve", "period_us", "counts_per_rev", "wheel_radius_um",
                 "track_width_um", "total_ticks", "channels")


# C++ lines for one wheel's expected outputs or segments.
def wheel_arrays(prefix: str, table: dict, side: str) -> tuple[list[str], str]:
    out = []
    if "checkpoints" in table:
        rates = [c[side][0] for c in table["checkpoints"]]
        positions = [c[side][1] for c in table["checkpoints"]]
    else:
        ticks = table.get("ticks", {}).get(side, {"rate_q16": [], "position_q16": []})
        rates, positions = ticks["rate_q16"], ticks["position_q16"]
    rate_list = ", ".join(map(str, rates)) or "0"
    out.append(f"static const int32_t {prefix}_{side}_R[] = {{{rate_list}}};")
    out.append(f"static const int64_t {prefix}_{side}_P[] = "
               f"{{{', '.join(f'{p}LL' for p in positions) or '0'}}};")
    segs = table.get("segments", {}).get(side, [])
    cells = [f"{{{KINDS[s['kind']]}, {s['ticks']}u, {s.get('slope', 0)}LL, {s.get('curve', 0)}LL}}"
             for s in segs]
    seg_list = ", ".join(cells) or "{0, 0, 0, 0}"
    out.append(f"static const GoldenSegment {prefix}_{side}_S[] = {{{seg_list}}};")
    after = table.get("after_end", {}).get(side, {"rate_q16": 0, "position_q16": 0})
    ref = (f"{{{prefix}_{side}_R, {prefix}_{side}_P, {len(rates)}, {prefix}_{side}_S, {len(segs)}, "
           f"{after['rate_q16']}, {after['position_q16']}LL}}")
    return out, ref


# C++ lines for tables/*.json (the subdirectories hold host-only vectors).
def tables(paths: list[Path]) -> list[str]:
    out, rows = [], []
    for i, path in enumerate(paths):
        t = json.loads(path.read_text())
        data = bytes.fromhex(t["hex"])
        out.append(f"static const uint8_t GT{i}_B[] = {c_bytes(data)};")
        left, lref = wheel_arrays(f"GT{i}", t, "left")
        right, rref = wheel_arrays(f"GT{i}", t, "right")
        out += left + right
        if "checkpoints" in t:
            steps = [c["tick"] for c in t["checkpoints"]]
        else:
            steps = list(range(len(t.get("ticks", {}).get("left", {}).get("rate_q16", []))))
        step_list = ", ".join(f"{k}u" for k in steps) or "0"
        out.append(f"static const uint32_t GT{i}_K[] = {{{step_list}}};")
        hdr = t.get("header", {})
        hvals = ", ".join(f"{int(hdr.get(k, 0))}u" for k in HEADER_FIELDS)
        err = t.get("expect_error", "")
        delta = int(hdr.get("right_radius_delta_um", 0))
        order = "".join(t.get("stream_order", []))
        rows.append(f"    {{{c_str(t['name'])}, GT{i}_B, {len(data)}, {c_str(err)}, "
                    f"{int(t.get('crc32', 0))}u, {{{hvals}}}, {delta}, {c_str(order)}, "
                    f"GT{i}_K, {len(steps)}, {lref}, {rref}}},")
    out.append("static const GoldenTable GOLDEN_TABLES[] = {")
    empty_wheel = "{nullptr, nullptr, 0, nullptr, 0, 0, 0}"
    empty = (f'    {{"", nullptr, 0, "", 0, {{0}}, 0, "", nullptr, 0, {empty_wheel}, '
             f'{empty_wheel}}},')
    out += rows or [empty]
    out.append("};")
    out.append(f"static const size_t GOLDEN_TABLE_COUNT = {len(rows)};")
    return out


# Read a JSON file if it exists.
def load(path: Path) -> dict:
    return json.loads(path.read_text()) if path.exists() else {}


# Command-line entry.
def main() -> int:
    vectors, out_path = Path(sys.argv[1]), Path(sys.argv[2])
    lines = ["// GENERATED from protocol/vectors by firmware/tools/gen_vectors.py; do not edit."]
    lines += frames(load(vectors / "frames.json"))
    lines += bad_streams(load(vectors / "bad_frames.json"))
    lines += tables(sorted((vectors / "tables").glob("*.json")))
    out_path.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
