"""Every decoder of outside input, under hypothesis: any input gives a value or the decoder's
own error (CodecError, TableError, InputError), never another exception.

Inputs are both arbitrary and near-valid (a valid table, run log or mission with a few bytes,
lines or fields changed), since near-valid input reaches the deep checks."""

from __future__ import annotations

import contextlib
import copy
import tempfile
from pathlib import Path

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.protocol.test_targets import constant_table
from uktool.device.runlog import RunHeader, RunLogWriter, read_runlog
from uktool.errors import InputError
from uktool.mission.load import load_mission, parse_mission
from uktool.trajectory.format import TableError, decode_table
from uktool.wire import generated as g
from uktool.wire.codec import Deframer, Frame, decode_payload, encode
from uktool.wire.errors import CodecError

ROOT = Path(__file__).resolve().parents[2]
FAST = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
VALID_TABLE = constant_table(500)
MESSAGE_TYPES = [int(t) for t in g.MsgType]


# Flip, replace, insert or delete bytes of `data` at positions drawn by hypothesis.
@st.composite
def mutated(draw, data: bytes) -> bytes:
    out = bytearray(data)
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["flip", "set", "insert", "delete", "truncate"]))
        i = draw(st.integers(0, max(len(out) - 1, 0)))
        if op == "flip" and out:
            out[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "set" and out:
            out[i] = draw(st.integers(0, 255))
        elif op == "insert":
            out.insert(i, draw(st.integers(0, 255)))
        elif op == "delete" and out:
            del out[i]
        elif op == "truncate":
            del out[i:]
    return bytes(out)


@FAST
@given(st.lists(st.binary(max_size=90), max_size=12))
def test_deframer_takes_any_byte_stream(chunks):
    deframer = Deframer()
    for chunk in chunks:
        for frame in deframer.feed(chunk):
            with contextlib.suppress(CodecError):
                decode_payload(frame)


@FAST
@given(st.sampled_from([*MESSAGE_TYPES, 0, 127, 255]), st.integers(0, 255), st.binary(max_size=60))
def test_payload_decoder_gives_a_message_or_a_codec_error(type_id, seq, payload):
    try:
        msg = decode_payload(Frame(type_id, seq, payload))
    except CodecError:
        return
    assert encode(msg, seq)  # what decodes re-encodes


@FAST
@given(st.one_of(st.binary(max_size=200), mutated(VALID_TABLE)))
def test_table_decoder_gives_a_table_or_a_table_error(data):
    try:
        table = decode_table(data, "fuzz.ukt")
    except TableError as exc:
        assert str(exc).startswith("fuzz.ukt: ")
        return
    assert table.header.total_ticks >= 1


def _valid_runlog() -> str:
    header = RunHeader(10_000, 1440, 0.033, 0.2, 0x1234ABCD, params={"kp": 524288})
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.csv"
        writer = RunLogWriter(path, header)
        for tick in range(3):
            writer.write(
                {
                    "host_time_s": tick / 100,
                    "lap": 1,
                    "tick": tick,
                    "state": 3,
                    "flags": 0,
                    **{
                        f"{s}_{k}": tick
                        for s in ("left", "right")
                        for k in (
                            "ref_counts",
                            "meas_counts",
                            "ref_rate_q16",
                            "meas_rate_q16",
                            "pwm",
                        )
                    },
                }
            )
        writer.close("completed")
        return path.read_text()


VALID_RUNLOG = _valid_runlog()


@FAST
@given(
    st.one_of(
        st.text(max_size=300),
        mutated(VALID_RUNLOG.encode()).map(lambda b: b.decode("utf-8", "replace")),
    )
)
def test_run_log_reader_gives_a_log_or_an_input_error(text):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.csv"
        path.write_text(text, encoding="utf-8")
        try:
            log = read_runlog(path)
        except InputError as exc:
            assert "\n" not in str(exc)
            return
    assert log.header.period_us > 0


def test_the_valid_inputs_decode():
    assert decode_table(VALID_TABLE).header.total_ticks == 500
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "run.csv").write_text(VALID_RUNLOG)
        assert read_runlog(Path(tmp) / "run.csv").columns["tick"] == [0, 1, 2]


MISSIONS = {
    p.name: yaml.safe_load(p.read_text()) for p in sorted((ROOT / "examples").glob("*.yaml"))
}
SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**12), 10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
)
ANY_YAML = st.recursive(
    SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=10), inner, max_size=4)
    ),
    max_leaves=12,
)


# Every (path, value) leaf position of a nested mission dict.
def _paths(data, prefix=()):
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from _paths(v, (*prefix, i))
    yield prefix


@st.composite
def mutated_mission(draw):
    name = draw(st.sampled_from(sorted(MISSIONS)))
    data = copy.deepcopy(MISSIONS[name])
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(data) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = data
        for key in path[:-1]:
            parent = parent[key]
        if draw(st.booleans()) and isinstance(parent, dict):
            del parent[path[-1]]
        else:
            parent[path[-1]] = draw(ANY_YAML)
    return data


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(ANY_YAML, mutated_mission()))
def test_mission_parser_gives_a_mission_or_an_input_error(data):
    try:
        parse_mission(data, "fuzz.yaml")
    except InputError as exc:
        assert str(exc).startswith("fuzz.yaml") and "\n" not in str(exc)


@FAST
@given(st.text(max_size=200))
def test_mission_loader_takes_any_text(text):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "m.yaml"
        path.write_text(text, encoding="utf-8")
        with contextlib.suppress(InputError):
            load_mission(path)
