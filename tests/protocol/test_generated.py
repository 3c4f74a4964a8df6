"""The generated header and Python module are fresh, consistent and compile."""

from __future__ import annotations

import copy
import shutil
import subprocess
import zlib

import pytest
import yaml

from ukgen import codegen, definition
from ukgen.run import stale
from uktool.errors import InputError
from uktool.source_tree import SOURCE_ROOT
from uktool.wire import generated


@pytest.fixture(scope="module")
def doc():
    return yaml.safe_load(definition.definition_path(SOURCE_ROOT).read_text(encoding="utf-8"))


def test_generated_files_are_fresh():
    paths = stale(codegen.outputs(SOURCE_ROOT))
    assert paths == [], f"run `python tools/gen.py`; stale: {paths}"


def test_schema_hash_is_crc32_of_doc_free_canonical_json(doc):
    d = definition.build(doc)
    assert d.schema_hash == generated.SCHEMA_HASH
    edited = copy.deepcopy(doc)
    edited["messages"][0]["doc"] = "reworded"
    assert definition.schema_hash_of(edited) == d.schema_hash
    edited["messages"][0]["fields"][0]["type"] = "u16"
    assert definition.schema_hash_of(edited) != d.schema_hash
    assert zlib.crc32(b"123456789") == doc["protocol"]["crc32"]["check"]


def test_every_payload_fits_one_frame(doc):
    d = definition.build(doc)
    p = d.protocol
    assert p["header_bytes"] + p["max_payload_bytes"] + p["crc_bytes"] == p["max_body_bytes"]
    # COBS adds one byte per started 254-byte block; plus the delimiter.
    assert p["max_body_bytes"] + 1 + 1 == p["max_frame_bytes"] <= 64
    for m in d.messages:
        assert m.max_len <= p["max_payload_bytes"], m.name
        assert generated.MESSAGES[m.name][4] == m.max_len


def test_layouts_are_contiguous_and_ids_unique():
    ids = [v[0] for v in generated.MESSAGES.values()]
    assert len(ids) == len(set(ids))
    for name, (_id, _kind, _reply, _lo, hi, fields, _ro, _sl) in generated.MESSAGES.items():
        offset = 0
        for _fname, _ftype, foff, size, *_ in fields:
            assert foff == offset, name
            offset += size
        assert offset == hi, name


def test_every_request_has_a_legality_row_per_state():
    states = len(generated.State)
    for name, (_id, kind, reply, *_rest) in generated.MESSAGES.items():
        if kind == "REQUEST":
            assert len(generated.LEGALITY[name]) == states
            assert reply in generated.MESSAGES
    # Safety messages are never refused by state.
    assert set(generated.LEGALITY["ESTOP"]) == {"ok"}
    assert "ILLEGAL_STATE" not in generated.LEGALITY["STOP"]
    sessionless = {n for n, v in generated.MESSAGES.items() if v[7]}
    assert sessionless == {"HELLO", "PING", "STATUS_GET", "STOP", "ESTOP"}
    read_only = {n for n, v in generated.MESSAGES.items() if v[6]}
    assert read_only == {"HELLO", "PING", "STATUS_GET", "PARAM_GET"}


def test_params_defaults_inside_ranges():
    for pid, name, _t, _u, lo, hi, default, _fmt in generated.PARAMS:
        assert lo <= default <= hi, name
        assert 0 < pid < 256


@pytest.mark.parametrize(
    ("path", "value", "field"),
    [
        (("messages", 0, "kind"), "SIDEWAYS", "messages[0].kind"),
        (("messages", 0, "fields", 0, "type"), "f32", "messages[0].fields[0].type"),
        (("params", 0, "default"), -5, "params.kp"),
        (("legality", "RUN"), ["ok"], "legality.RUN"),
    ],
)
def test_bad_definition_names_the_field(doc, path, value, field):
    bad = copy.deepcopy(doc)
    node = bad
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(InputError) as info:
        definition.build(bad, "proto.yaml")
    assert info.value.field == field
    assert str(info.value).startswith("proto.yaml: ")


def test_payload_over_a_frame_is_refused(doc):
    bad = copy.deepcopy(doc)
    bad["messages"][0]["fields"].append({"name": "blob", "type": "bytes", "max": 60})
    with pytest.raises(InputError, match="over 58"):
        definition.build(bad, "proto.yaml")


@pytest.mark.parametrize("compiler", ["g++", "avr-g++"])
def test_header_compiles_as_cxx11(tmp_path, compiler):
    if shutil.which(compiler) is None:
        pytest.skip(f"{compiler} not installed")
    header, _ = codegen.output_paths(SOURCE_ROOT)
    src = tmp_path / "t.cpp"
    src.write_text(
        f'#include "{header}"\n'
        'static_assert(uk::proto::MAX_FRAME_BYTES == 64, "frame");\n'
        'static_assert(uk::proto::msg::telemetry::LEN_MAX <= 58, "t");\n'
        "int main() { return uk::proto::LEGALITY[0][0] + uk::proto::PARAM_DEFAULT[0] * 0; }\n"
    )
    flags = ["-std=c++11", "-Wall", "-Wextra", "-Werror", "-fsyntax-only"]
    if compiler == "avr-g++":
        flags.append("-mmcu=atmega328p")
    res = subprocess.run([compiler, *flags, str(src)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_header_tables_match_the_python_module(tmp_path):
    if shutil.which("g++") is None:
        pytest.skip("g++ not installed")
    header, _ = codegen.output_paths(SOURCE_ROOT)
    src = tmp_path / "dump.cpp"
    src.write_text(
        f'#include "{header}"\n#include <stdio.h>\nusing namespace uk::proto;\n'
        "int main() {\n"
        "  for (int t = 0; t < 256; ++t) {\n"
        "    uint8_t i = request_index(uint8_t(t));\n"
        "    if (i == REQUEST_COUNT) continue;\n"
        '    printf("%d %d %d %d", t, REQUEST_TYPES[i], is_read_only(uint8_t(t)),\n'
        "           is_sessionless(uint8_t(t)));\n"
        '    for (int s = 0; s < STATE_COUNT; ++s) printf(" %d", LEGALITY[i][s]);\n'
        '    printf("\\n");\n  }\n'
        "  for (int p = 0; p < PARAM_COUNT; ++p)\n"
        '    printf("P %d %ld %ld %ld\\n", PARAM_ID[p], (long)PARAM_MIN[p], (long)PARAM_MAX[p],\n'
        "           (long)PARAM_DEFAULT[p]);\n"
        '  printf("H %lu\\n", (unsigned long)SCHEMA_HASH);\n}\n'
    )
    exe = tmp_path / "dump"
    subprocess.run(["g++", "-std=c++11", "-Wall", "-Werror", str(src), "-o", str(exe)], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    lines = out.split("\n")
    codes = {"ok": 0, "noop": codegen.OUTCOME_NOOP}
    want = []
    for name, (mid, kind, _r, _lo, _hi, _f, ro, sl) in sorted(
        generated.MESSAGES.items(), key=lambda kv: kv[1][0]
    ):
        if kind == "REQUEST":
            row = [
                codes.get(c, generated.ErrorCode[c] if c in generated.ErrorCode.__members__ else -1)
                for c in generated.LEGALITY[name]
            ]
            want.append(" ".join(str(v) for v in [mid, mid, int(ro), int(sl), *row]))
    want += [f"P {p[0]} {p[4]} {p[5]} {p[6]}" for p in generated.PARAMS]
    want.append(f"H {generated.SCHEMA_HASH}")
    assert [x for x in lines if x] == want
