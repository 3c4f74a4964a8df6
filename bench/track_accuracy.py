"""The overhead-camera tracker measured on synthetic clips of a whole lap.

    .venv/bin/python bench/track_accuracy.py [--size 720p|1080p|both]

The paper's circle flown on its nominal MuJoCo world (the Python emulator), filmed by a synthetic
camera 2.6 m above a 2 m x 2 m floor tilted ~25° (lens distortion k1 = -0.08, motion blur, sensor
noise, a 30 % darker second, the robot marker occluded for 0.3 s, MJPG), tracked with `uktool
track`. Prints the position error rms / max and heading error max against the emulator's truth,
the time-sync error, the gaps, the true lap time from the track against the emulator's (through
`uktool report --truth`), and the tracking speed in frames per second (decoding included).
Required: <= 3 mm rms, <= 8 mm max, <= 1°, sync and lap within one frame, >= 30 fps at 720p.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIZES = {"720p": (1280, 720), "1080p": (1920, 1080)}
REST_S = 1.0
FPS = 30.0


# The lap time of the report of `log` against `truth_csv`, s.
def lap_s(log: Path, mission: Path, truth_csv: Path) -> float | None:
    from uktool.device.runlog import read_runlog
    from uktool.mission.load import load_mission
    from uktool.planning.planner import plan
    from uktool.report.html import build_field_report, field_json
    from uktool.report.truth import TruthInput
    from uktool.world.truth import read_truth

    truth = TruthInput(str(truth_csv), read_truth(truth_csv))
    fr = build_field_report(read_runlog(log), plan(load_mission(mission)), str(mission), "m", truth)
    return field_json(fr)["truth"]["lap_time_s"]


# One clip size: render, track, compare; printed lines.
def run_size(name: str, tmp: Path, truth, log: Path, mission: Path) -> None:
    from uktool.track import synth
    from uktool.track.floor import write_camera
    from uktool.track.run import TrackRequest, track
    from uktool.trial import camera as trial
    from uktool.world.truth import read_truth

    w, h = SIZES[name]
    camera = synth.camera_for(w, h, 70.0, k1=-0.08)
    effects = synth.Effects(3, 1 / 60, 2.0, ((8.0, 9.0, 0.7),), ((12.0, 12.3),))
    t0 = time.perf_counter()
    clip = synth.render_clip(
        tmp / f"{name}.avi",
        trial.FLOOR,
        camera,
        synth.Placement((1.0, -0.2, 2.6), (1.0, 1.0, 0.0)),
        trial.floor_trajectory(truth, REST_S),
        REST_S + truth[-1].t_s + 0.5,
        FPS,
        led_on_s=REST_S,
        effects=effects,
        seed=2,
    )
    render_s = time.perf_counter() - t0
    floor = tmp / f"floor-{name}.yaml"
    floor.write_text(trial.floor_yaml(clip.led_px) + f"camera: camera-{name}.yaml\n")
    write_camera(tmp / f"camera-{name}.yaml", camera, "the synthetic camera's")
    out = tmp / f"measured-{name}.csv"
    t0 = time.perf_counter()
    lines = track(TrackRequest(clip.path, floor, out))
    track_s = time.perf_counter() - t0
    measured = read_truth(out)
    e = trial.errors(measured, truth)
    onset = float(next(s for s in lines if s.startswith("run start")).split()[3])
    lap_track = lap_s(log, mission, out)
    lap_true = lap_s(log, mission, log.parent / "truth-cam.csv")
    lap = "no lap"
    if lap_track is not None and lap_true is not None:
        diff_ms = 1e3 * (lap_track - lap_true)
        lap = f"lap {lap_track:.4f} s tracked vs {lap_true:.4f} s true ({diff_ms:+.1f} ms)"
    print(
        f"{name}: {clip.frames} frames (rendered in {render_s:.0f} s); position rms "
        f"{1e3 * e.position_rms_m:.2f} mm, max {1e3 * e.position_max_m:.2f} mm; heading max "
        f"{math.degrees(e.heading_max_rad):.3f} deg; sync {1e3 * (onset - REST_S):+.1f} ms; {lap}; "
        f"{len(clip.occluded)} occluded frames; tracking {clip.frames / track_s:.1f} fps",
        flush=True,
    )
    for line in lines:
        print(f"  {line}")


# Parse the command line.
def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", choices=("720p", "1080p", "both"), default="both")
    return parser.parse_args(argv)


# Fly once, then each size.
def main(argv: list[str] | None = None) -> int:
    sys.path.insert(0, str(ROOT / "host"))
    from uktool.trial import camera as trial

    args = parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        mission = ROOT / "examples" / "circle.yaml"
        truth, log = trial.emulator_run(tmp, mission)
        for name in ("720p", "1080p") if args.size == "both" else (args.size,):
            run_size(name, tmp, truth, log, mission)
    return 0


if __name__ == "__main__":
    sys.exit(main())
