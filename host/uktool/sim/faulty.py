"""Fault injection on a serial line: the options and the byte transformer behind `faulty://`.

    faulty://?inner=<URL-encoded port URL>&corrupt=1e-3&drop=0.01&dup=0.005
             &burst=1e-4&burst_len=8&delay_ms=5&seed=1&dir=both&record=FILE&sigint_after=N,M
             &blackout=N,MS

Every probability is per byte. `dir` says which way the faults act: `both` (default), `tx` (host to
device only) or `rx` (device to host only). Each direction has its own random generator seeded
from `seed`, so a run is reproducible whatever the reads' chunking. `record=FILE` appends every
byte the host writes (before faults) to FILE: a test that wants proof nothing was sent checks
that FILE was never created. `sigint_after=N,M,...` raises SIGINT in the host's own process
right after the write that brings the bytes it has written to N (then to M...): a Ctrl-C at a
chosen point of an exchange, for tests. `blackout=N,MS` loses every byte after the first N
that pass a direction, for MS ms of wall-clock time from the first byte lost (`blackout=N`: for
good, a pulled cable): with `dir=tx` the host goes silent while the device's telemetry still
arrives. Build URLs with `faulty_url()`; the pyserial handler is
uktool.sim.protocol_faulty.
"""

from __future__ import annotations

import random
from collections import deque
from dataclasses import dataclass, field, replace
from typing import TypedDict, Unpack
from urllib.parse import parse_qsl, quote, urlencode, urlsplit

from uktool.errors import InputError

OPTION_HELP: dict[str, str] = {
    "inner": "the port URL or path the faults are put in front of (URL-encoded), required",
    "corrupt": "probability that a byte has one random bit flipped (0..1, default 0)",
    "drop": "probability that a byte is lost (0..1, default 0)",
    "dup": "probability that a byte is delivered twice (0..1, default 0)",
    "drop_frame": "probability that a whole frame (up to its 0x00 delimiter) is lost (0..1)",
    "burst": "probability that a burst of errors starts at a byte (0..1, default 0)",
    "burst_len": "bytes replaced by random ones in one burst (1..4096, default 8)",
    "delay_ms": "extra latency of every byte, ms (0..10000, default 0)",
    "seed": "seed of the fault generators (integer, default 1)",
    "dir": "both (default), tx (host to device) or rx (device to host)",
    "record": "file that receives every byte the host writes (none by default)",
    "sigint_after": "comma list of host byte counts: SIGINT in this process after the write "
    "that reaches each (none by default)",
    "blackout": "N,MS: lose every byte after the first N for MS ms of wall time (N alone: for "
    "good; none by default)",
}


@dataclass(frozen=True)
class FaultSpec:
    """The faults of one direction of the line (all probabilities per byte)."""

    corrupt: float = 0.0
    drop: float = 0.0
    dup: float = 0.0
    drop_frame: float = 0.0
    burst: float = 0.0
    burst_len: int = 8
    delay_ms: float = 0.0
    blackout_after: int = -1  # bytes that pass before the blackout (-1: none)
    blackout_ms: float = 0.0  # its length on the wall clock (0: for good)

    @property
    def clean(self) -> bool:
        """True when this direction passes bytes unchanged and on time."""
        return not (
            self.corrupt
            or self.drop
            or self.dup
            or self.drop_frame
            or self.burst
            or self.delay_ms
            or self.blackout_after >= 0
        )


class FaultFields(TypedDict, total=False):
    """Keyword arguments naming FaultSpec fields (for with_faults)."""

    corrupt: float
    drop: float
    dup: float
    drop_frame: float
    burst: float
    burst_len: int
    delay_ms: float
    blackout_after: int
    blackout_ms: float


@dataclass(frozen=True)
class FaultyOptions:
    """A parsed faulty:// URL: the inner port, the faults per direction, the seed."""

    inner: str
    tx: FaultSpec = field(default_factory=FaultSpec)
    rx: FaultSpec = field(default_factory=FaultSpec)
    seed: int = 1
    record: str | None = None
    sigint_after: tuple[int, ...] = ()  # host byte counts after which SIGINT is raised


@dataclass
class FaultCounts:
    """What one direction did to the bytes that passed it."""

    bytes_in: int = 0
    bytes_out: int = 0
    corrupted: int = 0
    dropped: int = 0
    duplicated: int = 0
    frames_dropped: int = 0
    bursts: int = 0


# Build a faulty:// URL around `inner` with the given options (None values left out).
def faulty_url(inner: str, **options: object) -> str:
    pairs = [("inner", inner)] + [(k, str(v)) for k, v in options.items() if v is not None]
    return "faulty://?" + urlencode(pairs, quote_via=quote, safe="")


# Parse a number option, raising InputError naming the URL, the option and the value.
def _number(url: str, key: str, text: str, lo: float, hi: float, kind: type = float) -> float:
    try:
        value = kind(text)
    except ValueError:
        raise InputError(url, key, f"expected a {kind.__name__}, got {text!r}") from None
    if not lo <= value <= hi:
        raise InputError(url, key, f"expected {lo:g}..{hi:g}, got {text!r}")
    return value


# Parse `faulty://?inner=...&...` into options; InputError for anything unknown or out of range.
def parse_url(url: str) -> FaultyOptions:
    parts = urlsplit(url)
    if parts.scheme.lower() != "faulty":
        raise InputError(url, "", "not a faulty:// URL")
    spec: dict[str, object] = {}
    inner, seed, direction, record = "", 1, "both", None
    sigint: tuple[int, ...] = ()
    for raw_key, text in parse_qsl(parts.query, keep_blank_values=True):
        key = raw_key.strip().lower().replace("-", "_")
        if key not in OPTION_HELP:
            raise InputError(url, key, f"unknown option (known: {', '.join(OPTION_HELP)})")
        if key == "inner":
            inner = text
        elif key == "seed":
            seed = int(_number(url, key, text, -(2**63), 2**63, int))
        elif key == "dir":
            if text not in ("both", "tx", "rx"):
                raise InputError(url, key, f"expected both, tx or rx, got {text!r}")
            direction = text
        elif key == "record":
            record = text or None
        elif key == "sigint_after":
            sigint = tuple(
                sorted(int(_number(url, key, n, 1, 2**31, int)) for n in text.split(",") if n)
            )
        elif key == "burst_len":
            spec[key] = int(_number(url, key, text, 1, 4096, int))
        elif key == "delay_ms":
            spec[key] = _number(url, key, text, 0.0, 10_000.0)
        elif key == "blackout":
            after, _, ms = text.partition(",")
            spec["blackout_after"] = int(_number(url, key, after, 0, 2**31, int))
            spec["blackout_ms"] = _number(url, key, ms, 0.0, 3_600_000.0) if ms else 0.0
        else:
            spec[key] = _number(url, key, text, 0.0, 1.0)
    if not inner:
        raise InputError(url, "inner", "missing: give the port to wrap, e.g. inner=emu%3A%2F%2F")
    if inner.lower().startswith("faulty://"):
        raise InputError(url, "inner", "a faulty:// port cannot wrap another faulty:// port")
    faults = FaultSpec(**spec)  # type: ignore[arg-type]
    clean = FaultSpec()
    return FaultyOptions(
        inner,
        faults if direction in ("both", "tx") else clean,
        faults if direction in ("both", "rx") else clean,
        seed,
        record,
        sigint,
    )


class FaultLine:
    """One direction of the line: applies its faults to bytes and holds them for the delay."""

    def __init__(self, spec: FaultSpec, seed: int) -> None:
        self.spec = spec
        self.rng = random.Random(seed)
        self.counts = FaultCounts()
        self._burst_left = 0
        self._frame_start, self._dropping_frame = True, False
        self._held: deque[tuple[float, int]] = deque()  # (release time s, byte)
        self._dark_from: float | None = None  # when the blackout began

    # Apply the faults to `data` sent at time `now_s`; the survivors wait out the delay.
    def push(self, data: bytes, now_s: float) -> None:
        release = now_s + self.spec.delay_ms / 1000.0
        for byte in data:
            if self._dark(now_s):
                self.counts.bytes_in += 1
                self.counts.dropped += 1
                continue
            for out in self._transform(byte):
                self._held.append((release, out))

    # True while the blackout loses the next byte (it begins once blackout_after bytes passed).
    def _dark(self, now_s: float) -> bool:
        s = self.spec
        if s.blackout_after < 0 or self.counts.bytes_in < s.blackout_after:
            return False
        if self._dark_from is None:
            self._dark_from = now_s
        return not s.blackout_ms or now_s < self._dark_from + s.blackout_ms / 1000.0

    # Bytes whose delay has passed by `now_s`, in order.
    def pop_ready(self, now_s: float) -> bytes:
        out = bytearray()
        while self._held and self._held[0][0] <= now_s:
            out.append(self._held.popleft()[1])
        self.counts.bytes_out += len(out)
        return bytes(out)

    # Bytes still held back by the delay.
    @property
    def held(self) -> int:
        """How many bytes wait for their delay to pass."""
        return len(self._held)

    # Time the next held byte is due, or None.
    def next_release_s(self) -> float | None:
        return self._held[0][0] if self._held else None

    # Forget the bytes still held (an input or output buffer reset).
    def clear(self) -> None:
        self._held.clear()

    # What one byte becomes on this line: nothing, itself, a damaged copy, or two copies.
    def _transform(self, byte: int) -> list[int]:
        s, rng, c = self.spec, self.rng, self.counts
        c.bytes_in += 1
        if s.clean:
            return [byte]
        if self._frame_start and s.drop_frame:
            self._dropping_frame = rng.random() < s.drop_frame
            c.frames_dropped += self._dropping_frame
        self._frame_start = byte == 0
        if self._dropping_frame:
            self._dropping_frame = byte != 0
            c.dropped += 1
            return []
        if self._burst_left == 0 and s.burst and rng.random() < s.burst:
            self._burst_left = s.burst_len
            c.bursts += 1
        if self._burst_left:
            self._burst_left -= 1
            c.corrupted += 1
            return [rng.randrange(256)]
        if s.drop and rng.random() < s.drop:
            c.dropped += 1
            return []
        if s.corrupt and rng.random() < s.corrupt:
            c.corrupted += 1
            byte ^= 1 << rng.randrange(8)
        if s.dup and rng.random() < s.dup:
            c.duplicated += 1
            return [byte, byte]
        return [byte]


# Both directions of one faulty line, seeded from the options (tx: seed, rx: seed + 1).
def make_lines(opts: FaultyOptions) -> tuple[FaultLine, FaultLine]:
    return FaultLine(opts.tx, opts.seed), FaultLine(opts.rx, opts.seed + 1)


# The same options with other faults in both directions (for benchmarks that sweep rates).
def with_faults(opts: FaultyOptions, **faults: Unpack[FaultFields]) -> FaultyOptions:
    return replace(opts, tx=replace(opts.tx, **faults), rx=replace(opts.rx, **faults))
