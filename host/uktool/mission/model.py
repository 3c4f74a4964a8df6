"""The mission model: a validated, typed, frozen `Mission` and the sections it is made of.

Nothing here reads files; `uktool.mission.load` builds these from YAML.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

MODELS = ("paper", "diff_drive")
PATH_KINDS = ("circle", "ellipse", "figure_eight", "line", "waypoints")
CLOSED_KINDS = ("circle", "ellipse", "figure_eight")
SOLVER_METHODS = ("dop853", "scipy-DOP853", "scipy-RK45", "scipy-Radau", "scipy-LSODA")

# Limits of a mission (docs/mission-format.md, "Limits"): what a plan may cost and hold.
MAX_DURATION_S = 3600.0  # longest run: an hour
MAX_WAYPOINTS = 1000  # planning costs a few ms per waypoint: a 1,000-point loop takes 3-5 s
MAX_SAMPLES = 500_000  # duration x sample_rate: the profile's rows (about 100 MB of arrays)
MAX_TICKS = 500_000  # duration x control.rate: the compiler's targets (3600 s at 100 Hz fits)


# Set a frozen dataclass's wheel_radius_left_m / _right_m that are 0 (not given) to its
# wheel_radius_m: one radius for both wheels (Robot, Profile, PreparedTable, RunHeader).
def fill_wheel_radii(obj: Any) -> None:
    for side in ("left", "right"):
        if not getattr(obj, f"wheel_radius_{side}_m"):
            object.__setattr__(obj, f"wheel_radius_{side}_m", obj.wheel_radius_m)


# The wheel_radius_left_m or _right_m of such a dataclass by the wheel's name.
def wheel_radius_of(obj: Any, side: str) -> float:
    if side not in ("left", "right"):
        raise ValueError(f"wheel must be 'left' or 'right', got {side!r}")
    return float(obj.wheel_radius_left_m if side == "left" else obj.wheel_radius_right_m)


@dataclass(frozen=True)
class Robot:
    """The robot: model, geometry, encoder, limits and mass properties."""

    model: str
    track_width_m: float  # effective wheel spacing; the constraint distance l in the paper model
    wheel_radius_m: float  # the wheels' mean effective radius
    counts_per_rev: int
    max_wheel_speed_mps: float
    max_wheel_accel_mps2: float
    masses_kg: tuple[float, float] = (1.25, 1.25)  # paper: m1, m2
    inertias_kgm2: tuple[float, float] = (0.3125, 0.3125)  # paper: I1, I2
    wheel1: str = "right"  # paper: the physical wheel that is wheel 1
    mass_kg: float = 1.0  # diff_drive: whole robot
    inertia_kgm2: float = 0.01  # diff_drive: yaw inertia about the axle midpoint
    wheel_inertia_kgm2: float = 2e-5  # diff_drive: each wheel about its axle
    # each wheel's effective radius (0: wheel_radius_m); a calibrated robot file sets both
    wheel_radius_left_m: float = 0.0
    wheel_radius_right_m: float = 0.0

    def __post_init__(self) -> None:
        fill_wheel_radii(self)

    def radius_m(self, side: str) -> float:
        """The effective radius of the wheel named "left" or "right", m."""
        return wheel_radius_of(self, side)


@dataclass(frozen=True)
class PathSpec:
    """The path: its kind and the numbers that place it (unused ones keep their defaults)."""

    kind: str
    radius_m: float = 0.0  # circle
    semi_axes_m: tuple[float, float] = (0.0, 0.0)  # ellipse (a along the rotated x axis, b)
    half_width_m: float = 0.0  # figure_eight: x extent from the centre
    half_height_m: float = 0.0  # figure_eight: y amplitude (a Gerono curve has half_width/2)
    centre_m: tuple[float, float] = (0.0, 0.0)
    rotation_rad: float = 0.0
    direction: str = "ccw"
    start_angle_rad: float = 0.0
    start_m: tuple[float, float] = (0.0, 0.0)  # line
    heading_rad: float = 0.0  # line
    length_m: float = 0.0  # line
    points_m: tuple[tuple[float, float], ...] = ()  # waypoints
    closed: bool = False  # waypoints (circle, ellipse and figure_eight are always closed)

    @property
    def is_closed(self) -> bool:
        """True for paths that repeat (a lap is one period)."""
        return self.kind in CLOSED_KINDS or (self.kind == "waypoints" and self.closed)


@dataclass(frozen=True)
class Speed:
    """Speed law along the path (diff_drive)."""

    law: str  # "constant" or "trapezoid"
    speed_mps: float | None  # None: solved from duration and laps
    accel_mps2: float | None = None  # trapezoid ramp rate
    stop_at_end: bool = True  # trapezoid: ramp down to rest at the end


@dataclass(frozen=True)
class InitialState:
    """Initial coordinates and rates (paper model: r1, θ1, r2, θ2 in m and rad)."""

    q: tuple[float, ...]
    qd: tuple[float, ...]


@dataclass(frozen=True)
class Solver:
    """Integrator tolerances, pseudo-inverse cutoff and Baumgarte gains."""

    method: str = "dop853"  # built-in DOP853, or "scipy-<solve_ivp method>"
    rtol: float = 1e-11
    atol: float = 1e-12
    pinv_rcond: float = 1e-9
    baumgarte_omega_radps: float = 2.0
    baumgarte_zeta: float = 1.0
    max_step_s: float = 2.0


@dataclass(frozen=True)
class Control:
    """The device's control loop (used by the trajectory compiler)."""

    rate_hz: float = 100.0


@dataclass(frozen=True)
class Table:
    """Trajectory-table compilation settings."""

    tolerance_mps: float = 0.001


@dataclass(frozen=True)
class Mission:
    """A whole validated mission."""

    source: str
    name: str
    robot: Robot
    path: PathSpec
    speed: Speed | None
    initial_state: InitialState | None
    duration_s: float | None
    laps: float | None
    sample_rate_hz: float
    solver: Solver
    control: Control
    table: Table
    controller: dict[str, float] = field(default_factory=dict)  # device parameters by name
    sha256: str = ""  # SHA-256 of the mission file's bytes, from the one read that loaded it
