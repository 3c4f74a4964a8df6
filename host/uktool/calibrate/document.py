"""A calibration as a robot file document (uktool.mission.robot writes and reads the file)."""

from __future__ import annotations

import datetime as dt

from uktool.calibrate.fit import FitResult
from uktool.calibrate.model import to_real
from uktool.calibrate.procedure import Calibration


# The identified numbers of one fit in SI units, rounded for people.
def _fit_doc(fit: FitResult, cpr: int, period_s: float) -> dict:
    r = to_real(fit.model, cpr, period_s)
    return {
        "gain_radps_per_duty": round(r.gain_radps_per_duty, 4),
        "deadband_duty": round(r.deadband_duty, 5),
        "friction_radps": round(r.friction_radps, 4),
        "time_constant_s": round(r.time_constant_s, 5),
        "fit_rms_counts": round(fit.rms_counts, 3),
    }


# The robot file document for a calibration; geometry is included when known.
def robot_document(
    cal: Calibration,
    wheel_radius_m: float | None = None,
    track_width_m: float | None = None,
    source: str = "",
) -> dict:
    robot: dict = {"counts_per_rev": cal.counts_per_rev}
    if wheel_radius_m is not None:
        robot["wheel_radius"] = wheel_radius_m
    if track_width_m is not None:
        robot["track_width"] = track_width_m
    controller = {
        k: (round(v, 4) if isinstance(v, float) else v) for k, v in cal.controller().items()
    }
    period_s = cal.period_us * 1e-6
    assert cal.gains is not None
    ident = {
        "date_utc": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "device": source,
        "control_period_us": cal.period_us,
        "gain_rule": cal.gains.rule,
        "sweep_hold_ticks": cal.hold_ticks,
        "polarity_found": cal.polarity_before,
    }
    if cal.counts_per_rev_measured:
        ident["counts_per_rev_measured"] = dict(cal.counts_per_rev_measured)
    for name, w in cal.wheels.items():
        ident[name] = {
            **_fit_doc(_mean_fit(w), cal.counts_per_rev, period_s),
            "forward": _fit_doc(w.forward, cal.counts_per_rev, period_s),
            "backward": _fit_doc(w.backward, cal.counts_per_rev, period_s),
        }
    return {"robot": robot, "controller": controller, "calibration": ident}


# A FitResult carrying a wheel's mean model (for the summary numbers).
def _mean_fit(w) -> FitResult:
    return FitResult(w.model, w.model, max(w.forward.rms_counts, w.backward.rms_counts), ())
