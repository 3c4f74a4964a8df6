"""`uktool export --mcap`: a real run (the circle for 3 s on a MuJoCo world, on both emulators) as
an MCAP file, read back with mcap's reader: channels, Foxglove schema names and fields, message
counts, and decoded values against the run log, the plan and the truth file."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import ROOT, TARGETS
from tests.inprocess import cli
from tests.world.truth_runs import fly_world, world_file
from uktool.device.runlog import read_runlog
from uktool.world.truth import read_truth, runs

CIRCLE = ROOT / "examples" / "circle.yaml"
DURATION_S = 3.0
# Foxglove's published fields of the schemas used (docs.foxglove.dev, message schemas)
FOXGLOVE_FIELDS = {
    "foxglove.PoseInFrame": {"timestamp", "frame_id", "pose"},
    "foxglove.PosesInFrame": {"timestamp", "frame_id", "poses"},
    "foxglove.FrameTransform": {
        "timestamp",
        "parent_frame_id",
        "child_frame_id",
        "translation",
        "rotation",
    },
}
POSE_FIELDS = {"position": {"x", "y", "z"}, "orientation": {"x", "y", "z", "w"}}


@pytest.fixture(scope="module")
def short_circle(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("mission") / "short-circle.yaml"
    path.write_text(CIRCLE.read_text().replace("duration: 26.0", f"duration: {DURATION_S}"))
    return path


@pytest.fixture(
    scope="module",
    params=[pytest.param(t, marks=[pytest.mark.avr] if t == "avr" else []) for t in TARGETS],
)
def flown(request, short_circle, tmp_path_factory):
    """The short circle flown on a nominal MuJoCo world: (workdir, log path, truth path)."""
    work = tmp_path_factory.mktemp(f"fly-{request.param}")
    world = world_file(work, "nominal", "mujoco", short_circle)
    _rows, log = fly_world(request.param, world, short_circle, work, "x")
    return work, log, work / "truth-x.csv"


# Every message of an MCAP file: {topic: [(log_time_ns, decoded JSON)]}, and its channels'
# (schema name, schema encoding, message encoding, schema JSON).
def read_back(path: Path) -> tuple[dict[str, list], dict[str, tuple]]:
    from mcap.reader import make_reader

    msgs: dict[str, list] = {}
    chans: dict[str, tuple] = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            chans[channel.topic] = (
                schema.name,
                schema.encoding,
                channel.message_encoding,
                json.loads(schema.data),
            )
            msgs.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
    return msgs, chans


# Heading from a planar quaternion (rotation about z).
def heading(q: dict) -> float:
    assert q["x"] == 0 and q["y"] == 0
    return 2 * math.atan2(q["z"], q["w"])


def test_a_run_exports_to_mcap_with_foxglove_schemas_and_its_values(flown, short_circle, capsys):
    work, log_path, truth_path = flown
    out = work / "run.mcap"
    args = ("export", str(log_path), "--mcap", str(out), "--mission", str(short_circle))
    code, stdout, err = cli(capsys, *args, "--truth", str(truth_path))
    assert code == 0, err
    log = read_runlog(log_path)
    truth = runs(read_truth(truth_path))[1]
    n = len(log)
    assert n >= 290  # 3 s at 100 Hz, and the ramp to a stop
    msgs, chans = read_back(out)
    counts = {t: len(m) for t, m in msgs.items()}
    assert counts == {
        "/tf": n + 1,
        "/odometry/pose": n,
        "/odometry/path": 1,
        "/planned/path": 1,
        "/truth/pose": len(truth),
        "/truth/path": 1,
        "/wheels/left": n,
        "/wheels/right": n,
        "/device": n,
    }
    assert f"wrote {out}: {sum(counts.values())} messages on 9 channels" in stdout
    for topic, (name, schema_enc, msg_enc, schema) in chans.items():
        assert (schema_enc, msg_enc) == ("jsonschema", "json"), topic
        if name in FOXGLOVE_FIELDS:
            assert set(schema["properties"]) == FOXGLOVE_FIELDS[name], name
            assert set(schema["properties"]["timestamp"]["properties"]) == {"sec", "nsec"}
    assert chans["/odometry/pose"][0] == "foxglove.PoseInFrame"
    assert chans["/planned/path"][0] == chans["/truth/path"][0] == "foxglove.PosesInFrame"
    assert chans["/tf"][0] == "foxglove.FrameTransform"
    pose_schema = chans["/odometry/pose"][3]["properties"]["pose"]["properties"]
    assert {k: set(v["properties"]) for k, v in pose_schema.items()} == POSE_FIELDS
    assert chans["/wheels/left"][0] == "uktool.Wheel"

    # log times: the run's start (started_utc) plus the row's robot time
    c = log.columns
    t0 = msgs["/tf"][0][0]
    assert t0 % 1_000_000_000 == 0 and abs(t0 / 1e9 - _started_s(log)) < 1e-9
    for i in (0, n // 2, n - 1):
        t, pose = msgs["/odometry/pose"][i]
        assert t == t0 + round(c["time_s"][i] * 1e9)
        assert pose["frame_id"] == "start"
        assert pose["pose"]["position"]["x"] == pytest.approx(c["x_m"][i], abs=1e-12)
        assert pose["pose"]["position"]["y"] == pytest.approx(c["y_m"][i], abs=1e-12)
        assert heading(pose["pose"]["orientation"]) == pytest.approx(
            math.remainder(c["heading_rad"][i], 2 * math.pi), abs=1e-9
        )
        wheel = msgs["/wheels/right"][i][1]
        assert wheel["meas_speed_mps"] == pytest.approx(c["right_meas_speed_mps"][i], abs=1e-12)
        assert wheel["pwm_pct"] == pytest.approx(c["right_pwm"][i] / 10.24, abs=1e-9)
        assert msgs["/device"][i][1]["state_name"] in {"RUNNING", "STOPPING", "READY", "IDLE"}
    # the plan's outer (right) wheel runs at 0.125 m/s: the measured speed mid-run, to 2 %
    mid = [w["meas_speed_mps"] for _, w in msgs["/wheels/right"][n // 3 : 2 * n // 3]]
    assert np.mean(mid) == pytest.approx(0.125, rel=0.02)

    # frames: start placed at the planned start pose in world; the planned path in world
    start_tf = msgs["/tf"][0][1]
    assert (start_tf["parent_frame_id"], start_tf["child_frame_id"]) == ("world", "start")
    planned = msgs["/planned/path"][0][1]
    assert planned["frame_id"] == "world" and len(planned["poses"]) == int(DURATION_S * 100) + 1
    p0 = planned["poses"][0]["position"]
    assert (start_tf["translation"]["x"], start_tf["translation"]["y"]) == (p0["x"], p0["y"])
    # odometry moved into world lies on the planned circle (R = 0.5 m for the outer wheel, the
    # axle midpoint on 0.4 m) to the closed loop's accuracy: 3 mm
    h0 = heading(start_tf["rotation"])
    xw = p0["x"] + math.cos(h0) * np.array(c["x_m"]) - math.sin(h0) * np.array(c["y_m"])
    yw = p0["y"] + math.sin(h0) * np.array(c["x_m"]) + math.cos(h0) * np.array(c["y_m"])
    assert np.abs(np.hypot(xw, yw) - 0.4).max() < 0.003
    # truth: in the start frame, on the log's clock, within 3 mm of odometry at the last tick
    true_t, true_last = msgs["/truth/pose"][-1]
    assert true_last["frame_id"] == "start"
    assert true_t == t0 + round((truth[-1].t_s + 0.01) * 1e9)
    k = c["tick"].index(truth[-1].tick) if truth[-1].tick in c["tick"] else n - 1
    gap = math.hypot(
        true_last["pose"]["position"]["x"] - c["x_m"][k],
        true_last["pose"]["position"]["y"] - c["y_m"][k],
    )
    assert gap < 0.003


# The log header's start time, s since the epoch.
def _started_s(log) -> float:
    import datetime as dt

    return dt.datetime.fromisoformat(log.header.started_utc).timestamp()


def test_a_missing_mcap_package_is_one_line_with_the_pip_command(
    flown, capsys, monkeypatch, tmp_path
):
    _work, log_path, _truth = flown
    monkeypatch.setitem(sys.modules, "mcap.writer", None)  # import now raises ImportError
    code, out, err = cli(capsys, "export", str(log_path), "--mcap", str(tmp_path / "x.mcap"))
    assert (code, out) == (2, "")
    assert err == [
        "uktool: export --mcap needs the mcap package: pip install 'uktool[logs]' "
        "(or pip install mcap)"
    ]
    assert not (tmp_path / "x.mcap").exists()


def test_a_log_without_geometry_needs_the_mission_and_writes_nothing(tmp_path, capsys):
    from uktool.device.runlog import COLUMNS, RunHeader, RunLogWriter

    log = tmp_path / "bare.csv"
    with RunLogWriter(log, RunHeader(10_000, 1440, 0.0, 0.0, 0x1234)) as w:
        w.write({c: 1 for c in COLUMNS})
    code, out, err = cli(capsys, "export", str(log), "--mcap", str(tmp_path / "x.mcap"))
    assert (code, out) == (2, "")
    assert err == [
        f"uktool: {log}: wheel_radius_m: the log has no robot geometry (run without --mission): "
        "give --mission MISSION.yaml"
    ]
    assert not (tmp_path / "x.mcap").exists()
