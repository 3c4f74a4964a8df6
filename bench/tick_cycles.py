"""Control-tick cycles of a firmware ELF on the simulated ATmega328P, and the simulator's speed.

    .venv/bin/python bench/tick_cycles.py [--elf firmware/build/uno/firmware.elf] [--seconds 10]
                                          [--mission examples/circle.yaml | --idle]

Runs the ELF on the simavr virtual robot and prints the cycles the scope pin PC0 was high per
tick (mean, max), the share of the CPU the tick takes and the ratio of simulated to wall-clock
time. By default it uploads and runs a mission (the circle) over the real protocol, so the ticks
measured are those of a run: executor, both controllers, motor outputs and stall checks; `--idle`
measures an idle device for `--seconds` instead. Requirement for the real firmware: max <= 2,000
cycles per tick. Without --elf it uses the real firmware when built (make -C firmware uno), else
the harness test firmware (whose tick is a known busy loop), which is always measured idle.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

REQUIREMENT_MAX_CYCLES = 2000


# Parse the command line.
def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elf", type=Path, default=None, help="firmware ELF (ATmega328P)")
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds to run")
    parser.add_argument("--realtime", action="store_true", help="pace to the wall clock")
    parser.add_argument(
        "--mission",
        type=Path,
        default=Path("examples/circle.yaml"),
        help="mission to upload and run while measuring",
    )
    parser.add_argument("--idle", action="store_true", help="measure without running a table")
    parser.add_argument(
        "--profile",
        type=Path,
        default=None,
        metavar="FILE",
        help="write the tick's cycles per instruction address to FILE and print "
        "where they go (functions, source lines)",
    )
    parser.add_argument(
        "--tick-log",
        type=Path,
        default=None,
        metavar="FILE",
        help="write one line per tick (rise cycle, span, own cycles) to FILE and "
        "print the longest ticks",
    )
    return parser.parse_args(argv)


# The longest ticks of a --tick-log file (by their own cycles), as printable lines.
def longest_ticks(path: Path, count: int = 5) -> list[str]:
    rows = [tuple(int(v) for v in line.split()) for line in path.read_text().splitlines() if line]
    rows.sort(key=lambda r: r[2], reverse=True)
    return [
        f"  at {rise / 16e6:9.4f} s: own {own}, span {span}" for rise, span, own in rows[:count]
    ]


# Upload and run a mission on the robot's port until the device reports the run over.
def drive_run(url: str, mission: Path) -> None:
    from uktool.device.run import fault_names, run_header, run_table
    from uktool.device.session import Device
    from uktool.device.upload import apply_params, prepare_table

    prepared = prepare_table(mission)
    with Device.open(url) as dev:
        apply_params(dev, prepared.device_params)
        up = dev.upload(prepared.data)
        outcome = run_table(dev, run_header(dev, up.crc32, prepared, str(mission)), None)
    print(
        f"run:             {mission} {outcome.outcome}, {outcome.rows} telemetry frames"
        + (f" ({fault_names(outcome.fault_bits)})" if outcome.fault_bits else "")
    )


# Run the ELF on the harness and print the figures.
def main(argv: list[str] | None = None) -> int:
    from uktool.sim import avr

    args = parse_args(argv)
    why = avr.tools_missing()
    if why:
        print(f"tick_cycles: cannot build the harness: {why}", file=sys.stderr)
        return 1
    avr.build()
    elf = args.elf or avr.default_firmware() or avr.TEST_FIRMWARE
    with tempfile.TemporaryDirectory() as tmp:
        idle = args.idle or elf == avr.TEST_FIRMWARE
        profile = args.profile
        extra = (("--profile", str(profile)) if profile else ()) + (
            ("--tick-log", str(args.tick_log)) if args.tick_log else ()
        )
        robot = avr.AvrRobot(
            elf,
            eeprom_path=Path(tmp) / "eeprom.bin",
            duration_s=args.seconds if idle else None,
            realtime=args.realtime,
            extra_args=extra,
        )
        robot.start()
        if idle:
            robot.wait(timeout_s=max(60.0, 5 * args.seconds))
        else:
            drive_run(robot.url, args.mission)
        robot.stop()
        stats = robot.stats()
        if args.profile and stats["tick"]["count"]:
            sys.path.insert(0, str(Path(__file__).resolve().parent))  # as a module or a script
            from avr_profile import report

            report(elf, profile, stats["tick"]["count"])
    tick = stats["tick"]
    print(f"firmware:        {elf}")
    print(
        f"simulated:       {stats['sim_time_s']:.3f} s in {stats['wall_time_s']:.3f} s wall "
        f"({stats['realtime_ratio']:.2f}x real time)"
    )
    if tick["count"] == 0:
        print("ticks:           none seen on the scope pin PC0")
        return 0
    verdict = "within" if tick["max_cycles"] <= REQUIREMENT_MAX_CYCLES else "OVER"
    own_verdict = "within" if tick["own_max_cycles"] <= REQUIREMENT_MAX_CYCLES else "OVER"
    print(f"ticks:           {tick['count']} ({tick['count'] / stats['sim_time_s']:.2f} Hz)")
    print(
        f"cycles per tick: mean {tick['mean_cycles']:.1f}, max {tick['max_cycles']}, "
        f"min {tick['min_cycles']} ({verdict} the {REQUIREMENT_MAX_CYCLES}-cycle budget)"
    )
    print(
        f"  own (no ISRs): mean {tick['own_mean_cycles']:.1f}, max {tick['own_max_cycles']} "
        f"({own_verdict} the budget; the span above includes interrupt handlers that ran in it)"
    )
    print(f"CPU share:       {100 * tick['cpu_share']:.3f} %")
    if args.tick_log:
        print("longest ticks:")
        print("\n".join(longest_ticks(args.tick_log)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
