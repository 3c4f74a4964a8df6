"""How well `uktool calibrate` recovers a plant: identified vs configured, on both targets.

    .venv/bin/python bench/calibrate_bench.py [--targets python,avr]

For several plants (gain, dead band, friction, time constant) with a different gain mismatch on
each wheel, calibration runs against the Python emulator and the firmware on simavr (when it can
be built here), and the relative error of every identified parameter is printed per wheel, with
the largest error of each parameter over all cases. Requirement: gain, dead band and time
constant within 10 %. Also printed: the simulated run time of a calibration.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

REQUIREMENT = 0.10
# (gain rad/s per duty, dead band duty, friction rad/s, tau s, mismatch left, mismatch right)
PLANTS = [
    (22.73, 0.05, 0.3, 0.05, 0.2, -0.2),
    (18.0, 0.07, 0.4, 0.07, 0.15, -0.1),
    (30.0, 0.15, 1.0, 0.12, -0.05, 0.1),
    (12.0, 0.25, 0.8, 0.03, 0.3, 0.0),
]
NAMES = ("gain_radps_per_duty", "deadband_duty", "friction_radps", "time_constant_s")


class _Quiet:
    """A person who says the wheels turned forward and reads nothing."""

    def say(self, text: str) -> None: ...
    def turned_forward(self, wheel: str) -> bool:
        return True

    def wait_turns(self, wheel: str, turns: int) -> None: ...
    def show_counts(self, left: int, right: int) -> None: ...


# Plant options of one case for a target (URL option names vs PlantParams fields).
def _options(target: str, plant: tuple) -> dict:
    gain, db, fr, tau, ml, mr = plant
    if target == "python":
        return {
            "gain": gain,
            "deadband": db,
            "friction": fr,
            "tau": tau,
            "mismatch_left": ml,
            "mismatch_right": mr,
        }
    return {
        "gain_radps_per_duty": gain,
        "deadband_duty": db,
        "friction_radps": fr,
        "time_constant_s": tau,
        "gain_mismatch": (ml, mr),
    }


# Calibrate one plant on one target: (errors per wheel and parameter, simulated s, wall s).
def run_case(target: str, plant: tuple, workdir: Path) -> tuple[dict, float, float]:
    from tests.conftest import start_robot

    from uktool.calibrate.procedure import calibrate
    from uktool.calibrate.session import CalibrationSession
    from uktool.device.session import Device

    gain, db, fr, tau, ml, mr = plant
    with (
        start_robot(target, workdir, **_options(target, plant)) as robot,
        Device.open(robot.url) as dev,
    ):
        t0 = time.monotonic()
        up0 = dev.status().uptime_ms
        with CalibrationSession(dev) as session:
            cal = calibrate(session, _Quiet())
        sim_s = (dev.status().uptime_ms - up0) / 1000
        wall = time.monotonic() - t0
    errors = {}
    for side, m in (("left", ml), ("right", mr)):
        real = cal.wheels[side].real
        truth = (gain * (1 + m), db, fr, tau)
        errors[side] = {n: getattr(real, n) / t - 1 for n, t in zip(NAMES, truth, strict=True)}
    return errors, sim_s, wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", default="python,avr")
    args = parser.parse_args()
    from tests.conftest import avr_unavailable

    worst = {n: 0.0 for n in NAMES}
    print(f"{'target':7s} {'plant':34s} {'wheel':5s} " + " ".join(f"{n[:14]:>15s}" for n in NAMES))
    for target in args.targets.split(","):
        if target == "avr" and avr_unavailable():
            print(f"avr: skipped ({avr_unavailable()})")
            continue
        for plant in PLANTS:
            with tempfile.TemporaryDirectory() as tmp:
                errors, sim_s, wall = run_case(target, plant, Path(tmp))
            label = "K={} d={} f={} tau={} m={}/{}".format(*plant)
            for side, errs in errors.items():
                print(
                    f"{target:7s} {label:34s} {side:5s} "
                    + " ".join(f"{100 * e:+14.2f}%" for e in errs.values())
                )
                for n, e in errs.items():
                    worst[n] = max(worst[n], abs(e))
            print(f"{'':7s} calibration run: {sim_s:.1f} s simulated, {wall:.1f} s wall")
    print("largest error: " + ", ".join(f"{n} {100 * e:.2f} %" for n, e in worst.items()))
    ok = all(worst[n] <= REQUIREMENT for n in NAMES if n != "friction_radps")
    print(
        f"requirement (gain, dead band, tau within {100 * REQUIREMENT:.0f} %): "
        f"{'met' if ok else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
