"""`uktool compile` and `uktool inspect` through the real click group: JSON, files, refusals."""

from __future__ import annotations

import json
import zlib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.examples import EXAMPLES
from uktool.cli import main
from uktool.trajectory.format import decode_table

KEYS = (
    "size_bytes",
    "segments",
    "duration_s",
    "max_rate_error_mmps",
    "travel_error_counts",
    "crc32",
)


# Run the CLI in-process; returns (exit status, stdout, stderr).
VECTORS = EXAMPLES.parent / "protocol" / "vectors" / "tables"


def run(capsys, *args):
    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def test_compile_and_inspect_the_paper_circle(capsys, tmp_path):
    out_file = tmp_path / "circle.ukt"
    code, out, err = run(capsys, "compile", EXAMPLES / "circle.yaml", "-o", out_file, "--json")
    assert code == 0, err
    comp = json.loads(out)
    assert all(k in comp for k in KEYS)
    data = out_file.read_bytes()
    assert comp["size_bytes"] == len(data) <= 64
    assert comp["crc32"] == zlib.crc32(data[:-4]) == int.from_bytes(data[-4:], "little")
    assert comp["duration_s"] == pytest.approx(26.0)
    assert comp["max_rate_error_mmps"] <= 1.0
    assert max(comp["travel_error_counts"].values()) <= 1.0
    code, out, err = run(capsys, "inspect", out_file, "--json")
    assert code == 0, err
    ins = json.loads(out)
    assert all(k in ins for k in KEYS)
    for key in ("size_bytes", "segments", "duration_s", "crc32", "header"):
        assert ins[key] == comp[key]
    # the replayed wheel speeds are the paper's 0.075 and 0.125 m/s
    assert ins["wheels"]["left"]["speed_max_mps"] == pytest.approx(0.075, abs=1e-4)
    assert ins["wheels"]["right"]["speed_min_mps"] == pytest.approx(0.125, abs=1e-4)
    assert ins["wheels"]["right"]["travel_m"] == pytest.approx(0.125 * 26, abs=1e-4)


def test_text_output_and_segment_listing(capsys, tmp_path):
    out_file = tmp_path / "c.ukt"
    code, out, _ = run(capsys, "compile", EXAMPLES / "circle.yaml", "-o", out_file)
    assert code == 0 and "bytes" in out and f"wrote {out_file}" in out
    code, out, _ = run(capsys, "inspect", out_file, "--segments")
    assert code == 0 and "crc32: ok" in out and "SLOPE" in out


def test_the_60s_figure_eight_example_fits_one_kilobyte(capsys, tmp_path):
    out_file = tmp_path / "f8.ukt"
    code, out, err = run(
        capsys, "compile", EXAMPLES / "figure-eight.yaml", "-o", out_file, "--json"
    )
    assert code == 0, err
    comp = json.loads(out)
    assert comp["size_bytes"] <= 1024 and comp["duration_s"] == pytest.approx(60.0)
    assert max(comp["travel_error_counts"].values()) <= 1.0
    assert comp["max_rate_error_mmps"] <= 1.0


def test_over_capacity_writes_nothing_and_explains(capsys, tmp_path):
    out_file = tmp_path / "c.ukt"
    code, out, err = run(
        capsys, "compile", EXAMPLES / "circle.yaml", "-o", out_file, "--capacity", "30"
    )
    assert code == 2 and not out_file.exists() and out == ""
    assert err.startswith("uktool: circle.yaml: table: ") and "capacity of 30 bytes" in err
    assert len(err.strip().splitlines()) == 1


def test_a_bad_tolerance_is_a_usage_error(capsys, tmp_path):
    code, _, err = run(
        capsys,
        "compile",
        EXAMPLES / "circle.yaml",
        "-o",
        tmp_path / "x.ukt",
        "--tolerance-mm-s",
        "0",
    )
    assert code == 2 and "tolerance" in err and not (tmp_path / "x.ukt").exists()


def test_inspect_refuses_missing_and_corrupt_files_in_one_line(capsys, tmp_path):
    code, _, err = run(capsys, "inspect", tmp_path / "nope.ukt")
    assert code == 2 and err.startswith("uktool: ") and "nope.ukt" in err
    bad = tmp_path / "bad.ukt"
    run(capsys, "compile", EXAMPLES / "circle.yaml", "-o", bad)
    data = bytearray(bad.read_bytes())
    data[40] ^= 0xFF
    bad.write_bytes(bytes(data))
    code, out, err = run(capsys, "inspect", bad)
    assert code == 2 and out == "" and err == f"uktool: {bad}: crc: " + err.split(": crc: ")[1]
    assert len(err.strip().splitlines()) == 1


# A valid table to mutate: the vector with the most segment kinds.
CURVES = bytes.fromhex(
    json.loads((EXAMPLES.parent / "protocol" / "vectors" / "tables" / "curves.json").read_text())[
        "hex"
    ]
)


@settings(
    max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    st.binary(max_size=120),
    st.lists(st.tuples(st.integers(0, len(CURVES) - 1), st.integers(0, 255)), max_size=4),
    st.integers(1, len(CURVES)),
    st.booleans(),
)
def test_inspect_never_shows_a_traceback(capsys, tmp_path, blob, edits, cut, use_blob):
    data = bytearray(CURVES)
    for pos, value in edits:
        data[pos] = value
    data[-4:] = zlib.crc32(bytes(data[:-4])).to_bytes(4, "little")
    path = tmp_path / "fuzz.ukt"
    path.write_bytes(blob if use_blob else bytes(data[:cut]))
    code, out, err = run(capsys, "inspect", path, "--json")
    if code == 0:
        assert json.loads(out)["crc_ok"] is True
    else:
        assert code == 2 and err.startswith("uktool: ") and "Traceback" not in err
        assert len(err.strip().splitlines()) == 1


# --tolerance-mm-s N compiles at the mission's table.tolerance of N/1000 (m/s); the old unit-less
# --tolerance is gone, so a value meant in m/s cannot be taken as mm/s.
def test_tolerance_option_in_mm_s_equals_the_mission_field_in_m_s(capsys, tmp_path):
    mission = tmp_path / "eight.yaml"
    mission.write_text((EXAMPLES / "circle.yaml").read_text() + "\ntable:\n  tolerance: 0.004\n")
    compiled = {}
    for name, args in {
        "field": [mission],
        "option": [EXAMPLES / "circle.yaml", "--tolerance-mm-s", "4"],
        "default": [EXAMPLES / "circle.yaml"],
    }.items():
        code, out, err = run(capsys, "compile", *args, "-o", tmp_path / f"{name}.ukt", "--json")
        assert code == 0, err
        compiled[name] = json.loads(out)["tolerance_mmps"]
    assert compiled == {"field": 4.0, "option": 4.0, "default": 1.0}
    for args in (["compile", "-o", tmp_path / "x.ukt"], ["upload", "--port", "emu://"]):
        code, _, err = run(capsys, *args, mission, "--tolerance", "4")
        assert code == 2 and "--tolerance-mm-s" in err, err


def test_inspect_names_the_format_the_orders_and_an_old_files_upload(capsys, tmp_path):
    out_file = tmp_path / "c.ukt"
    run(capsys, "compile", EXAMPLES / "circle.yaml", "-o", out_file)
    code, out, _ = run(capsys, "inspect", out_file, "--json")
    ins = json.loads(out)
    layout = decode_table(out_file.read_bytes()).layout
    assert code == 0 and layout is not None and layout.codes is not None
    assert ins["header"]["format_version"] == 3
    assert ins["header"]["header_bytes"] == layout.header_bytes
    assert ins["header"]["k_ticks"] == layout.codes.k_ticks
    assert ins["bits_per_wheel"] == {"left": layout.wheel_bits[0], "right": layout.wheel_bits[1]}
    assert "device_table" not in ins
    code, out, _ = run(capsys, "inspect", out_file)
    assert f"format 3, {layout.header_bytes}-byte header, orders k_ticks" in out
    # a version 2 file: read, and the size and CRC of the version 3 table an upload sends
    doc = json.loads((VECTORS / "v2" / "step_and_hold.json").read_text())
    old = tmp_path / "old.ukt"
    old.write_bytes(bytes.fromhex(doc["hex"]))
    code, out, _ = run(capsys, "inspect", old)
    v3 = bytes.fromhex(doc["as_version_3_hex"])
    assert code == 0 and "format 2, 36-byte header; segment bits" in out
    assert f"uploads as format 3: {len(v3)} bytes, crc32 0x{zlib.crc32(v3[:-4]):08x}" in out


def test_a_v2_file_is_prepared_for_upload_as_the_same_table_in_version_3(tmp_path):
    from uktool.device.upload import prepare_table

    doc = json.loads((VECTORS / "v2" / "step_and_hold.json").read_text())
    old = tmp_path / "old.ukt"
    old.write_bytes(bytes.fromhex(doc["hex"]))
    prepared = prepare_table(old)
    v3 = bytes.fromhex(doc["as_version_3_hex"])
    assert prepared.data == v3 and prepared.crc32 == zlib.crc32(v3[:-4])
    assert prepared.note is not None and "is format 2: sending the same table as format 3" in (
        prepared.note
    )
