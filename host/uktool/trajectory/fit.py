"""Greedy fitting of one wheel's planned travel with SLOPE / CURVE / KEEP / SLOPE_CURVE segments.

Works in counts and ticks. `p[k]` is the planned travel at the end of tick k-1 (p[0] = 0), so
tick k should move `rates[k] = p[k+1] - p[k]` counts. Each segment is the longest one (per bit)
that keeps the executor's rate within `tol_rate` of the plan and its position within `tol_pos_mid`
at every tick and within `tol_pos` at the segment's last tick. The state between segments is the
exact integer state of the executor, so no rounding accumulates from one segment to the next.

Every candidate is a segment with a known starting slope D and one unknown integer payload x
(the slope of SLOPE, the curve of CURVE / SLOPE_CURVE); each tick i of the segment bounds x to an
interval, and the segment may last as long as the running intersection holds an integer.

One candidate is a pair of segments, "set the rate, then hold": a one-tick SLOPE / SLOPE_CURVE
that steps the rate to R0 + x·2^curve_shift, then a SLOPE 0 that keeps it. Its unknown x is the
new rate in curve quanta, so a cruise or a stand-still costs a constant number of bytes whatever
its length (the greedy would otherwise correct a 1-tick-scale drift every few hundred ticks).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from uktool.trajectory.format import (
    CURVE,
    DEFAULT_CODES,
    KEEP,
    MAX_K,
    SLOPE,
    SLOPE_CURVE,
    Codes,
    Segment,
    exp_golomb_bits,
    zigzag,
)

Q32 = float(2**32)
_FIRST_WINDOW = 256
_CHORD_HORIZONS = (8, 16, 32)  # ticks over which SLOPE_CURVE guesses a starting slope by a chord
_LSQ_HORIZONS = (48, 64, 96, 128, 192, 256, 384, 512, 1024)  # ... and by least squares
_COEFFICIENT_CACHE = 64  # (kinds, block) pairs kept per fit: the first block is most calls
_MAX_BLOCK = 16_384  # ticks of the largest block a candidate is read in (~14 MB of temporaries)
_POLY_TABLE = _MAX_BLOCK  # ticks of a segment whose powers are tabled (past them: computed)
HOLD = 4  # not a segment kind: the candidate "set the rate, then hold" (two segments)


@dataclass
class WheelState:
    """Exact Q32 executor state between segments (P, R, D) and the ticks done so far."""

    p: int = 0
    r: int = 0
    d: int = 0
    tick: int = 0

    # Advance over one segment with starting slope d and constant J (closed form, exact).
    def advance(self, n: int, d: int, j: int) -> None:
        t2, t3 = n * (n + 1) // 2, n * (n + 1) * (n + 2) // 6
        self.p += n * self.r + d * t2 + j * t3
        self.r += n * d + j * t2
        self.d = d + n * j
        self.tick += n


@dataclass(frozen=True)
class FitSpec:
    """Tolerances (counts/tick, counts) and payload scales (the header's shifts)."""

    tol_rate: float  # |rate - plan| at every tick, counts/tick
    tol_pos: float  # |position - plan| at the end of every segment, counts
    tol_pos_mid: float  # |position - plan| at every tick, counts
    tol_rate_end: float  # |rate - plan| at the end of every segment, counts/tick
    slope_shift: int
    curve_shift: int
    codes: Codes = DEFAULT_CODES  # the exp-Golomb orders the cost model counts bits with


# Bits of a segment in the version 3 stream under `codes` (a payload outside int32 costs what its
# 64-bit zigzag would: the compiler refuses such a table afterwards, it only has to cost a lot).
def segment_cost(seg: Segment, codes: Codes) -> int:
    bits = 2 + exp_golomb_bits(seg.ticks - 1, codes.k_ticks)
    if seg.kind in (SLOPE, SLOPE_CURVE):
        bits += exp_golomb_bits(zigzag(seg.slope), codes.k_slope)
    if seg.kind in (CURVE, SLOPE_CURVE):
        bits += exp_golomb_bits(zigzag(seg.curve), codes.k_curve)
    return bits


@dataclass(frozen=True)
class _Poly:
    """Powers of the tick index i = 1..N inside a segment: i, i(i+1)/2, i(i+1)(i+2)/6."""

    i: np.ndarray
    t2: np.ndarray
    t3: np.ndarray
    coef_cache: dict = field(default_factory=dict, compare=False, repr=False)
    normal_cache: dict = field(default_factory=dict, compare=False, repr=False)

    @staticmethod
    def make(n: int) -> _Poly:
        """Tables for the first min(n, _POLY_TABLE) ticks of a segment (`powers` gives any)."""
        i = np.arange(1, min(n, _POLY_TABLE) + 1, dtype=np.float64)
        t2 = i * (i + 1) / 2
        return _Poly(i, t2, t2 * (i + 2) / 3)

    # i, i(i+1)/2 and i(i+1)(i+2)/6 at ticks start + 1..end of a segment: from the tables, or
    # past them computed the same way (the same floats).
    def powers(self, start: int, end: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if end <= len(self.i):
            return self.i[start:end], self.t2[start:end], self.t3[start:end]
        i = np.arange(start + 1, end + 1, dtype=np.float64)
        t2 = i * (i + 1) / 2
        return i, t2, t2 * (i + 2) / 3

    # What one unit of each candidate's payload changes in rate and position at ticks
    # start + 1..end (infinite for KEEP, which has none): they depend on the kinds, the block and
    # the shifts alone, so each small block's are computed once per fit and then reused.
    def coefficients(
        self, kinds: np.ndarray, start: int, end: int, slope_shift: int, curve_shift: int
    ) -> tuple[np.ndarray, np.ndarray]:
        key = (kinds.tobytes(), start, end, slope_shift, curve_shift)
        found = self.coef_cache.get(key)
        if found is None:
            i, t2, t3 = self.powers(start, end)
            slope_kind = (kinds == SLOPE)[:, None]
            hold = (kinds == HOLD)[:, None]
            keep = (kinds == KEEP)[:, None]
            q_slope, q_curve = 2.0**slope_shift / Q32, 2.0**curve_shift / Q32
            coef_r = np.where(
                slope_kind, i * q_slope, np.where(hold, q_curve + 0 * i, t2 * q_curve)
            )
            coef_p = np.where(slope_kind, t2 * q_slope, np.where(hold, i * q_curve, t3 * q_curve))
            found = (np.where(keep, np.inf, coef_r), np.where(keep, np.inf, coef_p))
            if len(self.coef_cache) < _COEFFICIENT_CACHE and end - start <= _FIRST_WINDOW:
                self.coef_cache[key] = found
        return found

    # The least-squares normal matrix (i·i, i·t2, t2·t2) of the first m ticks, computed once.
    def normal(self, m: int) -> tuple[float, float, float]:
        found = self.normal_cache.get(m)
        if found is None:
            i, t2, _ = self.powers(0, m)
            found = self.normal_cache[m] = (i @ i, i @ t2, t2 @ t2)
        return found


class OverBudget(Exception):
    """The segments fitted so far already take more bits than the budget (the fit stops)."""

    def __init__(self, size: int, tick: int):
        super().__init__(f"{size} bits by tick {tick}")
        self.size, self.tick = size, tick


class BitBound:
    """A lower bound of the stream bits of a table that contains the segments added so far.

    The writer codes each field with the order that is best for the whole table; for any order,
    the fields' bits over all segments are at least those over the segments added so far, so
    the least over the orders of those partial sums bounds the table's bits from below."""

    def __init__(self) -> None:
        self.count = 0
        self.sums = [[0] * (MAX_K + 1) for _ in range(3)]  # ticks, slope, curve: bits per order

    # Count one more segment.
    def add(self, seg: Segment) -> None:
        self.count += 1
        self._add(0, seg.ticks - 1)
        if seg.kind in (SLOPE, SLOPE_CURVE):
            self._add(1, zigzag(seg.slope))
        if seg.kind in (CURVE, SLOPE_CURVE):
            self._add(2, zigzag(seg.curve))

    # Add the bits of value u under every order to field f's sums.
    def _add(self, f: int, u: int) -> None:
        sums = self.sums[f]
        for k in range(MAX_K + 1):
            sums[k] += 2 * (u + (1 << k)).bit_length() - 1 - k

    # The bound, in bits.
    def bits(self) -> int:
        return 2 * self.count + sum(min(sums) for sums in self.sums)


# Fit one wheel: the list of segments whose replay follows `p` within the spec's tolerances.
# The fit is greedy and never takes a segment back, so the segments emitted so far are part of
# the table: once `bound` (shared with the other wheel's fit, which adds its segments to it)
# passes `budget` bits it stops with OverBudget. `on_tick(tick, ticks)` hears how far it has
# come every 64 segments.
def fit_wheel(
    p: np.ndarray,
    spec: FitSpec,
    budget: int | None = None,
    on_tick: Callable[[int, int], None] | None = None,
    bound: BitBound | None = None,
) -> list[Segment]:
    rates = np.diff(p)
    poly = _Poly.make(len(rates))
    st = WheelState()
    segments: list[Segment] = []
    if budget is not None and bound is None:
        bound = BitBound()
    while st.tick < len(rates):
        for seg in _best_segment(st, p, rates, spec, poly):
            segments.append(seg)
            st = _after(st, seg, spec)
            if bound is not None:
                bound.add(seg)
        if budget is not None and bound is not None and bound.bits() > budget:
            raise OverBudget(bound.bits(), st.tick)
        if on_tick is not None and not len(segments) % 64:
            on_tick(st.tick, len(rates))
    return segments


# The candidate (one segment or a hold's two) from `st` with the most ticks per bit.
def _best_segment(
    st: WheelState, p: np.ndarray, rates: np.ndarray, spec: FitSpec, poly: _Poly
) -> tuple[Segment, ...]:
    ranked = _candidates(st, p, rates, spec, poly)
    if not ranked:
        raise ArithmeticError(f"no segment fits at tick {st.tick}")
    return ranked[0][1]


# The executor state after `seg` starting from `st`.
def _after(st: WheelState, seg: Segment, spec: FitSpec) -> WheelState:
    out = WheelState(st.p, st.r, st.d, st.tick)
    d = seg.slope << spec.slope_shift if seg.kind in (SLOPE, SLOPE_CURVE) else st.d
    j = seg.curve << spec.curve_shift if seg.kind in (CURVE, SLOPE_CURVE) else 0
    out.advance(seg.ticks, d, j)
    return out


# Every candidate from `st` as (ticks per bit, its segments, bits), best first (ties: the
# order of the kinds, so the fit is deterministic).
def _candidates(
    st: WheelState, p: np.ndarray, rates: np.ndarray, spec: FitSpec, poly: _Poly
) -> list[tuple[float, tuple[Segment, ...], int]]:
    kinds = [KEEP, SLOPE, CURVE]
    slopes = [st.d, 0, st.d]
    if spec.slope_shift >= spec.curve_shift:
        kinds.append(HOLD)
        slopes.append(0)
    for guess in _slope_guesses(st, rates, poly):
        kinds.append(SLOPE_CURVE)
        slopes.append(round(guess * Q32 / 2.0**spec.slope_shift) << spec.slope_shift)
    n, value = _longest(np.array(kinds), slopes, st, p, rates, spec, poly)
    out = []
    for kind, d, ticks, x in zip(kinds, slopes, n, value, strict=True):
        if ticks == 0:
            continue
        segs = _make(kind, int(ticks), int(x), d >> spec.slope_shift, spec)
        size = sum(segment_cost(s, spec.codes) for s in segs)
        out.append((ticks / size, segs, size))
    out.sort(key=lambda c: -c[0])
    return out


# Starting slopes (counts/tick²) worth trying: chords and least-squares quadratics of the plan.
def _slope_guesses(st: WheelState, rates: np.ndarray, poly: _Poly) -> list[float]:
    r0 = st.r / Q32
    left = len(rates) - st.tick
    guesses = []
    for horizon in _CHORD_HORIZONS:
        m = min(horizon, left)
        guesses.append((rates[st.tick + m - 1] - r0) / m)
    for horizon in _LSQ_HORIZONS:
        m = min(horizon, left)
        if m < 8:
            break
        want = rates[st.tick : st.tick + m] - r0
        i, t2, _ = poly.powers(0, m)
        a11, a12, a22 = poly.normal(m)
        b1, b2 = i @ want, t2 @ want
        guesses.append((b1 * a22 - b2 * a12) / (a11 * a22 - a12 * a12))
        if m == left:
            break
    return guesses


# Build a candidate's segments from its searched payload (and the fixed slope of SLOPE_CURVE).
def _make(kind: int, n: int, x: int, slope: int, spec: FitSpec) -> tuple[Segment, ...]:
    if kind == SLOPE:
        return (Segment(SLOPE, n, slope=x),)
    if kind == CURVE:
        return (Segment(CURVE, n, curve=x),)
    if kind == SLOPE_CURVE:
        return (Segment(SLOPE_CURVE, n, slope=slope, curve=x),)
    if kind == HOLD:
        return _hold(n, x, spec)
    return (Segment(KEEP, n),)


# "Set the rate, then hold": a one-tick step of x curve quanta (slope part rounded to the
# nearest slope quantum, the rest as the curve), then SLOPE 0 for the other n - 1 ticks.
def _hold(n: int, x: int, spec: FitSpec) -> tuple[Segment, ...]:
    step = x << spec.curve_shift
    half = (1 << spec.slope_shift) >> 1
    a = (step + half) >> spec.slope_shift
    b = (step - (a << spec.slope_shift)) >> spec.curve_shift
    first = Segment(SLOPE, 1, slope=a) if b == 0 else Segment(SLOPE_CURVE, 1, slope=a, curve=b)
    return (first,) if n == 1 else (first, Segment(SLOPE, n - 1, slope=0))


# Per candidate, how many ticks it can run (0: none) and its payload: the ticks are read in
# blocks that grow from _FIRST_WINDOW to at most _MAX_BLOCK, each candidate only until its
# in-segment bounds break (the running bounds carried from block to block), so a segment as long
# as the whole run costs memory for one block, not for the run.
def _longest(
    kinds: np.ndarray,
    slopes: list[int],
    st: WheelState,
    p: np.ndarray,
    rates: np.ndarray,
    spec: FitSpec,
    poly: _Poly,
) -> tuple[np.ndarray, np.ndarray]:
    left = len(rates) - st.tick
    todo = np.arange(len(kinds))
    n = np.zeros(len(kinds), dtype=np.int64)
    value = np.zeros(len(kinds), dtype=object)
    lo = np.full(len(kinds), -np.inf)
    hi = np.full(len(kinds), np.inf)
    start, size = 0, _FIRST_WINDOW
    while todo.size:
        end = min(left, start + size)
        block = _Block(start, end, lo[todo], hi[todo])
        dn, dv, reach = _longest_in(
            kinds[todo], [slopes[k] for k in todo], st, p, rates, spec, poly, block
        )
        found = dn > 0  # a later block's end supersedes an earlier one's
        n[todo[found]] = dn[found]
        value[todo[found]] = np.array(dv, dtype=object)[found]
        lo[todo], hi[todo] = block.lo, block.hi
        if end == left:
            break
        todo = todo[reach == end]
        start, size = end, min(size * 4, _MAX_BLOCK)
    return n, value


@dataclass
class _Block:
    """Ticks start..end - 1 of a segment's candidates and their running payload bounds (lo, hi:
    the bounds of every tick before `start`), which _longest_in moves on to `end`."""

    start: int
    end: int
    lo: np.ndarray
    hi: np.ndarray


# The candidates within one block of ticks: the ticks each can run, counted from the segment's
# start (0 if it ends at none of the block's ticks), its payload there, and the tick its
# in-segment bounds hold up to (the block's end if they hold throughout).
def _longest_in(
    kinds: np.ndarray,
    slopes: list[int],
    st: WheelState,
    p: np.ndarray,
    rates: np.ndarray,
    spec: FitSpec,
    poly: _Poly,
    block: _Block,
) -> tuple[np.ndarray, list[int], np.ndarray]:
    w0, w1 = block.start, block.end
    i, t2, _ = poly.powers(w0, w1)
    k = st.tick
    d0 = np.array([d / Q32 for d in slopes])[:, None]
    slope_kind = (kinds == SLOPE)[:, None]
    hold = (kinds == HOLD)[:, None]
    base_r = rates[k + w0 : k + w1] - st.r / Q32
    base_p = (p[k + 1 + w0 : k + 1 + w1] - st.p / Q32) - i * (st.r / Q32)
    # errors with the unknown payload at 0, and what one unit of the payload changes
    want_r = np.where(slope_kind | hold, base_r, base_r - i * d0)
    want_p = np.where(slope_kind | hold, base_p, base_p - t2 * d0)
    keep = (kinds == KEEP)[:, None]
    coef_r, coef_p = poly.coefficients(kinds, w0, w1, spec.slope_shift, spec.curve_shift)
    lo = np.maximum((want_r - spec.tol_rate) / coef_r, (want_p - spec.tol_pos_mid) / coef_p)
    hi = np.minimum((want_r + spec.tol_rate) / coef_r, (want_p + spec.tol_pos_mid) / coef_p)
    if keep.any():  # KEEP has no payload: feasible where the bounds hold with x = 0
        ok_keep = (np.abs(want_r) <= spec.tol_rate) & (np.abs(want_p) <= spec.tol_pos_mid)
        lo = np.where(keep, np.where(ok_keep, 0.0, 1.0), lo)
        hi = np.where(keep, 0.0, hi)
    lo = np.maximum.accumulate(np.hstack((block.lo[:, None], lo)), axis=1)[:, 1:]
    hi = np.minimum.accumulate(np.hstack((block.hi[:, None], hi)), axis=1)[:, 1:]
    block.lo, block.hi = lo[:, -1], hi[:, -1]
    ok = np.ceil(lo) <= np.floor(hi)
    reach = np.where(ok.all(axis=1), w1, w0 + np.argmin(ok, axis=1))
    # at the last tick the position and rate must also be within the (tighter) end bounds
    end_lo, end_hi = lo, hi
    for want, coef, tol in ((want_p, coef_p, spec.tol_pos), (want_r, coef_r, spec.tol_rate_end)):
        end_lo = np.maximum(end_lo, np.where(keep, 0.0, (want - tol) / coef))
        end_hi = np.minimum(end_hi, np.where(keep, 0.0, (want + tol) / coef))
    end_lo, end_hi = np.ceil(end_lo), np.floor(end_hi)
    keep_end = (np.abs(want_p) <= spec.tol_pos) & (np.abs(want_r) <= spec.tol_rate_end)
    end_ok = (end_lo <= end_hi) & np.where(keep, keep_end, True)
    end_ok &= np.arange(w0, w1)[None, :] < reach[:, None]
    n = np.where(end_ok.any(axis=1), w1 - np.argmax(end_ok[:, ::-1], axis=1), 0)
    rows = np.arange(len(kinds))
    c = np.maximum(n - 1 - w0, 0)
    values = _pick(
        end_lo[rows, c],
        end_hi[rows, c],
        want_r[rows, c],
        coef_r[rows, c],
        want_p[rows, c],
        coef_p[rows, c],
        spec,
    )
    payloads = [
        0 if m == 0 or kind == KEEP else int(v) for m, kind, v in zip(n, kinds, values, strict=True)
    ]
    return n, payloads, reach


# Per candidate, the payload in [lo, hi] leaving the smallest normalised error at the end.
def _pick(
    lo: np.ndarray,
    hi: np.ndarray,
    want_r: np.ndarray,
    coef_r: np.ndarray,
    want_p: np.ndarray,
    coef_p: np.ndarray,
    spec: FitSpec,
) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        ideal_r, ideal_p = want_r / coef_r, want_p / coef_p
        options = np.stack((lo, hi, (lo + hi) / 2, ideal_r, ideal_p, (ideal_r + ideal_p) / 2))
        options = np.clip(np.round(np.nan_to_num(options)), lo, hi)
        cost = np.maximum(
            np.abs(want_r - options * coef_r) / spec.tol_rate,
            np.abs(want_p - options * coef_p) / spec.tol_pos,
        )
    cost = np.nan_to_num(cost, nan=np.inf)
    return options[np.argmin(cost, axis=0), np.arange(options.shape[1])]


@dataclass(frozen=True)
class _Node:
    """A partial fit in the beam: the executor state after its segments, and their bits."""

    state: WheelState
    segments: tuple[Segment, ...]
    bits: int


# Beam search over bits: the partial fits are grouped by the bits they take (`group` bits to a
# group); from the fewest bits up, the `width` furthest of a group are each extended by their
# `branch` best candidates (a group is dropped where a fit `slack` or more groups cheaper
# already got as far). The first group with a fit at the end gives the fewest bits the beam
# found. Deterministic: the effort is a number of extensions (`max_expansions`), not a time;
# past it, or past `budget` bits, None.
def beam_wheel(
    p: np.ndarray,
    spec: FitSpec,
    budget: int,
    max_expansions: int,
    width: int = 8,
    branch: int = 4,
    slack: int = 4,
    group: int = 4,
) -> list[Segment] | None:
    rates = np.diff(p)
    poly = _Poly.make(len(rates))
    levels: dict[int, list[_Node]] = {0: [_Node(WheelState(), (), 0)]}
    reached: dict[int, int] = {}  # group -> furthest tick of that group already extended
    expansions = 0
    while levels:
        level = min(levels)
        nodes = sorted(levels.pop(level), key=lambda n: (-n.state.tick, n.bits))
        done = [n for n in nodes if n.state.tick == len(rates)]
        if done:
            best = min(done, key=lambda n: n.bits)
            return list(best.segments) if best.bits <= budget else None
        if level * group > budget:
            return None
        nodes = nodes[:width]
        ahead = max((t for g, t in reached.items() if g <= level - slack), default=-1)
        nodes = [n for n in nodes if n.state.tick > ahead]
        if nodes:
            reached[level] = nodes[0].state.tick
        for node in nodes:
            expansions += 1
            if expansions > max_expansions:
                return None
            for _, segs, n_bits in _candidates(node.state, p, rates, spec, poly)[:branch]:
                st = node.state
                for seg in segs:
                    st = _after(st, seg, spec)
                bits = node.bits + n_bits
                levels.setdefault(bits // group, []).append(_Node(st, node.segments + segs, bits))
    return None
