"""Encoder rates the device counts exactly, on the simulated ATmega328P and the Python emulator.

    .venv/bin/python bench/encoder_rate.py [--target avr|python] [RATE ...]

For each RATE (counts per tick; default 300 700 1000 1500 2000 3000) it runs a 2 s constant-rate
table on a robot whose motors are fast enough (gain 3000 rad/s per duty, gains to match, the
following-error and stall checks off: FAST_MOTOR_PARAMS of tests/reliability/
test_motor_safety.py), and prints the largest measured rate, the counts measured against the
reference's at the end, and the fault the run ended with (ENCODER_OVERRUN once the decoder saw
an edge it missed). Before the 16-bit accumulators, 71,414 counts/s (714 counts/tick) read as
-37,956 counts/s (issue 13, item 2).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.conftest import start_robot  # noqa: E402
from tests.protocol.test_targets import constant_table  # noqa: E402
from tests.reliability.test_motor_safety import FAST_MOTOR_PARAMS  # noqa: E402

from uktool.device.session import Device  # noqa: E402
from uktool.wire import generated as g  # noqa: E402


# One run at `rate` counts/tick: (largest measured rate, final meas - ref counts, fault name).
def measure(target: str, rate: float, workdir: Path) -> tuple[float, int, str]:
    with start_robot(target, workdir, gain=3000.0) as robot, Device.open(robot.url) as dev:
        dev.request(g.ParamDefaults())
        for name, value in FAST_MOTOR_PARAMS:
            dev.param_set(name, value)
        dev.upload(constant_table(200, rate))
        dev.run()
        top, last, fault = 0.0, None, "-"
        for msg in dev.messages():
            if isinstance(msg, g.Telemetry):
                top = max(top, msg.left_meas_rate_q16 / 65536, key=abs)
                last = msg
            elif msg.code == g.EventCode.FAULT_RAISED:
                fault = "|".join(f.name for f in g.Fault if f & msg.detail)
                break
            elif msg.code == g.EventCode.STOPPED:
                break
        err = last.left_meas_counts - last.left_ref_counts if last else 0
    return top, err, fault


# Parse the command line and print one row per rate.
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target", choices=["avr", "python"], default="avr")
    ap.add_argument("rates", nargs="*", type=float, default=[300, 700, 1000, 1500, 2000, 3000])
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        for i, rate in enumerate(args.rates):
            top, err, fault = measure(args.target, rate, Path(tmp) / str(i))
            print(
                f"{args.target}: ref {rate:6.0f} counts/tick ({rate * 100:9,.0f} counts/s): "
                f"largest measured {top:8.1f}, end meas - ref {err:6d} counts, fault {fault}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
