"""The planner's output: a sampled, typed wheel-rate profile (the plan → compile boundary).

Conventions: SI units; `left` and `right` are the robot's physical wheels seen from above with the
robot facing forward; a positive wheel rate drives the robot forward. Every array has one entry per
sample time in `t` (uniform spacing 1/sample_rate_hz, starting at 0).
"""

from __future__ import annotations

import math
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
    watch = ResidualWatch()
    watch.add(profile.residual_pos, profile.residual_vel)
    return watch.excess()


class ResidualWatch:
    """The constraint residuals of a profile read in consecutive chunks: their largest values
    (a column of φ that is NaN in every sample is not one: that constraint does not apply; any
    other NaN is the largest value) and their start, for residual_excess and the summary."""

    def __init__(self) -> None:
        self.applies: np.ndarray | None = None  # per φ column: not NaN in some sample
        self.pos_max: np.ndarray | None = None  # per φ column: largest |φ| (NaN propagates)
        self.vel_max: np.ndarray | None = None  # per φ' column: largest |φ'|
        self.pos_start: np.ndarray | None = None  # |φ| and |φ'| of the first sample
        self.vel_start: np.ndarray | None = None

    # Take the next chunk's residuals φ and φ' (rows: samples, columns: constraints).
    def add(self, residual_pos: np.ndarray, residual_vel: np.ndarray) -> None:
        pos, vel = np.abs(residual_pos), np.abs(residual_vel)
        if not len(pos):
            return
        applies, pos_max, vel_max = ~np.isnan(pos).all(axis=0), pos.max(axis=0), vel.max(axis=0)
        if self.applies is None or self.pos_max is None or self.vel_max is None:
            self.applies, self.pos_max, self.vel_max = applies, pos_max, vel_max
            self.pos_start, self.vel_start = pos[0], vel[0]
            return
        self.applies = self.applies | applies
        self.pos_max = np.maximum(self.pos_max, pos_max)
        self.vel_max = np.maximum(self.vel_max, vel_max)

    # The largest |φ| and |φ'| (0 with nothing to judge) and |φ| at the start.
    def largest(self) -> tuple[float, float, float]:
        if self.applies is None or self.pos_max is None or self.vel_max is None:
            return 0.0, 0.0, 0.0
        kept = self.pos_max[self.applies]
        assert self.pos_start is not None
        start = float(self.pos_start[self.applies].max()) if kept.size else 0.0
        vel = float(self.vel_max.max()) if self.vel_max.size else 0.0
        return (float(kept.max()) if kept.size else 0.0), vel, start

    # residual_excess of what was read.
    def excess(self) -> list[tuple[str, float, float]]:
        worst_pos, worst_vel, start_pos = self.largest()
        checks = [("position", worst_pos, start_pos + RESIDUAL_LIMIT_POSITION)]
        if start_pos <= RESIDUAL_LIMIT_POSITION:
            vs = self.vel_start
            start_vel = float(vs.max()) if vs is not None and vs.size else 0.0
            checks.append(("velocity", worst_vel, start_vel + RESIDUAL_LIMIT_VELOCITY))
        return [(q, worst, allowed) for q, worst, allowed in checks if not worst <= allowed]


class ViolationWatch:
    """The violations of a whole profile (planner.find_violations') from its consecutive chunks,
    each with the violations of its own samples: per wheel and quantity the first time over, from
    the earliest chunk over, and the worst value, from the chunk that holds the largest |value|
    (the earliest of equals), or NaN where any sample of that quantity is NaN (np.argmax, on the
    whole, takes the first NaN)."""

    def __init__(self) -> None:
        self.found: dict[tuple[str, str], Violation] = {}
        self.nan: set[tuple[str, str]] = set()

    # Take the next chunk.
    def add(self, chunk: Profile) -> None:
        for v in chunk.violations:
            key = (v.wheel, v.quantity)
            seen = self.found.get(key)
            if seen is None:
                self.found[key] = v
            elif abs(v.value) > abs(seen.value):
                self.found[key] = Violation(v.wheel, v.quantity, seen.t_s, v.value, v.limit)
        for side in ("left", "right"):
            w = chunk.wheel(side)
            for quantity, values in (("speed", w.speed_mps), ("accel", w.accel_mps2)):
                if (side, quantity) not in self.nan and np.isnan(values).any():
                    self.nan.add((side, quantity))

    # The violations of every chunk taken, in find_violations' order.
    def violations(self) -> tuple[Violation, ...]:
        order = [(w, q) for w in ("left", "right") for q in ("speed", "accel")]
        found = []
        for key in order:
            if key in self.found:
                v = self.found[key]
                value = math.nan if key in self.nan else v.value
                found.append(Violation(v.wheel, v.quantity, v.t_s, value, v.limit))
        return tuple(found)
