"""Plan → trajectory table: targets in counts, shift search, greedy fit, self-check, refusals.

The compiler takes a plan as a PlannedTravel (uktool.trajectory.travel): built in one pass from
the plan's chunks, it holds the per-tick travel and what refuses a plan, not the samples.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace

import numpy as np

from uktool import progress
from uktool.errors import CheckFailed, InputError
from uktool.planning.motion import Profile
from uktool.trajectory.executor import BLOCK_TICKS, stream_blocks, wheels_of
from uktool.trajectory.fit import (
    BitBound,
    FitSpec,
    OverBudget,
    beam_wheel,
    fit_wheel,
    segment_cost,
)
from uktool.trajectory.format import (
    CRC_BYTES,
    CURVE,
    MAX_SHIFT,
    PAYLOAD_RANGE,
    RADIUS_DELTA_UM,
    SLOPE,
    SLOPE_CURVE,
    Codes,
    Segment,
    Table,
    TableHeader,
    choose_codes,
    encode_table,
    header_size,
)
from uktool.trajectory.travel import PlannedTravel, planned_travel

SIDES = ("left", "right")
MAX_RATE_COUNTS_PER_TICK = 16384.0
RANGE_LIMIT_Q32 = 2**46
TRAVEL_LIMIT_COUNTS = 1.0  # the guarantee: |position - plan| <= 1 count at every segment end
FIT_POS_COUNTS = 0.5  # what the fit aims for at segment ends, leaving margin under the guarantee
FIT_WINDOW_MARGIN = 0.99  # share of the travel window the fit uses inside segments
FIT_RATE_END = 0.5  # share of the rate tolerance allowed at segment ends ...
FIT_RATE_END_COUNTS = FIT_POS_COUNTS / 32  # ... and at most this (counts/tick): no fast drift after
HINT_WINDOWS_COUNTS = (2.0, 5.0, 10.0)  # travel windows the capacity hint may suggest
HINT_TOLERANCE_FACTORS = (1.0, 2.0, 5.0)  # ... and tolerances, times the asked one
UNO_TABLE_BYTES = (
    846  # the largest table an ATmega328P stores: the default capacity compile warns at
)
HINT_BUDGET_S = 5.0  # the capacity search's time budget
BEAM_EXPANSIONS = 10_000  # the beam search's most effort per wheel (a count: compiles repeat)
BEAM_EXPANSIONS_PER_SEGMENT = 50  # its effort per greedy segment (it needs some 20 to 45)
BEAM_MAX_LOOKAHEAD = 20_000_000  # extensions x the longest greedy segment's ticks: an extension
# looks as far ahead as its segments last, and a long cruise has nothing to win from the beam
BEAM_GAIN_DIVISOR = 4  # the greedy goes on up to 1/4 past a capacity: what the beam may win back
BEAM_MIN_SEGMENTS = 2  # a wheel of one greedy segment keeps it: nothing to win
# the orders the fit's cost model counts bits with: a first guess, then REFITS times the orders
# the writer chose for the previous fit's table (the smallest table of them all is kept)
FIRST_CODES = Codes(5, 3, 3)
REFITS = 1
SHIFT_PAIRS = ((6, 14), (6, 16), (8, 14), (6, 12))  # (slope, curve) below the base; measured best
DEFAULT_TOLERANCE_MPS = 0.001
HINT_STEP = "compiling: finding a tolerance that fits"  # the progress step of the hint search
PARALLEL_WORKERS = 2  # worker processes for the fits of a long run (the machine's cores, at most)
PARALLEL_MIN_TICKS = 20_000  # a run this long (200 s at 100 Hz) fits its payload scales at once
PROBE_MIN_TICKS = 60_000  # a run this long (600 s at 100 Hz) chooses its scales on a first part
PROBE_TICKS = 12_000  # ... of this many ticks (120 s at 100 Hz)
# Channel mode (trajectory.md section 4): the streams are the mean travel M and the half-
# difference H, each wheel M ± H, so each wheel's error is at most the sum of the channels'. M
# gets this share of every tolerance (and of one count inside its segments, whatever the travel
# window), H the rest: a wheel stays within the window at every tick and within the fit's
# segment-end aim plus M's window at H's segment ends.
CHANNEL_MEAN_SHARE = 0.2
MODE_PROBE_TICKS = 3_000  # a longer run chooses wheels or channels on its first this many ticks


@dataclass(frozen=True)
class CompileOptions:
    """What to compile for: control period, surface-speed tolerance and an optional capacity."""

    period_us: int = 10_000
    tolerance_mps: float = DEFAULT_TOLERANCE_MPS
    capacity_bytes: int | None = None
    travel_window_counts: float = 1.0  # largest |position - plan| allowed inside a segment
    source: str = "profile"  # names the input in error messages
    channels: bool | None = None  # code the mean / half-difference (True), the wheels (False),
    # or whichever is smaller (None)


@dataclass(frozen=True)
class CompileResult:
    """A checked table, its bytes and the figures of its replay against the plan."""

    table: Table
    data: bytes
    max_rate_error_mmps: float
    travel_error_counts: dict[str, float]  # max |position - plan| over every tick, per wheel
    segment_end_travel_error_counts: dict[str, float]  # the same at segment ends only (<= 1)
    final_travel_error_counts: dict[str, float]  # |position - plan| after the last tick

    @property
    def size_bytes(self) -> int:
        """Size of the .ukt file."""
        return len(self.data)


@dataclass(frozen=True)
class Scale:
    """Conversion between the profile's SI units and counts/ticks for one robot and period."""

    counts_per_rev: int
    wheel_radius_m: float
    period_s: float

    @property
    def counts_per_m(self) -> float:
        """Encoder counts per metre of wheel surface travel."""
        return self.counts_per_rev / (2 * math.pi * self.wheel_radius_m)

    # A surface speed in m/s as counts per tick.
    def mps_to_counts_per_tick(self, speed_mps: float) -> float:
        return speed_mps * self.counts_per_m * self.period_s


# The control period in whole microseconds for a tick rate; refuses rates the format cannot hold.
def period_us_for(rate_hz: float, source: str) -> int:
    if not 1.0 <= rate_hz <= 10_000.0:
        raise InputError(source, "control.rate", f"must be 1..10000 Hz, got {rate_hz:g}")
    period_us = round(1e6 / rate_hz)
    if abs(period_us * rate_hz - 1e6) > 1e-6 * 1e6:
        raise InputError(
            source, "control.rate", f"{rate_hz:g} Hz is not a whole number of microseconds per tick"
        )
    return period_us


# The right wheel's radius minus the left's in whole µm, as the table header stores it (an i16).
def radius_delta_um(travel: PlannedTravel, source: str) -> int:
    delta = round(travel.wheel_radius_right_m * 1e6) - round(travel.wheel_radius_left_m * 1e6)
    low, high = RADIUS_DELTA_UM
    if not low <= delta <= high:
        raise InputError(
            source,
            "robot.wheel_radius",
            f"the right radius is {delta / 1000:g} mm from the left: the table holds "
            f"{low / 1000:g}..{high / 1000:g} mm",
        )
    return delta


# Refuse a profile the robot cannot follow or the format cannot hold, nothing written: a wheel
# over its limits or a rate the format cannot hold is bad input (InputError, exit 2); constraint
# residuals beyond the planner's limits are what `plan` calls infeasible (CheckFailed, exit 4).
def check_feasible(travel: PlannedTravel, period_s: float, source: str) -> None:
    for v in travel.violations:
        unit = "m/s" if v.quantity == "speed" else "m/s^2"
        raise InputError(
            source,
            f"{v.wheel}.{v.quantity}",
            f"infeasible profile: {v.wheel} wheel {v.quantity} {v.value:.4g} {unit} "
            f"at t = {v.t_s:.3f} s exceeds the robot's limit {v.limit:.4g} {unit}",
        )
    for quantity, value, limit in travel.residual_excess:
        raise CheckFailed(
            f"{source}: residual.{quantity}: infeasible profile: constraint {quantity} residual "
            f"{value:.3g} exceeds the planner's limit {limit:.3g}: the plan leaves its path "
            f"(tighten solver.rtol and solver.atol); no table written"
        )
    for side in SIDES:
        bad_t = travel.non_finite_t_s[side]
        if bad_t is not None:
            raise InputError(source, f"{side}.speed", f"not a number at t = {bad_t:.3f} s")
        speed, t_s = travel.fastest[side]
        scale = Scale(travel.counts_per_rev, travel.radius_m(side), period_s)
        rate = scale.mps_to_counts_per_tick(abs(speed))
        if rate > MAX_RATE_COUNTS_PER_TICK:
            raise InputError(
                source,
                f"{side}.speed",
                f"{speed:.4g} m/s at t = {t_s:.3f} s is {rate:.0f} counts "
                f"per tick, over the format's limit of 16384",
            )


# Compile a whole profile into a checked table; raises InputError on refusal.
def compile_profile(profile: Profile, options: CompileOptions) -> CompileResult:
    return compile_travel(planned_travel([profile], options.period_us * 1e-6), options)


# Compile a plan's travel (planned_travel at options.period_us) into a checked table; raises
# InputError on refusal.
def compile_travel(travel: PlannedTravel, options: CompileOptions) -> CompileResult:
    period_s = options.period_us * 1e-6
    if travel.period_s != period_s:
        raise ValueError(
            f"the travel is sampled every {travel.period_s!r} s, the options' period is "
            f"{period_s!r} s"
        )
    # the larger wheel turns a speed tolerance into the fewest counts: the tighter fit
    radius = max(travel.radius_m(side) for side in SIDES)
    scale = Scale(travel.counts_per_rev, radius, period_s)
    check_feasible(travel, period_s, options.source)
    if not options.tolerance_mps > 0:
        raise InputError(
            options.source, "tolerance", f"must be > 0 mm/s, got {options.tolerance_mps * 1000:g}"
        )
    if travel.samples < 2 or travel.duration_s < period_s:
        raise InputError(
            options.source,
            "duration",
            f"the profile lasts {travel.duration_s:g} s, less than one control tick "
            f"({options.period_us} us)",
        )
    ticks, targets = travel.ticks, travel.targets
    cap = options.capacity_bytes
    if options.channels is None:  # chosen once: the capacity search keeps the mode
        fit_rate = _fit_rate(scale, options.tolerance_mps)
        channels = fit_rate > 0 and _smaller_mode(
            travel, options, ticks, targets, fit_rate, SHIFT_PAIRS
        )
        options = replace(options, channels=channels)
    try:
        return _compile_targets(
            travel, options, scale, ticks, targets, options.tolerance_mps, cap=cap, step=True
        )
    except TooBig as big:
        assert cap is not None
        hint = _fitting_tolerance(travel, options, scale, ticks, targets, cap)
        raise InputError(
            options.source,
            "table",
            f"{big.describe(ticks, period_s)} at {options.tolerance_mps * 1000:g} mm/s is "
            f"over the capacity of {cap} bytes; {hint}",
        ) from None


class TooBig(Exception):
    """No table at one tolerance fits a capacity: its size, or a lower bound of it found when
    the fit passed the capacity `tick` ticks into the run (the fit never takes a segment back,
    so what it has emitted is part of the table)."""

    def __init__(self, size: int, tick: int | None):
        super().__init__(f"{size} bytes")
        self.size, self.tick = size, tick

    # "1234 bytes", or "over 886 bytes (passed after 12.3 s of the 3600 s run)".
    def describe(self, ticks: int, period_s: float) -> str:
        if self.tick is None:
            return f"{self.size} bytes"
        return (
            f"at least {self.size} bytes (found {self.tick * period_s:.1f} s into the "
            f"{ticks * period_s:.1f} s run, where the fit stopped)"
        )


# Fit both wheels at one tolerance, trying a few payload scales, and self-check the best table.
def _compile_targets(
    travel: PlannedTravel,
    options: CompileOptions,
    scale: Scale,
    ticks: int,
    targets: dict[str, np.ndarray],
    tolerance_mps: float,
    pairs: tuple[tuple[int, int], ...] = SHIFT_PAIRS,
    cap: int | None = None,
    step: bool = False,
    beam: bool = True,
) -> CompileResult:
    tol_rate = scale.mps_to_counts_per_tick(tolerance_mps)
    fit_rate = _fit_rate(scale, tolerance_mps)
    if fit_rate <= 0:
        raise InputError(
            options.source,
            "tolerance",
            f"{tolerance_mps * 1000:g} mm/s is below the table's rate resolution",
        )
    assert options.channels is not None  # compile_travel chose the mode
    table, data = _compile_mode(
        travel, options, ticks, targets, fit_rate, pairs, cap, step, beam, options.channels
    )
    return self_check(table, data, targets, tol_rate, scale, options)


# The rate tolerance the fit aims for, counts/tick: the asked one less a margin for the
# executor's floor to Q16 and the float arithmetic of the fit (<= 0: below the resolution).
def _fit_rate(scale: Scale, tolerance_mps: float) -> float:
    return scale.mps_to_counts_per_tick(tolerance_mps) * 0.995 - 2.0**-15


# The fit's targets for each stream: the wheels', or the mean and half-difference channels'.
def stream_targets(targets: dict[str, np.ndarray], channels: bool) -> dict[str, np.ndarray]:
    if not channels:
        return targets
    left, right = targets["left"], targets["right"]
    return {"left": (left + right) / 2, "right": (left - right) / 2}


# The spec one stream is fitted with: the table's for a wheel; for a channel, the mean's
# CHANNEL_MEAN_SHARE of every tolerance (of the window inside its segments, or of one count when
# the window is wider) or the rest.
def stream_spec(spec: FitSpec, channels: bool, stream: int) -> FitSpec:
    if not channels:
        return spec
    share = CHANNEL_MEAN_SHARE if stream == 0 else 1.0 - CHANNEL_MEAN_SHARE
    # the mean's share of the window inside segments, of one count at most
    mean_inside = CHANNEL_MEAN_SHARE * min(spec.tol_pos_mid, FIT_WINDOW_MARGIN)
    inside = mean_inside if stream == 0 else spec.tol_pos_mid - mean_inside
    return replace(
        spec,
        tol_rate=spec.tol_rate * share,
        tol_pos=spec.tol_pos * share,
        tol_pos_mid=inside,
        tol_rate_end=spec.tol_rate_end * share,
    )


# Whether channels make the smaller table: both modes' greedy fits of the run's first
# MODE_PROBE_TICKS ticks (all of a shorter run) at the first payload scales, compared by size
# (wheels on a tie: nothing to win).
def _smaller_mode(
    travel: PlannedTravel,
    options: CompileOptions,
    ticks: int,
    targets: dict[str, np.ndarray],
    fit_rate: float,
    pairs: tuple[tuple[int, int], ...],
) -> bool:
    probe = min(ticks, MODE_PROBE_TICKS)
    head = {side: targets[side][: probe + 1] for side in SIDES}
    sizes = []
    for channels in (False, True):
        try:
            _, data = _compile_mode(
                travel, options, probe, head, fit_rate, pairs[:1], None, False, False, channels
            )
        except InputError:
            return False
        sizes.append(len(data))
    return sizes[1] < sizes[0]


# Fit both streams of one mode at one tolerance, trying a few payload scales: the smallest
# table (before the self-check); TooBig when none fits `cap`.
def _compile_mode(
    travel: PlannedTravel,
    options: CompileOptions,
    ticks: int,
    wheel_targets: dict[str, np.ndarray],
    fit_rate: float,
    pairs: tuple[tuple[int, int], ...],
    cap: int | None,
    step: bool,
    beam: bool,
    channels: bool,
) -> tuple[Table, bytes]:
    targets = stream_targets(wheel_targets, channels)
    best: tuple[Table, bytes, FitSpec] | None = None  # the smallest complete greedy table
    smallest: TooBig | None = None  # the smallest of the tables that do not fit `cap`
    # the greedy may pass the capacity by what the beam can win back before it gives up
    greedy_cap = None if cap is None else cap + cap // BEAM_GAIN_DIVISOR
    shifts = _shift_candidates(min(fit_rate, FIT_POS_COUNTS / 32), pairs)
    fits = []
    for slope_shift, curve_shift in shifts:
        spec = FitSpec(
            fit_rate,
            FIT_POS_COUNTS,
            options.travel_window_counts * FIT_WINDOW_MARGIN,
            min(fit_rate * FIT_RATE_END, FIT_RATE_END_COUNTS),
            slope_shift,
            curve_shift,
        )
        header = TableHeader(
            options.period_us,
            travel.counts_per_rev,
            round(travel.wheel_radius_left_m * 1e6),
            round(travel.track_width_m * 1e6),
            ticks,
            slope_shift,
            curve_shift,
            radius_delta_um(travel, options.source),
            channels,
        )
        fits.append((header, spec))
    if cap is None and ticks >= PROBE_MIN_TICKS:
        best = _probed_fit(fits, targets, ticks, step)
    else:
        best, smallest = _fit_scales(fits, targets, ticks, greedy_cap, step, shifts)
    if best is None:
        if smallest is None:
            raise InputError(
                options.source,
                "table",
                "every payload scale tried needs a slope or curve payload outside the format's "
                "int32: loosen the tolerance",
            )
        raise smallest
    table, data, spec = best
    if beam:
        table = _beam_table(table, targets, spec)
        data = encode_table(table)
    if cap is not None and len(data) > cap:
        raise TooBig(len(data), None)
    return table, data


# Every scale's greedy fit at once (in workers for a long run); a fit whose table the writer
# codes with other orders than the fit counted is fitted once more with those (REFITS). Gives
# the smallest table that fits `cap` with its spec, and the smallest refusal.
def _fit_scales(
    fits: list[tuple[TableHeader, FitSpec]],
    targets: dict[str, np.ndarray],
    ticks: int,
    greedy_cap: int | None,
    step: bool,
    shifts: list[tuple[int, int]],
) -> tuple[tuple[Table, bytes, FitSpec] | None, TooBig | None]:
    best: tuple[Table, bytes, FitSpec] | None = None
    smallest: TooBig | None = None
    codes_of = [FIRST_CODES] * len(fits)
    pending = list(range(len(fits)))
    for fit in range(1 + REFITS):
        if not pending:
            break
        calls = [
            (fits[k][0], targets, replace(fits[k][1], codes=codes_of[k]), greedy_cap)
            for k in pending
        ]
        # progress: scale k's share, its fits one after another (monotonic across the refit)
        shown = [
            _shown(step, (k * (1 + REFITS) + fit) / (1 + REFITS), shifts, fits[k][0])
            for k in pending
        ]
        outcomes = _run_all(_fit_table, calls, ticks, shown)
        again = []
        for k, call, outcome in zip(pending, calls, outcomes, strict=True):
            spec = call[2]
            try:
                table = _result(outcome)
            except TooBig as big:
                smallest = big if smallest is None or big.size < smallest.size else smallest
                continue
            if not payloads_fit(table):  # a payload outside int32: these scales cannot hold it
                continue
            data = encode_table(table)
            if best is None or len(data) < len(best[1]):
                best = (table, data, spec)
            chosen = choose_codes(table.left + table.right)  # the orders the writer took
            if chosen != spec.codes:
                codes_of[k] = chosen
                again.append(k)
        pending = again
    return best, smallest


# A long run without a capacity: the scales and the orders are chosen on its first PROBE_TICKS
# ticks (every scale, as _fit_scales), then the whole run is fitted once with that choice, each
# wheel in its own worker. The table is at most a few percent larger than the best of every
# scale on the whole run, for a fraction of the time (bench/plan_scaling_bench.py).
def _probed_fit(
    fits: list[tuple[TableHeader, FitSpec]],
    targets: dict[str, np.ndarray],
    ticks: int,
    step: bool,
) -> tuple[Table, bytes, FitSpec] | None:
    probe = {side: targets[side][: PROBE_TICKS + 1] for side in SIDES}
    probe_fits = [(replace(h, total_ticks=PROBE_TICKS), spec) for h, spec in fits]
    found, _ = _fit_scales(probe_fits, probe, PROBE_TICKS, None, False, [])
    if found is None:
        return None
    probe_table, _, probe_spec = found
    header = replace(probe_table.header, total_ticks=ticks)
    spec = replace(probe_spec, codes=choose_codes(probe_table.left + probe_table.right))

    def shown(wheel: int, tick: int, ticks: int) -> None:  # one fit: each wheel half the way
        if step:
            progress.report("compiling", (wheel + tick / ticks) / 2, _stream_label(header, wheel))

    calls = [
        (targets[side], stream_spec(spec, header.channels, w), w) for w, side in enumerate(SIDES)
    ]
    outcomes = _run_all(_fit_one_wheel, calls, ticks, [shown, shown])
    left, right = (_result(o) for o in outcomes)
    table = Table(header, left, right)
    if not payloads_fit(table):
        return None
    return table, encode_table(table), spec


# One wheel's greedy fit without a capacity (a call of _probed_fit, maybe in a worker).
def _fit_one_wheel(target: np.ndarray, spec: FitSpec, wheel: int, on_tick) -> tuple[Segment, ...]:
    def heard(tick: int, ticks: int) -> None:
        on_tick(wheel, tick, ticks)

    return tuple(fit_wheel(target, spec, None, heard, BitBound()))


# The table with each wheel's greedy segments replaced by the beam search's where they take
# fewer bits (the greedy's bits bound the beam; its effort is BEAM_EXPANSIONS_PER_SEGMENT
# extensions per greedy segment; a wheel of fewer than BEAM_MIN_SEGMENTS greedy segments, of so
# many that the effort would pass BEAM_EXPANSIONS, or whose effort times its longest segment
# would pass BEAM_MAX_LOOKAHEAD ticks, is kept as it is).
def _beam_table(table: Table, targets: dict[str, np.ndarray], spec: FitSpec) -> Table:
    searched, calls = [], []
    for w, side in enumerate(SIDES):
        greedy = table.wheel(side)
        size = sum(segment_cost(s, spec.codes) for s in greedy)
        effort = BEAM_EXPANSIONS_PER_SEGMENT * len(greedy)
        lookahead = effort * max(s.ticks for s in greedy)
        if (
            len(greedy) >= BEAM_MIN_SEGMENTS
            and effort <= BEAM_EXPANSIONS
            and lookahead <= BEAM_MAX_LOOKAHEAD
        ):
            searched.append(side)
            calls.append(
                (targets[side], stream_spec(spec, table.header.channels, w), size - 1, effort)
            )
    outcomes = _run_all(beam_wheel, calls, table.header.total_ticks)
    found = dict(zip(searched, map(_result, outcomes), strict=True))
    streams = []
    for side in SIDES:
        segs = found.get(side)
        if segs is not None and payloads_fit(Table(table.header, tuple(segs), ())):
            streams.append(tuple(segs))
        else:
            streams.append(table.wheel(side))
    return Table(table.header, streams[0], streams[1])


# What a call gave (`_run_all`'s outcome): its value, or its TooBig or InputError raised again.
def _result(outcome: tuple):
    kind, *rest = outcome
    if kind == "toobig":
        raise TooBig(*rest)
    if kind == "input":
        raise InputError(*rest)
    return rest[0]


# `function(*args)` for each args of `calls`, as outcomes in order ("ok", value), ("toobig",
# size, tick) or ("input", source, field, problem): in PARALLEL_WORKERS forked processes for a
# run of PARALLEL_MIN_TICKS ticks or more (where a worker costs far less than it saves), else
# here. Each call is the same computation either way, so the results are identical. `shown[k]`
# is call k's progress callback, run here, or reported for the calls done in the workers. The
# workers inherit the calls when they are forked (at the first submit: _FORKED_CALLS), so their
# arguments (a stream's targets, 8 bytes a tick each) are not pickled; only the outcomes are.
def _run_all(function, calls: list[tuple], ticks: int, shown: list | None = None) -> list[tuple]:
    workers = min(len(calls), _parallel_workers())
    if ticks < PARALLEL_MIN_TICKS or workers < 2:
        out = []
        for k, args in enumerate(calls):
            extra = () if shown is None else (shown[k],)
            out.append(_outcome(function, *args, *extra))
        return out
    context = multiprocessing.get_context("fork")
    outer = _FORKED_CALLS[:]  # a _run_all run here by a call of this one's (no workers)
    _FORKED_CALLS[:] = calls
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context)
    try:
        futures = [
            pool.submit(_in_worker, function, k, shown is not None) for k in range(len(calls))
        ]
        out = []
        for k, future in enumerate(futures):
            out.append(future.result())
            if shown is not None:
                shown[k](1, ticks, ticks)  # call k is done (both wheels, for a fit)
        return out
    except BaseException:  # Ctrl-C or a failure: the workers' remaining fits are not wanted
        for worker in list((getattr(pool, "_processes", None) or {}).values()):
            worker.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        _FORKED_CALLS[:] = outer


_FORKED_CALLS: list[tuple] = []  # the arguments of the calls _run_all's workers run


# How many worker processes may run fits: the usable cores, at most PARALLEL_WORKERS; 1 where
# forking is unsafe or unavailable (another thread running, no fork on the platform).
def _parallel_workers() -> int:
    if "fork" not in multiprocessing.get_all_start_methods() or threading.active_count() > 1:
        return 1
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, min(PARALLEL_WORKERS, cores or 1))


# One call as an outcome (see _run_all).
def _outcome(function, *args) -> tuple:
    try:
        return ("ok", function(*args))
    except TooBig as big:
        return ("toobig", big.size, big.tick)
    except InputError as bad:
        return ("input", bad.source, bad.field, bad.problem)


# Call k of _FORKED_CALLS in a worker process (forked with it), as an outcome: silent, with a
# progress callback that says nothing when `heard` (the parent reports progress).
def _in_worker(function, k: int, heard: bool) -> tuple:
    progress.install(None)
    return _outcome(function, *_FORKED_CALLS[k], *((_silent,) if heard else ()))


# A progress callback that says nothing (a fit in a worker).
def _silent(*_args) -> None:
    return None


# Whether every slope and curve payload of a table fits the format's int32.
def payloads_fit(table: Table) -> bool:
    lo, hi = PAYLOAD_RANGE
    for seg in table.left + table.right:
        if seg.kind in (SLOPE, SLOPE_CURVE) and not lo <= seg.slope <= hi:
            return False
        if seg.kind in (CURVE, SLOPE_CURVE) and not lo <= seg.curve <= hi:
            return False
    return True


# Fit both wheels into a table; with a capacity `cap` (the greedy's, which leaves room for what
# the beam search wins back), stop (TooBig) as soon as the segments fitted so far certainly need
# more bits than the stream it leaves after the header and the CRC; TooBig then names a lower
# bound of the table's size as the beam may shrink it (by at most 1/(BEAM_GAIN_DIVISOR + 1)).
def _fit_table(
    header: TableHeader,
    targets: dict[str, np.ndarray],
    spec: FitSpec,
    cap: int | None,
    on_tick,
) -> Table:
    overhead = header_size(header) + CRC_BYTES
    budget = None if cap is None else 8 * (cap - overhead)
    bound = BitBound()
    streams: list[tuple[Segment, ...]] = []
    for w, side in enumerate(SIDES):

        def heard(tick: int, ticks: int, wheel: int = w) -> None:
            on_tick(wheel, tick, ticks)

        try:
            wheel_spec = stream_spec(spec, header.channels, w)
            segs = tuple(fit_wheel(targets[side], wheel_spec, budget, heard, bound))
        except OverBudget as over:
            # the greedy's bytes so far, less what the beam search may win back of them
            greedy = overhead + (over.size + 7) // 8
            least = -(-greedy * BEAM_GAIN_DIVISOR // (BEAM_GAIN_DIVISOR + 1))
            raise TooBig(least, over.tick) from None
        streams.append(segs)
    return Table(header, streams[0], streams[1])


# The fit's progress callback for shift pair k of `shifts` (k + the share of its fits done before
# this one; silent unless `step`).
def _shown(step: bool, k: float, shifts: list[tuple[int, int]], header: TableHeader):
    share = 1 / (1 + REFITS)  # of a pair of scales, one fit's

    def on_tick(wheel: int, tick: int, ticks: int) -> None:
        if step:
            done = (k + share * (wheel + tick / ticks) / 2) / len(shifts)
            progress.report(
                "compiling",
                done,
                f"{_stream_label(header, wheel)}, payload scale {int(k) + 1} of {len(shifts)}",
            )

    return on_tick


# What a progress line calls stream w: "left wheel", or "mean channel".
def _stream_label(header: TableHeader, w: int) -> str:
    return f"{header.stream_names[w]} {'channel' if header.channels else 'wheel'}"


# Payload scales to try: the slope quantum a little under the rate tolerance, the curve finer.
def _shift_candidates(tol_rate: float, pairs: tuple[tuple[int, int], ...]) -> list[tuple[int, int]]:
    base = math.floor(math.log2(tol_rate * 2**32))
    return sorted({(_clamp_shift(base - ds), _clamp_shift(base - dc)) for ds, dc in pairs})


# A shift within the header's range.
def _clamp_shift(shift: int) -> int:
    return min(max(shift, 0), MAX_SHIFT)


# Replay with the reference executor and measure against the plan; refuse a table that fails.
# The replay runs `block` ticks at a time (stream_blocks: the executor's state carried from one
# block to the next), so it holds a block's arrays whatever the run's length; every figure is a
# maximum, the same over the blocks as over the whole run.
def self_check(
    table: Table,
    data: bytes,
    targets: dict[str, np.ndarray],
    tol_rate: float,
    scale: Scale,
    options: CompileOptions,
    block: int = BLOCK_TICKS,
) -> CompileResult:
    h = table.header
    # the segment ends the guarantee holds at: each wheel's own, or the half-difference's
    ended_by = ("right", "right") if h.channels else SIDES
    last_ticks = {
        side: _end_ticks(table.wheel(by), h.total_ticks)
        for side, by in zip(SIDES, ended_by, strict=True)
    }
    rates: dict[str, list] = {side: [] for side in SIDES}  # each block's largest, per wheel
    errors: dict[str, list] = {side: [] for side in SIDES}
    at_ends: dict[str, list] = {side: [] for side in SIDES}
    final: dict[str, float] = {}
    out_of_range = dict.fromkeys(SIDES, False)
    for start, *streams in stream_blocks(table, block):
        if h.channels and any(_out_of_range(rdj) for _, *rdj in streams):  # each channel's own
            raise InputError(options.source, "table", "compiled table leaves the executor's range")
        wheels = wheels_of(h.channels, *streams)
        for side, (pos_q32, *rdj) in zip(SIDES, wheels, strict=True):
            stop = start + len(pos_q32)
            p = targets[side]
            # the executor's outputs (replay_arrays): (int32) R >> 16 and P >> 16
            rate = (rdj[0] >> 16).astype(np.int32).astype(np.float64) / 65536
            pos = (pos_q32 >> 16).astype(np.float64) / 65536
            rates[side].append(np.max(np.abs(rate - (p[start + 1 : stop + 1] - p[start:stop]))))
            err = np.abs(pos - p[start + 1 : stop + 1])
            errors[side].append(np.max(err))
            ends = last_ticks[side]
            lo, hi = np.searchsorted(ends, (start, stop))
            if hi > lo:
                at_ends[side].append(np.max(err[ends[lo:hi] - start]))
            final[side] = float(err[-1])
            out_of_range[side] = out_of_range[side] or _out_of_range(rdj)
    worst_rate = 0.0
    every, ends_max = {}, {}
    for side in SIDES:
        worst_rate = max(worst_rate, float(np.max(rates[side])))
        every[side], ends_max[side] = float(np.max(errors[side])), float(np.max(at_ends[side]))
        if out_of_range[side]:
            raise InputError(options.source, side, "compiled table leaves the executor's range")
    mmps = worst_rate / scale.mps_to_counts_per_tick(1.0) * 1000
    window = max(options.travel_window_counts, TRAVEL_LIMIT_COUNTS)
    if (
        worst_rate > tol_rate
        or max(ends_max.values()) > TRAVEL_LIMIT_COUNTS
        or max(every.values()) > window
    ):
        raise InputError(
            options.source,
            "table",
            f"self-check failed: rate error {mmps:.4f} mm/s, travel error "
            f"{max(every.values()):.3f} counts ({max(ends_max.values()):.3f} at "
            f"segment ends)",
        )
    return CompileResult(table, data, mmps, every, ends_max, final)


# The ticks (0-based) a stream's segments end on, sorted, a negative index taken from the end of
# the run's `ticks` as numpy indexing takes it.
def _end_ticks(segments: tuple[Segment, ...], ticks: int) -> np.ndarray:
    ends = np.cumsum([seg.ticks for seg in segments], dtype=np.int64) - 1
    return np.sort(np.where(ends < 0, ends + ticks, ends))


# True if |R|, |D| or |J| reaches RANGE_LIMIT_Q32 anywhere (compared both ways: -2^63 has no |x|).
def _out_of_range(rdj: list[np.ndarray]) -> bool:
    return any(bool(((v >= RANGE_LIMIT_Q32) | (v <= -RANGE_LIMIT_Q32)).any()) for v in rdj)


# The size of the table at these settings, or None when it cannot fit `cap` (the fit stops as
# soon as that is certain); `step` (try, tries) places the call in the search for progress.
def _size_within(
    travel: PlannedTravel,
    scale: Scale,
    ticks: int,
    targets: dict[str, np.ndarray],
    cap: int,
    options: CompileOptions,
    tolerance_mps: float,
    step: tuple[int, int],
    pairs: tuple[tuple[int, int], ...] = SHIFT_PAIRS,
    beam: bool = True,
) -> int | None:
    progress.report(HINT_STEP, step[0] / step[1], f"try {step[0] + 1} of at most {step[1]}")
    try:
        return _compile_targets(
            travel, options, scale, ticks, targets, tolerance_mps, pairs, cap, beam=beam
        ).size_bytes
    except TooBig:
        return None


# The settings the capacity search tries (each first with one pair of payload scales, the fast
# screen, then with all of them), least loosening first: every pair of a tolerance
# (times the asked one) and a travel window (counts, at least the asked one), ordered by how many
# grid steps they loosen, tolerance steps before window steps. Nothing is skipped on the
# assumption that a looser setting gives a smaller table (it need not).
def _hint_grid(options: CompileOptions) -> list[tuple[float, float]]:
    windows = [options.travel_window_counts] + [
        w for w in HINT_WINDOWS_COUNTS if w > options.travel_window_counts
    ]
    grid = [
        (i + j, j, options.tolerance_mps * f, w)
        for i, f in enumerate(HINT_TOLERANCE_FACTORS)
        for j, w in enumerate(windows)
    ]
    return [(tol, w) for _, _, tol, w in sorted(grid)[1:]]


# The settings named in a hint: only those that differ from what was asked.
def _hint_flags(options: CompileOptions, tolerance_mps: float, window: float) -> str:
    flags = []
    if tolerance_mps != options.tolerance_mps:
        flags.append(f"--tolerance-mm-s {tolerance_mps * 1000:g}")
    if window != options.travel_window_counts:
        flags.append(f"--travel-window {window:g}")
    return " ".join(flags)


# Hint for an over-capacity table: the least loosening of tolerance and travel window together
# that fits (tried in _hint_grid's order within HINT_BUDGET_S, a long run's screens two at a
# time in workers; every try stops as soon as its table is certain not to fit), or what else
# shrinks a table when none does.
def _fitting_tolerance(
    travel: PlannedTravel,
    options: CompileOptions,
    scale: Scale,
    ticks: int,
    targets: dict[str, np.ndarray],
    cap: int,
) -> str:
    grid = _hint_grid(options)
    common = (travel, scale, ticks, targets, cap)
    deadline = time.monotonic() + HINT_BUDGET_S
    batch = _parallel_workers() if ticks >= PARALLEL_MIN_TICKS else 1
    tried = 0
    while tried < len(grid) and time.monotonic() <= deadline:
        # the fast screens of the next settings at once (one per worker), then in grid order
        # the full compile of each that passed, until one fits
        settings = list(enumerate(grid))[tried : tried + batch]
        calls = [
            (
                *common,
                replace(options, travel_window_counts=w),
                tol,
                (n, len(grid)),
                SHIFT_PAIRS[:1],
                False,
            )
            for n, (tol, w) in settings
        ]
        screens = _run_all(_size_within, calls, ticks)
        tried += len(settings)
        for (n, (tolerance_mps, window)), screen in zip(settings, screens, strict=True):
            if _result(screen) is None:
                continue
            wider = replace(options, travel_window_counts=window)
            size = _size_within(*common, wider, tolerance_mps, (n, len(grid)))  # all the scales
            if size is not None:
                return f"{_hint_flags(options, tolerance_mps, window)} would fit ({size} bytes)"
    widest = max(w for _, w in grid)
    loosest = max(t for t, _ in grid) * 1000
    searched = (
        f"no tolerance up to {loosest:g} mm/s with a travel window up to {widest:g} counts fits"
        if tried == len(grid)
        else f"none of the {tried} looser settings tried in {HINT_BUDGET_S:g} s fits"
    )
    return f"{searched}: {shrink_advice(travel, options.period_us)}"


# What shrinks a table when tolerance and travel window do not: a shorter mission, and for a
# control rate above the profile's sampling rate, sampling at the control rate (the rate target
# is otherwise a staircase, each step a segment).
def shrink_advice(travel: PlannedTravel, period_us: int) -> str:
    advice = "shorten the mission or split it"
    sample_s = travel.sample_interval_s
    if sample_s > period_us * 1e-6 * 1.5:
        advice += (
            f"; the profile is sampled at {1 / sample_s:g} Hz, below the {1e6 / period_us:g} Hz "
            f"control rate: set the mission's sample_rate to {1e6 / period_us:g}"
        )
    return advice


# The warning for a table compiled without a capacity that an Uno cannot hold (None if it can).
def over_uno_warning(result: CompileResult, travel: PlannedTravel, period_us: int) -> str | None:
    if result.size_bytes <= UNO_TABLE_BYTES:
        return None
    return (
        f"the table is {result.size_bytes} bytes, over an Uno's {UNO_TABLE_BYTES} (an ATmega2560 "
        f"holds more): --capacity {UNO_TABLE_BYTES} searches tolerance and travel window for "
        f"settings that fit; otherwise {shrink_advice(travel, period_us)}"
    )
