"""The robot profile YAML that `uktool calibrate --out robot.yaml` writes and missions include.

    robot:        counts_per_rev (and wheel_radius, track_width when given)
    controller:   kp, ki, kx, ff_left, ff_right, deadband_left, deadband_right, polarity
    calibration:  what was identified, per wheel and direction, and the gain rule (informative;
                  a mission's `include:` reads only robot and controller)
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path

from uktool.calibrate.fit import FitResult
from uktool.calibrate.model import to_real
from uktool.calibrate.procedure import Calibration


# The identified numbers of one fit in SI units, rounded for people.
def _fit_doc(fit: FitResult, cpr: int, period_s: float) -> dict:
    r = to_real(fit.model, cpr, period_s)
    return {"gain_radps_per_duty": round(r.gain_radps_per_duty, 4),
            "deadband_duty": round(r.deadband_duty, 5),
            "friction_radps": round(r.friction_radps, 4),
            "time_constant_s": round(r.time_constant_s, 5),
            "fit_rms_counts": round(fit.rms_counts, 3)}


# The profile document for a calibration; geometry is included when known.
def profile_document(cal: Calibration, wheel_radius_m: float | None = None,
                     track_width_m: float | None = None, source: str = "") -> dict:
    robot: dict = {"counts_per_rev": cal.counts_per_rev}
    if wheel_radius_m is not None:
        robot["wheel_radius"] = wheel_radius_m
    if track_width_m is not None:
        robot["track_width"] = track_width_m
    controller = {k: (round(v, 4) if isinstance(v, float) else v)
                  for k, v in cal.controller().items()}
    period_s = cal.period_us * 1e-6
    assert cal.gains is not None
    ident = {"date_utc": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
             "device": source, "control_period_us": cal.period_us,
             "gain_rule": cal.gains.rule, "sweep_hold_ticks": cal.hold_ticks,
             "polarity_found": cal.polarity_before}
    if cal.counts_per_rev_measured:
        ident["counts_per_rev_measured"] = dict(cal.counts_per_rev_measured)
    for name, w in cal.wheels.items():
        ident[name] = {**_fit_doc(_mean_fit(w), cal.counts_per_rev, period_s),
                       "forward": _fit_doc(w.forward, cal.counts_per_rev, period_s),
                       "backward": _fit_doc(w.backward, cal.counts_per_rev, period_s)}
    return {"robot": robot, "controller": controller, "calibration": ident}


# A FitResult carrying a wheel's mean model (for the summary numbers).
def _mean_fit(w) -> FitResult:
    return FitResult(w.model, w.model, max(w.forward.rms_counts, w.backward.rms_counts), ())


# Write the profile YAML (through a temporary file and a rename).
def write_profile(path: Path, doc: dict) -> None:
    import yaml

    head = ("# Robot profile written by `uktool calibrate`. Include it in a mission with\n"
            f"#   include: {path.name}\n"
            "# The mission's own robot and controller values override these.\n")
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(head + yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    tmp.replace(path)
