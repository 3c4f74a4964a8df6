"""Plan a mission: integrate the Udwadia–Kalaba equations of motion and sample a `Profile`."""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from uktool import progress
from uktool.errors import InputError
from uktool.mission.load import check_run_length
from uktool.mission.model import Mission, PathSpec, Robot
from uktool.planning import split
from uktool.planning.dynamics import cases, paths, speed
from uktool.planning.dynamics.integrate import ScipySolution, Solution, dop853, scipy_solve
from uktool.planning.motion import (  # noqa: F401 (RESIDUAL_LIMIT_*: the planner's limits)
    RESIDUAL_LIMIT_POSITION,
    RESIDUAL_LIMIT_VELOCITY,
    Profile,
    Violation,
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
# spline, at every knot (each piece integrates one cubic, extended past its knots).
def integrate_case(
    case: cases.Case,
    duration: float,
    rtol: float,
    atol: float,
    max_step: float,
    method: str = "dop853",
) -> list[Piece]:
    cuts = case.law.breakpoints() if case.law is not None else [0.0, duration]
    cuts = [c for c in cuts if c < duration] + [duration]
    pieces: list[Piece] = []
    y = case.y0
    for t0, t1 in itertools.pairwise(cuts):
        if t1 - t0 <= 0:
            continue
        if method != "dop853":
            rhs = _reporting(case.fast_rhs(), duration)
            pieces.append(
                scipy_solve(rhs, t0, y, t1, rtol, atol, method.split("-", 1)[1], max_step)
            )
        elif isinstance(case.path, paths.Spline):
            pieces += _knot_pieces(case, case.path, (t0, t1, duration), y, (rtol, atol, max_step))
        elif (cut := split.split_time(case, t0, t1, y)) is not None:
            rhs = _reporting(case.fast_rhs(), duration, (t0, (t1 - t0) / (cut - t0)))
            pieces += split.halves(rhs, case, (t0, cut, t1), y, (rtol, atol, max_step))
        else:
            rhs = _reporting(case.fast_rhs(), duration)
            pieces.append(dop853(rhs, t0, y, t1, rtol, atol, max_step))
        y = pieces[-1].y_end
    return pieces


# DOP853 over span = (t0, t1, duration) on a spline path, one piece per cubic: each ends where s
# reaches the next knot, and the next starts there on the next cubic with the step size reached.
def _knot_pieces(
    case: cases.Case,
    spline: paths.Spline,
    span: tuple[float, float, float],
    y: np.ndarray,
    tols: tuple[float, float, float],
) -> list[Solution]:
    t, t1, duration = span
    index = spline.segment_index(float(y[S_INDEX]))
    found: list[Solution] = []
    step: float | None = None
    while t < t1:
        segment = spline.segment(index)
        rhs = _reporting(dataclasses.replace(case, path=segment).fast_rhs(), duration)
        stop = None if math.isinf(segment.end) else (S_INDEX, segment.end)
        sol = dop853(rhs, t, y, t1, *tols, stop=stop, first_step=step)
        found.append(sol)
        t, y, step, index = sol.t_end, sol.y_end, sol.next_step, index + 1
        step = None if math.isinf(step) else step
    return found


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


# Time of the first full lap, or None.
def lap_time(case: cases.Case, pieces: list[Piece]) -> float | None:
    if case.lap_index is None:
        return None
    target = case.y0[case.lap_index] + case.lap_span
    for sol in pieces:
        hit = sol.first_crossing(case.lap_index, target)
        if hit is not None:
            return float(hit)
    return None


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


# Plan a mission: the sampled UK solution as a Profile.
def plan(mission: Mission) -> Profile:
    case, duration = build_case(mission)
    sv = mission.solver
    try:
        pieces = integrate_case(case, duration, sv.rtol, sv.atol, sv.max_step_s, sv.method)
    except FloatingPointError as exc:
        raise InputError(mission.source, "solver", f"integration failed: {exc}") from None
    count = math.floor(duration * mission.sample_rate_hz + 1e-9) + 1
    t = np.arange(count) / mission.sample_rate_hz
    y = sample(pieces, t)
    lap = lap_time(case, pieces)
    del pieces  # the dense output is done with: its memory is free for the post-processing
    n = case.n
    q, qd = y[:, :n], y[:, n:]
    res, energy, kin = _derived_all(case, mission, t, y)
    rb, mod = mission.robot, case.module
    wheels = {
        side: WheelProfile(
            kin.speed[side], kin.speed[side] / rb.radius_m(side), kin.accel[side], kin.torque[side]
        )
        for side in ("left", "right")
    }
    p = mod.P
    return Profile(
        model=case.model,
        t=t,
        coords=tuple(mod.COORDS),
        q=q,
        qd=qd,
        left=wheels["left"],
        right=wheels["right"],
        residual_names=tuple(mod.CONSTRAINTS),
        residual_pos=res[:, :p],
        residual_vel=res[:, p:],
        kinetic_energy_j=energy,
        wheel_radius_m=rb.wheel_radius_m,
        track_width_m=rb.track_width_m,
        counts_per_rev=rb.counts_per_rev,
        lap_time_s=lap,
        wheel_paths_m=kin.paths,
        violations=find_violations(t, wheels, rb),
        wheel_radius_left_m=rb.wheel_radius_left_m,
        wheel_radius_right_m=rb.wheel_radius_right_m,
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


# _derived over every sample, CHUNK_SAMPLES at a time, each run written into arrays allocated
# once for the whole profile (no list of runs joined at the end: that held the results twice).
def _derived_all(
    case: cases.Case, mission: Mission, t: np.ndarray, y: np.ndarray
) -> tuple[np.ndarray, np.ndarray, cases.WheelKinematics]:
    count = len(t)
    r, e, k = _derived(case, mission, t[:CHUNK_SAMPLES], y[:CHUNK_SAMPLES])
    res, energy = np.empty((count, r.shape[1])), np.empty(count)
    kin = cases.WheelKinematics(*(_like(getattr(k, f), count) for f in _KIN_FIELDS))
    for i in range(0, count, CHUNK_SAMPLES):
        part = slice(i, i + CHUNK_SAMPLES)
        if i:
            r, e, k = _derived(case, mission, t[part], y[part])
        res[part], energy[part] = r, e
        for field in _KIN_FIELDS:
            for side, values in getattr(k, field).items():
                if values is not None:
                    getattr(kin, field)[side][part] = values
    return res, energy, kin


_KIN_FIELDS = ("speed", "accel", "torque", "paths")


# Arrays for `count` samples shaped like one run's per-wheel arrays (None stays None).
def _like(parts: Mapping[str, np.ndarray | None], count: int) -> dict:
    return {
        side: None if v is None else np.empty((count, *v.shape[1:]), dtype=v.dtype)
        for side, v in parts.items()
    }


# The numbers `uktool plan` reports (also its --json object).
def summarize(profile: Profile) -> dict:
    wheels = {}
    for side in ("left", "right"):
        w = profile.wheel(side)
        wheels[side] = {
            "speed_min_mps": float(w.speed_mps.min()),
            "speed_max_mps": float(w.speed_mps.max()),
            "rate_max_radps": float(np.abs(w.rate_radps).max()),
            "accel_max_mps2": float(np.abs(w.accel_mps2).max()),
        }
        if w.torque_nm is not None:
            wheels[side]["torque_max_nm"] = float(np.abs(w.torque_nm).max())
    pos = profile.residual_pos[:, ~np.isnan(profile.residual_pos).all(axis=0)]
    summary = {
        "model": profile.model,
        "duration_s": profile.duration_s,
        "lap_time_s": profile.lap_time_s,
        "samples": len(profile.t),
        "sample_rate_hz": profile.sample_rate_hz,
        "wheels": wheels,
        "residual_max": {
            "position": float(np.abs(pos).max()) if pos.size else 0.0,
            "velocity": float(np.abs(profile.residual_vel).max()),
        },
        "residual_excess": [
            {"quantity": q, "value": v, "limit": lim} for q, v, lim in residual_excess(profile)
        ],
        "violations": [
            {
                "wheel": v.wheel,
                "quantity": v.quantity,
                "t_s": v.t_s,
                "value": v.value,
                "limit": v.limit,
            }
            for v in profile.violations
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


# Write the sampled profile as CSV (one comment line of metadata, a header, one row per sample),
# CHUNK_SAMPLES rows at a time.
def write_csv(profile: Profile, path: str | Path) -> Path:
    parts = [profile.t[:, None], profile.q, profile.qd]
    for side in ("left", "right"):
        w = profile.wheel(side)
        parts += [w.speed_mps[:, None], w.rate_radps[:, None], w.accel_mps2[:, None]]
        if w.torque_nm is not None:
            parts.append(w.torque_nm[:, None])
    parts += [
        profile.residual_pos,
        profile.residual_vel,
        profile.kinetic_energy_j[:, None],
        profile.wheel_paths_m["left"],
        profile.wheel_paths_m["right"],
    ]
    lap = "none" if profile.lap_time_s is None else repr(profile.lap_time_s)
    meta = (
        f"# uktool profile model={profile.model} wheel_radius_m={profile.wheel_radius_m!r} "
        f"track_width_m={profile.track_width_m!r} counts_per_rev={profile.counts_per_rev} "
        f"lap_time_s={lap} feasible={str(profile.feasible).lower()}"
    )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", encoding="utf-8") as out:
        out.write(meta + "\n" + ",".join(csv_columns(profile)) + "\n")
        for i in range(0, len(profile.t), CHUNK_SAMPLES):  # a few MB of rows at a time
            rows = np.hstack([part[i : i + CHUNK_SAMPLES] for part in parts])
            np.savetxt(out, rows, delimiter=",", fmt="%.12g")
    return path
