"""Plan a mission: integrate the Udwadia–Kalaba equations of motion and sample a `Profile`."""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from uktool import progress
from uktool.errors import InputError
from uktool.mission.load import check_run_length
from uktool.mission.model import Mission, PathSpec, Robot
from uktool.planning import split
from uktool.planning.dynamics import cases, paths, speed
from uktool.planning.dynamics.integrate import (  # noqa: F401 (dop853: the planner's method)
    CHUNK_SPAN_S,
    ScipySolution,
    Solution,
    dop853,
    dop853_chunks,
    scipy_solve,
)
from uktool.planning.motion import (  # noqa: F401 (RESIDUAL_LIMIT_*: the planner's limits)
    RESIDUAL_LIMIT_POSITION,
    RESIDUAL_LIMIT_VELOCITY,
    Profile,
    ResidualWatch,
    Violation,
    ViolationWatch,
    WheelProfile,
    residual_excess,
)

PathCurve = paths.Conic | paths.Gerono | paths.Line | paths.Spline
Piece = Solution | ScipySolution  # one integration between two breakpoints (or spline knots)
S_INDEX = 5  # the diff_drive model's path parameter s in y
# Samples evaluated, post-processed (accelerations, residuals, wheels) and written to the CSV at
# once: the batched temporaries stay a few MB whatever the mission's length.
CHUNK_SAMPLES = 5_000


# The path object for a mission's path section.
def build_path(spec: PathSpec) -> PathCurve:
    sigma = 1.0 if spec.direction == "ccw" else -1.0
    cx, cy = spec.centre_m
    if spec.kind == "circle":
        return paths.Conic(spec.radius_m, spec.radius_m, cx, cy, 0.0, spec.start_angle_rad, sigma)
    if spec.kind == "ellipse":
        a, b = spec.semi_axes_m
        return paths.Conic(a, b, cx, cy, spec.rotation_rad, spec.start_angle_rad, sigma)
    if spec.kind == "figure_eight":
        return paths.Gerono(
            spec.half_width_m, spec.half_height_m, cx, cy, spec.rotation_rad, 0.0, sigma
        )
    if spec.kind == "line":
        return paths.Line(*spec.start_m, spec.heading_rad, spec.length_m)
    return paths.Spline.through(list(spec.points_m), spec.closed)


# The speed law of a diff_drive mission (duration, laps and speed resolved against each other).
def build_speed_law(mission: Mission, path: PathCurve) -> speed.SpeedLaw:
    sp, src = mission.speed, mission.source
    assert sp is not None  # mission.load: a diff_drive mission always has its speed section
    if mission.duration_s is not None:  # before any arithmetic on it (1e308 s overflows)
        check_duration(mission, mission.duration_s)
    accel = sp.accel_mps2 if sp.law == "trapezoid" else None
    length = paths.path_length(path)
    duration, cruise = mission.duration_s, sp.speed_mps
    if mission.laps is not None and duration is not None:
        cruise = speed.speed_for(mission.laps * length, duration, accel, sp.stop_at_end)
        if cruise is None:
            raise InputError(
                src,
                "duration",
                f"too short to cover {mission.laps:g} laps of "
                f"{length:.4g} m at speed.accel {accel:g} m/s^2, got {duration:g}",
            )
    elif duration is None:
        # mission.load: without a duration the laps are given, and then so is the speed
        assert mission.laps is not None and cruise is not None
        duration = speed.duration_for(mission.laps * length, cruise, accel, sp.stop_at_end)
    assert cruise is not None  # mission.load: the speed is given unless duration and laps solve it
    law = (
        speed.constant(cruise, duration)
        if accel is None
        else speed.trapezoid(cruise, accel, duration, sp.stop_at_end)
    )
    if not path.closed and law.distance(duration) > length * (1 + 1e-9):
        raise InputError(
            src,
            "duration",
            f"runs {law.distance(duration):.4g} m, past the end "
            f"of the {length:.4g} m path, got {duration:g}",
        )
    return law


# Refuse a run the mission limits do not allow (an hour, and the samples and ticks it holds:
# docs/mission-format.md "Limits"), before anything is integrated.
def check_duration(mission: Mission, duration: float) -> None:
    check_run_length(mission, duration)


# Set up the model instance for a mission.
def build_case(mission: Mission) -> tuple[cases.Case, float]:
    if mission.robot.model == "paper":
        from uktool.planning.dynamics.generated import paper

        st = mission.initial_state
        assert st is not None  # mission.load: a paper mission always has its initial_state
        duration = mission.duration_s
        if not duration:
            assert mission.laps is not None  # mission.load: duration or laps is given
            duration = mission.laps * 2 * math.pi / abs(st.qd[1])
        check_duration(mission, duration)
        return cases.paper_case(paper, mission), duration
    from uktool.planning.dynamics.generated import diff_drive

    path = build_path(mission.path)
    if paths.min_param_speed(path) < 1e-9:
        raise InputError(
            mission.source, "path", "has a cusp (zero tangent), the robot cannot follow it"
        )
    law = build_speed_law(mission, path)
    check_duration(mission, law.duration_s)
    return cases.diff_drive_case(diff_drive, mission, path, law), law.duration_s


# Integrate a case from 0 to `duration`, restarting at the speed law's breakpoints and, on a
# spline, at every knot (each piece integrates one cubic, extended past its knots): the pieces
# whole (integration_chunks without pauses).
def integrate_case(
    case: cases.Case,
    duration: float,
    rtol: float,
    atol: float,
    max_step: float,
    method: str = "dop853",
) -> list[Piece]:
    return list(integration_chunks(case, duration, rtol, atol, max_step, method, math.inf))


# integrate_case's pieces in consecutive chunks of at most about `span` seconds each
# (dop853_chunks: the same steps), produced as they are integrated: memory for one chunk's dense
# output at a time (a scipy-<NAME> method's piece is whole).
def integration_chunks(
    case: cases.Case,
    duration: float,
    rtol: float,
    atol: float,
    max_step: float,
    method: str = "dop853",
    span: float = CHUNK_SPAN_S,
) -> Iterator[Piece]:
    cuts = case.law.breakpoints() if case.law is not None else [0.0, duration]
    cuts = [c for c in cuts if c < duration] + [duration]
    y = case.y0
    tols = (rtol, atol, max_step)
    for t0, t1 in itertools.pairwise(cuts):
        if t1 - t0 <= 0:
            continue
        chunks: Iterable[Piece]
        if method != "dop853":
            rhs = _reporting(case.fast_rhs(), duration)
            chunks = [scipy_solve(rhs, t0, y, t1, rtol, atol, method.split("-", 1)[1], max_step)]
        elif isinstance(case.path, paths.Spline):
            chunks = _knot_chunks(case, case.path, (t0, t1, duration), y, (*tols, span))
        elif (cut := split.split_time(case, t0, t1, y)) is not None:
            rhs = _reporting(case.fast_rhs(), duration, (t0, (t1 - t0) / (cut - t0)))
            chunks = split.halves_chunks(rhs, case, (t0, cut, t1), y, tols, span)
        else:
            rhs = _reporting(case.fast_rhs(), duration)
            chunks = dop853_chunks(rhs, t0, y, t1, *tols, span=span)
        for piece in chunks:
            y = piece.y_end
            yield piece


# DOP853 over (t0, t1, duration) on a spline path, one piece per cubic (in chunks of `span` s):
# each ends where s reaches the next knot, and the next starts there on the next cubic with the
# step size reached.
def _knot_chunks(
    case: cases.Case,
    spline: paths.Spline,
    times: tuple[float, float, float],
    y: np.ndarray,
    tols: tuple[float, float, float, float],
) -> Iterator[Solution]:
    t, t1, duration = times
    rtol, atol, max_step, span = tols
    index = spline.segment_index(float(y[S_INDEX]))
    step: float | None = None
    while t < t1:
        segment = spline.segment(index)
        rhs = _reporting(dataclasses.replace(case, path=segment).fast_rhs(), duration)
        stop = None if math.isinf(segment.end) else (S_INDEX, segment.end)
        for sol in dop853_chunks(rhs, t, y, t1, rtol, atol, max_step, stop, step, span):
            yield sol
        t, y, step, index = sol.t_end, sol.y_end, sol.next_step, index + 1
        step = None if math.isinf(step) else step


# The right-hand side f(t, y), reporting how far the integration has come (uktool.progress)
# every 256 evaluations: t / duration is the share of the planning done. With `pace` = (t0, k)
# the plan advances k times as fast as this integration from t0 on (a cut cruise: the other
# half runs at the same time), so t0 + k (t - t0) is reported.
def _reporting(rhs, duration: float, pace: tuple[float, float] = (0.0, 1.0)):
    calls = 0
    origin, factor = pace

    def watched(t, y):
        nonlocal calls
        calls += 1
        if not calls % 256:
            done = min(origin + factor * (t - origin), duration)
            progress.report("planning", done / duration, f"t = {done:.0f} of {duration:.0f} s")
        return rhs(t, y)

    return watched


# States at the sample times (sorted) from the piecewise solutions: each piece gives the times
# from its start to the next piece's start, the last one up to its end.
def sample(pieces: list[Piece], times: np.ndarray) -> np.ndarray:
    out = np.empty((len(times), len(pieces[0].y_end)))
    starts = np.array([sol.t_start[0] for sol in pieces[1:]])
    bounds = [0, *np.searchsorted(times, starts, side="left").tolist(), len(times)]
    for sol, lo, hi in zip(pieces, bounds[:-1], bounds[1:], strict=True):
        for start in range(lo, hi, CHUNK_SAMPLES):  # the dense output gathers 7 rows a sample
            end = min(start + CHUNK_SAMPLES, hi)
            out[start:end] = sol(times[start:end])
    return out


# Relative margin under which a wheel at its limit counts as at it, not over it: the planner's
# round-off (a speed law that reaches the limit exactly can land 1 ulp above it).
LIMIT_ROUND_OFF = 1e-9


# Limits each wheel breaks, one Violation per wheel and quantity.
def find_violations(
    t: np.ndarray, wheels: dict[str, WheelProfile], robot: Robot
) -> tuple[Violation, ...]:
    found = []
    for side in ("left", "right"):
        for qty, values, limit in (
            ("speed", wheels[side].speed_mps, robot.max_wheel_speed_mps),
            ("accel", wheels[side].accel_mps2, robot.max_wheel_accel_mps2),
        ):
            over = np.abs(values) > limit * (1.0 + LIMIT_ROUND_OFF)
            if over.any():
                worst = int(np.argmax(np.abs(values)))
                found.append(
                    Violation(side, qty, float(t[np.argmax(over)]), float(values[worst]), limit)
                )
    return tuple(found)


class PlanStream:
    """A mission's plan as it is computed: iterating it (once) gives the sampled Profile as
    consecutive chunks of at most CHUNK_SAMPLES samples (the first chunk's t[0] is 0, each next
    one starts at the sample after the last), each with the violations of its own samples and no
    lap time; `lap_time_s` holds the first lap's time once every chunk has been read. Memory: one
    chunk and one piece of integration at a time, whatever the mission's length."""

    def __init__(self, mission: Mission) -> None:
        self.mission = mission
        self.case, self.duration_s = build_case(mission)
        self.samples = math.floor(self.duration_s * mission.sample_rate_hz + 1e-9) + 1
        self.lap_time_s: float | None = None
        self._held: list[tuple[np.ndarray, np.ndarray]] = []  # samples not in a chunk yet (t, y)
        self._held_count = 0

    def __iter__(self) -> Iterator[Profile]:
        sv, rate = self.mission.solver, self.mission.sample_rate_hz
        pieces = integration_chunks(
            self.case, self.duration_s, sv.rtol, sv.atol, sv.max_step_s, sv.method
        )
        done, last = 0, None
        while True:
            try:
                piece = next(pieces, None)
            except FloatingPointError as exc:
                raise InputError(
                    self.mission.source, "solver", f"integration failed: {exc}"
                ) from None
            if piece is None:
                break
            self._look_for_lap(piece)
            # its samples: up to the next piece's start (the last piece: up to its end)
            end = min(self.samples, math.ceil(piece.t_end * rate))
            while end > done and (end - 1) / rate >= piece.t_end:
                end -= 1
            while end < self.samples and end / rate < piece.t_end:
                end += 1
            yield from self._chunks(piece, done, end)
            done, last = end, piece
        if last is not None and done < self.samples:
            yield from self._chunks(last, done, self.samples)
        if self._held:  # the last samples, fewer than CHUNK_SAMPLES
            yield self._flush()

    # Note the first lap's time if this piece completes it.
    def _look_for_lap(self, piece: Piece) -> None:
        case = self.case
        if case.lap_index is None or self.lap_time_s is not None:
            return
        hit = piece.first_crossing(case.lap_index, case.y0[case.lap_index] + case.lap_span)
        if hit is not None:
            self.lap_time_s = float(hit)

    # Samples first..end - 1 from one piece, held until CHUNK_SAMPLES of them (from this piece
    # and the ones before: a spline's pieces hold a few samples each) make a Profile chunk.
    def _chunks(self, piece: Piece, first: int, end: int) -> Iterator[Profile]:
        rate = self.mission.sample_rate_hz
        start = first
        while start < end:
            take = min(CHUNK_SAMPLES - self._held_count, end - start)
            t = np.arange(start, start + take) / rate
            start += take
            self._held.append((t, piece(t)))
            self._held_count += take
            if self._held_count == CHUNK_SAMPLES:
                yield self._flush()

    # The held samples as one Profile chunk (none held afterwards).
    def _flush(self) -> Profile:
        t, y = (np.concatenate(parts) for parts in zip(*self._held, strict=True))
        self._held, self._held_count = [], 0
        return self._profile(t, y)

    # Every chunk joined into one Profile: each array allocated once from the first chunk's
    # shapes and filled in place, the violations found on the whole, the lap time found.
    def whole(self) -> Profile:
        arrays: dict[str, np.ndarray] = {}
        first: Profile | None = None
        at = 0
        for chunk in self:
            parts = sample_arrays(chunk)
            if first is None:
                first = chunk
                arrays = {
                    k: np.empty((self.samples, *v.shape[1:]), dtype=v.dtype)
                    for k, v in parts.items()
                }
            for key, values in parts.items():
                arrays[key][at : at + len(values)] = values
            at += len(chunk.t)
        assert first is not None and at == self.samples, (at, self.samples)
        return with_sample_arrays(first, arrays, self.lap_time_s, self.mission.robot)

    # The Profile of samples at times t with states y.
    def _profile(self, t: np.ndarray, y: np.ndarray) -> Profile:
        case, mission = self.case, self.mission
        n = case.n
        res, energy, kin = _derived(case, mission, t, y)
        rb, mod = mission.robot, case.module
        wheels = {
            side: WheelProfile(
                kin.speed[side],
                kin.speed[side] / rb.radius_m(side),
                kin.accel[side],
                kin.torque[side],
            )
            for side in ("left", "right")
        }
        p = mod.P
        return Profile(
            model=case.model,
            t=t,
            coords=tuple(mod.COORDS),
            q=y[:, :n],
            qd=y[:, n:],
            left=wheels["left"],
            right=wheels["right"],
            residual_names=tuple(mod.CONSTRAINTS),
            residual_pos=res[:, :p],
            residual_vel=res[:, p:],
            kinetic_energy_j=energy,
            wheel_radius_m=rb.wheel_radius_m,
            track_width_m=rb.track_width_m,
            counts_per_rev=rb.counts_per_rev,
            lap_time_s=None,
            wheel_paths_m=kin.paths,
            violations=find_violations(t, wheels, rb),
            wheel_radius_left_m=rb.wheel_radius_left_m,
            wheel_radius_right_m=rb.wheel_radius_right_m,
        )


# Plan a mission: the sampled UK solution as a Profile (PlanStream's chunks joined).
def plan(mission: Mission) -> Profile:
    return PlanStream(mission).whole()


# Every per-sample array of a profile by name (None torques left out).
def sample_arrays(profile: Profile) -> dict[str, np.ndarray]:
    arrays = {
        "t": profile.t,
        "q": profile.q,
        "qd": profile.qd,
        "residual_pos": profile.residual_pos,
        "residual_vel": profile.residual_vel,
        "kinetic_energy_j": profile.kinetic_energy_j,
    }
    for side in ("left", "right"):
        w = profile.wheel(side)
        arrays |= {f"{side}.speed": w.speed_mps, f"{side}.rate": w.rate_radps}
        arrays[f"{side}.accel"] = w.accel_mps2
        if w.torque_nm is not None:
            arrays[f"{side}.torque"] = w.torque_nm
        arrays[f"{side}.path"] = profile.wheel_paths_m[side]
    return arrays


# `template` with its per-sample arrays replaced (sample_arrays' names), its violations found
# again on them and lap time `lap`.
def with_sample_arrays(
    template: Profile, arrays: dict[str, np.ndarray], lap: float | None, robot: Robot
) -> Profile:
    wheels = {
        side: WheelProfile(
            arrays[f"{side}.speed"],
            arrays[f"{side}.rate"],
            arrays[f"{side}.accel"],
            arrays.get(f"{side}.torque"),
        )
        for side in ("left", "right")
    }
    return dataclasses.replace(
        template,
        t=arrays["t"],
        q=arrays["q"],
        qd=arrays["qd"],
        left=wheels["left"],
        right=wheels["right"],
        residual_pos=arrays["residual_pos"],
        residual_vel=arrays["residual_vel"],
        kinetic_energy_j=arrays["kinetic_energy_j"],
        wheel_paths_m={side: arrays[f"{side}.path"] for side in ("left", "right")},
        lap_time_s=lap,
        violations=find_violations(arrays["t"], wheels, robot),
    )


# Residuals, kinetic energy and wheel motion of one run of samples (y = [q, q'] per row).
def _derived(
    case: cases.Case, mission: Mission, t: np.ndarray, y: np.ndarray
) -> tuple[np.ndarray, np.ndarray, cases.WheelKinematics]:
    n, mod = case.n, case.module
    q, qd = y[:, :n], y[:, n:]
    terms = case.terms_v(t, q, qd)  # M, Q, A, b and the inputs u, shared below
    qdd = cases.accelerations(case, t, q, qd, terms)
    u = terms[4]
    res = np.stack(mod.residuals_v(q, qd, u, case.params), axis=-1)
    energy = np.asarray(mod.kinetic_energy_v(q, qd, u, case.params)[0], dtype=float)
    energy = np.broadcast_to(energy, t.shape)
    if case.model == "paper":
        kin = cases.paper_wheels(q, qd, qdd, mission.path.centre_m, mission.robot.wheel1)
    else:
        kin = cases.diff_drive_wheels(case, t, q, qd, qdd, terms)
    return res, energy, kin


# Plan a mission as it is computed, without holding its samples: the summary (`summarize`'s)
# and, with `csv_path`, the profile CSV (`write_csv`'s bytes).
def plan_summary(mission: Mission, csv_path: str | Path | None = None) -> dict:
    stream = PlanStream(mission)
    summary = PlanSummary()
    writer = CsvWriter(csv_path) if csv_path is not None else None
    try:
        for chunk in stream:
            summary.add(chunk)
            if writer is not None:
                writer.add(chunk)
        result = summary.result(stream.lap_time_s)
        if writer is not None:
            writer.close(stream.lap_time_s, result["feasible"])
        return result
    finally:
        if writer is not None:
            writer.discard()


# The numbers `uktool plan` reports (also its --json object).
def summarize(profile: Profile) -> dict:
    summary = PlanSummary()
    summary.add(profile)
    return summary.result(profile.lap_time_s)


class PlanSummary:
    """`summarize`'s numbers gathered from a profile's consecutive chunks (PlanStream's)."""

    def __init__(self) -> None:
        self.first: Profile | None = None
        self.samples = 0
        self.t_end = 0.0
        self.wheels: dict[str, dict[str, float]] = {}
        self.residuals = ResidualWatch()
        self.violations = ViolationWatch()

    # Take the next chunk.
    def add(self, chunk: Profile) -> None:
        if not len(chunk.t):
            return
        self.first = self.first or chunk
        self.samples += len(chunk.t)
        self.t_end = float(chunk.t[-1])
        for side in ("left", "right"):
            w = chunk.wheel(side)
            figures = {
                "speed_min_mps": float(w.speed_mps.min()),
                "speed_max_mps": float(w.speed_mps.max()),
                "rate_max_radps": float(np.abs(w.rate_radps).max()),
                "accel_max_mps2": float(np.abs(w.accel_mps2).max()),
            }
            if w.torque_nm is not None:
                figures["torque_max_nm"] = float(np.abs(w.torque_nm).max())
            seen = self.wheels.setdefault(side, figures)
            for name, value in figures.items():  # NaN stays NaN, as max() of the whole gives
                pick = min if name == "speed_min_mps" else max
                old = seen[name]
                seen[name] = (
                    old if math.isnan(old) else value if math.isnan(value) else pick(old, value)
                )
        self.residuals.add(chunk.residual_pos, chunk.residual_vel)
        self.violations.add(chunk)

    # The summary of every chunk taken, with the lap time the plan found.
    def result(self, lap_time_s: float | None) -> dict:
        assert self.first is not None, "no samples"
        first = self.first
        duration = self.t_end - float(first.t[0])
        pos, vel, _ = self.residuals.largest()
        violations = self.violations.violations()
        excess = self.residuals.excess()
        summary = {
            "model": first.model,
            "duration_s": duration,
            "lap_time_s": lap_time_s,
            "samples": self.samples,
            "sample_rate_hz": float((self.samples - 1) / duration) if self.samples > 1 else 0.0,
            "wheels": self.wheels,
            "residual_max": {"position": pos, "velocity": vel},
            "residual_excess": [{"quantity": q, "value": v, "limit": lim} for q, v, lim in excess],
            "violations": [
                {
                    "wheel": v.wheel,
                    "quantity": v.quantity,
                    "t_s": v.t_s,
                    "value": v.value,
                    "limit": v.limit,
                }
                for v in violations
            ],
        }
        summary["feasible"] = not summary["violations"] and not summary["residual_excess"]
        return summary


# Column names of the profile CSV, in order.
def csv_columns(profile: Profile) -> list[str]:
    cols = ["t_s", *profile.coords, *(f"{c}_rate" for c in profile.coords)]
    for side in ("left", "right"):
        cols += [f"{side}_speed_mps", f"{side}_rate_radps", f"{side}_accel_mps2"]
        if profile.wheel(side).torque_nm is not None:
            cols.append(f"{side}_torque_nm")
    cols += [f"phi_{n}" for n in profile.residual_names]
    cols += [f"phi_rate_{n}" for n in profile.residual_names]
    cols += ["kinetic_energy_j", "left_x_m", "left_y_m", "right_x_m", "right_y_m"]
    return cols


# Write the sampled profile as CSV (one comment line of metadata, a header, one row per sample).
def write_csv(profile: Profile, path: str | Path) -> Path:
    writer = CsvWriter(path)
    try:
        writer.add(profile)
        return writer.close(profile.lap_time_s, profile.feasible)
    finally:
        writer.discard()


class CsvWriter:
    """The profile CSV from consecutive chunks: their rows go to a temporary file beside the
    output, CHUNK_SAMPLES at a time; `close` writes the output whole (the metadata line, which
    needs the lap time and feasibility known at the end, the header, the rows) and puts it in
    place at once, so a failed or interrupted plan leaves no half-written file."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, rows = tempfile.mkstemp(prefix=f".{self.path.name}.", dir=self.path.parent)
        self.rows_path = Path(rows)
        self.rows = os.fdopen(fd, "w+", encoding="utf-8")
        self.first: Profile | None = None

    # Append the rows of the next chunk.
    def add(self, chunk: Profile) -> None:
        self.first = self.first or chunk
        parts = [chunk.t[:, None], chunk.q, chunk.qd]
        for side in ("left", "right"):
            w = chunk.wheel(side)
            parts += [w.speed_mps[:, None], w.rate_radps[:, None], w.accel_mps2[:, None]]
            if w.torque_nm is not None:
                parts.append(w.torque_nm[:, None])
        parts += [
            chunk.residual_pos,
            chunk.residual_vel,
            chunk.kinetic_energy_j[:, None],
            chunk.wheel_paths_m["left"],
            chunk.wheel_paths_m["right"],
        ]
        for i in range(0, len(chunk.t), CHUNK_SAMPLES):  # a few MB of rows at a time
            rows = np.hstack([part[i : i + CHUNK_SAMPLES] for part in parts])
            np.savetxt(self.rows, rows, delimiter=",", fmt="%.12g")

    # Write the output with the plan's lap time and feasibility; returns its path.
    def close(self, lap_time_s: float | None, feasible: bool) -> Path:
        first = self.first
        assert first is not None, "no samples"
        lap = "none" if lap_time_s is None else repr(lap_time_s)
        meta = (
            f"# uktool profile model={first.model} wheel_radius_m={first.wheel_radius_m!r} "
            f"track_width_m={first.track_width_m!r} counts_per_rev={first.counts_per_rev} "
            f"lap_time_s={lap} feasible={str(feasible).lower()}"
        )
        self.rows.seek(0)
        fd, whole = tempfile.mkstemp(prefix=f".{self.path.name}.", dir=self.path.parent)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as out:
                out.write(meta + "\n" + ",".join(csv_columns(first)) + "\n")
                shutil.copyfileobj(self.rows, out, 1 << 20)
            os.replace(whole, self.path)
        except BaseException:
            Path(whole).unlink(missing_ok=True)
            raise
        return self.path

    # Remove the temporary rows (after close, or instead of it).
    def discard(self) -> None:
        self.rows.close()
        self.rows_path.unlink(missing_ok=True)
