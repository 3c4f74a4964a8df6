"""Soak: many uploads of varied tables through a faulty line, on each emulated robot.

    .venv/bin/python bench/soak_upload.py [--uploads 1000] [--max-seconds 600] [--target both]
        [--corrupt 1e-3] [--drop-frame 0.01] [--dup 1e-3] [--burst 1e-4] [--seed 1]

Each upload goes through the real host stack (Device.upload over a faulty:// port wrapped
around emu:// or the simavr robot's socket). After every upload the soak asks the device for its
STATUS over the same faulty line (retrying until it gets one) and compares the stored table's
length and CRC-32 with what it expects:

- success: Device.upload returned; the device must hold the new table, else it is a **silent
  corruption** (must be 0);
- failure: Device.upload raised a DeviceError (its one-line message is kept); the device must
  hold the old table, or the new one when only the acknowledgement of the commit was lost; any
  other content is a broken atomicity promise (must be 0).

Goodput is table bytes over upload time of the successful uploads, against the line-rate ceiling
of the target (simavr 10,695 B/s, Python emulator 11,520 B/s); both robots are paced to the wall
clock so that this time means what it means on a robot.
"""

from __future__ import annotations

import argparse
import collections
import random
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

CEILING_B_PER_S = {"avr": 16e6 / 1496, "python": 115200 / 10}
MAX_TABLE_BYTES = 440  # two tables must fit the Uno's 928-byte data region side by side
DEFAULT_FAULTS = {"corrupt": 1e-3, "drop_frame": 0.01, "dup": 1e-3, "burst": 1e-4}


@dataclass
class SoakResult:
    """What a soak on one target saw."""

    target: str
    attempted: int = 0
    succeeded: int = 0
    failed: int = 0
    silent_corruptions: int = 0
    kept_old: int = 0
    committed_new: int = 0  # failures whose commit had landed (its ACK was lost)
    broken: int = 0  # failures after which the device held neither table
    bytes_ok: int = 0
    seconds_ok: float = 0.0
    wall_s: float = 0.0
    retransmits: int = 0
    errors: collections.Counter = field(default_factory=collections.Counter)

    @property
    def goodput_b_per_s(self) -> float:
        """Table bytes per second over the successful uploads."""
        return self.bytes_ok / self.seconds_ok if self.seconds_ok else 0.0


# A valid table of random size (42..max_bytes) whose KEEP durations and geometry are random, so
# that two tables of one size still differ (and so do their CRCs).
def varied_table(rng: random.Random, max_bytes: int = MAX_TABLE_BYTES) -> bytes:
    from uktool.trajectory.format import KEEP, Segment, Table, TableHeader, encode_table

    n = (rng.randrange(42, max_bytes + 1) - 40) // 2
    left = [rng.randint(1, 31) for _ in range(n)]  # one byte each
    right = left[:]
    rng.shuffle(right)
    header = TableHeader(
        10_000,
        1440,
        rng.randrange(25_000, 40_000),
        rng.randrange(150_000, 250_000),
        sum(left),
        0,
        0,
    )
    return encode_table(
        Table(header, tuple(Segment(KEEP, d) for d in left), tuple(Segment(KEEP, d) for d in right))
    )


# STATUS over the faulty line, re-opening the session until an answer comes (bounded).
def stored_table(dev, attempts: int = 20) -> tuple[int, int]:
    from uktool.errors import DeviceError

    last: Exception | None = None
    for _ in range(attempts):
        try:
            dev.hello()
            st = dev.status()
            return st.table_len, st.table_crc32
        except DeviceError as exc:
            last = exc
    raise RuntimeError(f"device unreachable after {attempts} attempts: {last}")


# Run `uploads` uploads on the device at `url` (stop early after `max_seconds`).
def soak(
    target: str, url: str, uploads: int, seed: int, max_seconds: float, retries: int | None = None
) -> SoakResult:
    from uktool.device.session import Device
    from uktool.errors import DeviceError
    from uktool.wire.crc import table_crc32

    rng, res = random.Random(seed), SoakResult(target)
    start = time.monotonic()
    with Device.open(url) as dev:
        if retries is not None:  # fewer retransmissions: more failures, to test their outcome
            dev.link.retries = retries
        expected = stored_table(dev)
        while res.attempted < uploads and time.monotonic() - start < max_seconds:
            table = varied_table(rng)
            new = (len(table), table_crc32(table))
            res.attempted += 1
            try:
                result = dev.upload(table, force=True)
            except DeviceError as exc:
                res.failed += 1
                res.errors[_error_kind(str(exc), url)] += 1
                held = stored_table(dev)
                res.kept_old += held == expected
                res.committed_new += held == new and held != expected
                res.broken += held not in (expected, new)
                expected = held if held in (expected, new) else expected
                continue
            res.retransmits += result.retransmits
            held = stored_table(dev)
            if held != new:
                res.silent_corruptions += 1
            else:
                res.succeeded += 1
                res.bytes_ok += len(table)
                res.seconds_ok += result.seconds
            expected = held
    res.wall_s = time.monotonic() - start
    return res


# The message of a DeviceError without the port URL and numbers, to group failures by kind.
def _error_kind(message: str, url: str) -> str:
    import re

    text = message.replace(url, "PORT")
    return re.sub(r"\d+(\.\d+)?", "N", text)[:140]


# A faulty:// URL around `inner` with the soak's fault rates.
def faulty(inner: str, seed: int, faults: dict[str, float]) -> str:
    from uktool.sim.faulty import faulty_url

    return faulty_url(inner, seed=seed, **faults)


# Print one target's figures.
def show(res: SoakResult) -> None:
    ceiling = CEILING_B_PER_S[res.target]
    print(f"{res.target}: {res.attempted} uploads attempted in {res.wall_s:.1f} s")
    print(
        f"  succeeded {res.succeeded}, failed with a clear error {res.failed}, "
        f"silent corruptions {res.silent_corruptions}"
    )
    print(
        f"  after a failure: old table intact {res.kept_old}, new table committed (commit ACK "
        f"lost) {res.committed_new}, neither {res.broken}"
    )
    print(
        f"  mean goodput {res.goodput_b_per_s:,.0f} B/s = "
        f"{100 * res.goodput_b_per_s / ceiling:.1f} % of the {ceiling:,.0f} B/s ceiling; "
        f"{res.retransmits} retransmissions in successful uploads"
    )
    for kind, n in res.errors.most_common(5):
        print(f"  {n:5d} x {kind}")


# Run the soak on the chosen targets.
def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--uploads", type=int, default=1000)
    p.add_argument("--max-seconds", type=float, default=600.0, help="per target")
    p.add_argument("--target", choices=("both", "python", "avr"), default="both")
    p.add_argument("--seed", type=int, default=1)
    for name, value in DEFAULT_FAULTS.items():
        p.add_argument(f"--{name.replace('_', '-')}", type=float, default=value)
    p.add_argument(
        "--retries",
        type=int,
        default=None,
        help="link retransmissions before giving up (default: the protocol's 5)",
    )
    p.add_argument(
        "--eeprom-ms",
        type=float,
        default=0.0,
        help="Python emulator's EEPROM byte time (3.3 as on an Uno; simavr has none)",
    )
    args = p.parse_args(argv)
    faults = {k: getattr(args, k) for k in DEFAULT_FAULTS}
    print(
        "faults per byte: "
        + ", ".join(f"{k}={v:g}" for k, v in faults.items())
        + " (drop_frame per frame), both directions"
    )
    from uktool.sim import avr

    with tempfile.TemporaryDirectory() as tmp:
        if args.target in ("both", "python"):
            inner = f"emu://soak?realtime=1&state={tmp}/emu.json&eeprom_ms={args.eeprom_ms}"
            show(
                soak(
                    "python",
                    faulty(inner, args.seed, faults),
                    args.uploads,
                    args.seed,
                    args.max_seconds,
                    args.retries,
                )
            )
        if args.target in ("both", "avr"):
            why = avr.tools_missing() or (None if avr.default_firmware() else "firmware not built")
            if why:
                print(f"avr target skipped: {why}", file=sys.stderr)
                return 0
            avr.build()
            with avr.AvrRobot(
                avr.default_firmware(), eeprom_path=Path(tmp) / "ee.bin", realtime=True
            ) as robot:
                show(
                    soak(
                        "avr",
                        faulty(robot.url, args.seed, faults),
                        args.uploads,
                        args.seed,
                        args.max_seconds,
                        args.retries,
                    )
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
