"""The planner's output: a sampled, typed wheel-rate profile (the plan → compile boundary).

Conventions: SI units; `left` and `right` are the robot's physical wheels seen from above with the
robot facing forward; a positive wheel rate drives the robot forward. Every array has one entry per
sample time in `t` (uniform spacing 1/sample_rate_hz, starting at 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uktool.mission.model import fill_wheel_radii, wheel_radius_of


@dataclass(frozen=True)
class WheelProfile:
    """One wheel's motion: surface speed, angular rate, acceleration and (where modelled) torque."""

    speed_mps: np.ndarray  # forward surface speed of the wheel's contact point, m/s
    rate_radps: np.ndarray  # wheel angular rate, rad/s (= speed_mps / that wheel's radius)
    accel_mps2: np.ndarray  # d(speed_mps)/dt, m/s^2
    torque_nm: np.ndarray | None = None  # drive torque about the axle, N·m, None if not modelled


@dataclass(frozen=True)
class Violation:
    """One limit the profile breaks: which wheel, which quantity, when, and by how much."""

    wheel: str  # "left" or "right"
    quantity: str  # "speed" or "accel"
    t_s: float  # first sample time where the limit is exceeded
    value: float  # the value at the worst sample (m/s or m/s^2)
    limit: float  # the robot's limit for that quantity


@dataclass(frozen=True)
class Profile:
    """The sampled solution of a mission: coordinates, wheel motion, residuals and energy."""

    model: str  # "paper" or "diff_drive"
    t: np.ndarray  # sample times, s, shape (N,)
    coords: tuple[str, ...]  # names of the generalized coordinates
    q: np.ndarray  # generalized coordinates, shape (N, n)
    qd: np.ndarray  # their rates, shape (N, n)
    left: WheelProfile
    right: WheelProfile
    residual_names: tuple[str, ...]  # one name per constraint
    residual_pos: np.ndarray  # constraint residuals phi, shape (N, p) (units of each constraint)
    residual_vel: np.ndarray  # their time derivatives phi', shape (N, p)
    kinetic_energy_j: np.ndarray  # shape (N,)
    wheel_radius_m: float
    track_width_m: float
    counts_per_rev: int
    lap_time_s: float | None  # time of the first full lap for closed paths, else None
    wheel_paths_m: dict[str, np.ndarray] = field(default_factory=dict)  # "left"/"right" -> (N, 2)
    violations: tuple[Violation, ...] = ()
    # each wheel's effective radius (0: wheel_radius_m); rate_radps is speed_mps over it
    wheel_radius_left_m: float = 0.0
    wheel_radius_right_m: float = 0.0

    def __post_init__(self) -> None:
        fill_wheel_radii(self)

    def radius_m(self, side: str) -> float:
        """The effective radius of the wheel named "left" or "right", m."""
        return wheel_radius_of(self, side)

    @property
    def duration_s(self) -> float:
        """Length of the profile in seconds."""
        return float(self.t[-1] - self.t[0])

    @property
    def sample_rate_hz(self) -> float:
        """Uniform sample rate of the profile."""
        return float((len(self.t) - 1) / self.duration_s) if len(self.t) > 1 else 0.0

    @property
    def feasible(self) -> bool:
        """True when no wheel exceeds the robot's speed or acceleration limit and the constraint
        residuals stay within the planner's limits (residual_excess): what `plan` calls
        feasible."""
        return not self.violations and not residual_excess(self)

    def wheel(self, side: str) -> WheelProfile:
        """The profile of the wheel named "left" or "right"."""
        if side not in ("left", "right"):
            raise ValueError(f"wheel must be 'left' or 'right', got {side!r}")
        return self.left if side == "left" else self.right


# How far the constraint residuals may exceed their value at the start (a start off the path is
# allowed and Baumgarte pulls it in): 1 µm (or µrad) for φ, 1 µm/s for φ'. A healthy plan stays
# below 1e-9 here; beyond the limit the integrator (solver.rtol/atol loosened) no longer keeps
# the constraints, and the wheel speeds it gives are not those of the path.
RESIDUAL_LIMIT_POSITION = 1e-6
RESIDUAL_LIMIT_VELOCITY = 1e-6


# The residuals that break RESIDUAL_LIMIT_*: (quantity, largest value, what it may reach). φ' is
# judged only for a start on the constraints (off them, Baumgarte drives φ' while φ decays).
def residual_excess(profile: Profile) -> list[tuple[str, float, float]]:
    pos = profile.residual_pos[:, ~np.isnan(profile.residual_pos).all(axis=0)]
    found = []
    start_pos = float(np.abs(pos[0]).max()) if pos.size else 0.0
    checks = [("position", pos, start_pos + RESIDUAL_LIMIT_POSITION)]
    if start_pos <= RESIDUAL_LIMIT_POSITION:
        start_vel = float(np.abs(profile.residual_vel[0]).max()) if profile.residual_vel.size else 0
        checks.append(("velocity", profile.residual_vel, start_vel + RESIDUAL_LIMIT_VELOCITY))
    for quantity, values, allowed in checks:
        worst = float(np.abs(values).max()) if values.size else 0.0
        if not worst <= allowed:  # NaN counts as broken
            found.append((quantity, worst, allowed))
    return found
