"""Pure teleop logic: the robot's geometry, key presses to a motion command (with the dead-man
rule), the command to wheel rates in Q16.16 counts per tick, and odometry from the counts.

The dead-man rule. A terminal repeats a held key (about 30 Hz) only after an initial delay of
0.25-0.5 s, and repeats only the last key pressed. So a motion key drives for FIRST_HOLD_S after a
fresh press (long enough to bridge the initial delay), and for REPEAT_HOLD_S after each repeat of
the same key (a repeat is the same key again within FIRST_HOLD_S). Holding a key keeps the robot
driving; releasing it stops the command within REPEAT_HOLD_S (FIRST_HOLD_S for a single tap), the
0.5 s the rule allows. Space stops at once. The device's DRIVE hold_ms is the second layer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from uktool.teleop.keys import MOTION_KEYS, Key
from uktool.wire import generated as g

FIRST_HOLD_S = 0.5  # a fresh press of a motion key drives this long
REPEAT_HOLD_S = 0.35  # each auto-repeat of the held key extends the drive this long (a repeat
# rate down to 3 Hz, or a busy laptop, keeps a held key driving; with the next 50 ms refresh the
# STOP leaves within 0.4 s of the release)
LEVELS = 9  # speed levels 1..9; level n drives at n/9 of the top speed
START_LEVEL = 3
Q16 = 1 << 16
DEFAULT_WHEEL_RADIUS_M = 0.0325  # a mission's default wheel_radius (docs/mission-format.md)
DEFAULT_TRACK_WIDTH_M = 0.2  # the examples' and the emulated robot's track


@dataclass(frozen=True)
class Geometry:
    """What turns m/s into counts per tick: wheel radii, track, encoder counts and the tick."""

    wheel_radius_left_m: float
    wheel_radius_right_m: float
    track_width_m: float
    counts_per_rev: int
    period_s: float
    source: str  # where the numbers came from, for the screen

    # Counts per tick of a wheel surface speed in m/s on wheel `side` ("left" or "right").
    def counts_per_tick(self, speed_mps: float, side: str) -> float:
        r = self.wheel_radius_left_m if side == "left" else self.wheel_radius_right_m
        return speed_mps / (2 * math.pi * r) * self.counts_per_rev * self.period_s

    # The wheel surface speed in m/s of a rate in counts per tick on wheel `side`.
    def speed_mps(self, counts_per_tick: float, side: str) -> float:
        return counts_per_tick / self.counts_per_tick(1.0, side)

    # Metres a wheel's surface travels for `counts` encoder counts.
    def metres(self, counts: int, side: str) -> float:
        return self.speed_mps(counts, side) * self.period_s


@dataclass(frozen=True)
class Motion:
    """A motion command: forward speed of the axle's midpoint and yaw rate (left positive)."""

    speed_mps: float = 0.0
    yaw_radps: float = 0.0

    @property
    def still(self) -> bool:
        """True for the zero command."""
        return self.speed_mps == 0.0 and self.yaw_radps == 0.0


@dataclass(frozen=True)
class Teleop:
    """The keyboard's state: speed level, the motion key held and when it was last seen."""

    top_speed_mps: float
    track_width_m: float
    level: int = START_LEVEL
    key: Key | None = None  # the motion key driving now (None: stopped)
    pressed_s: float = 0.0  # when that key was last seen
    repeating: bool = False  # the last sighting was an auto-repeat

    @property
    def speed_mps(self) -> float:
        """The forward speed of the current level."""
        return self.top_speed_mps * self.level / LEVELS

    # The state after `key` (with `level` for Key.LEVEL) at time `now_s`.
    def press(self, key: Key, now_s: float, level: int = 0) -> Teleop:
        if key in MOTION_KEYS:
            again = key == self.key and now_s - self.pressed_s <= FIRST_HOLD_S
            return replace(self, key=key, pressed_s=now_s, repeating=again)
        if key is Key.LEVEL:
            return replace(self, level=min(max(level, 1), LEVELS))
        if key is Key.FASTER:
            return replace(self, level=min(self.level + 1, LEVELS))
        if key is Key.SLOWER:
            return replace(self, level=max(self.level - 1, 1))
        return replace(self, key=None)  # space, quit, suspend: no motion

    # When the held key's command lapses unless the key is seen again.
    def deadline_s(self) -> float:
        return self.pressed_s + (REPEAT_HOLD_S if self.repeating else FIRST_HOLD_S)

    # The motion asked for at `now_s`: the key's motion until the dead-man deadline, then none.
    def motion(self, now_s: float) -> Motion:
        if self.key is None or now_s >= self.deadline_s():
            return Motion()
        v = self.speed_mps
        yaw = v / self.track_width_m  # turning in place: each wheel at half the level's speed
        return {
            Key.FORWARD: Motion(v, 0.0),
            Key.BACKWARD: Motion(-v, 0.0),
            Key.LEFT: Motion(0.0, yaw),
            Key.RIGHT: Motion(0.0, -yaw),
        }[self.key]


@dataclass(frozen=True)
class WheelRates:
    """A DRIVE RATE setpoint: each wheel's rate in Q16.16 counts per tick, and in m/s."""

    left_q16: int
    right_q16: int
    left_mps: float
    right_mps: float


# The wheel rates of a motion, clamped to the device's DRIVE limit (|rate| <= 64 counts/tick).
def wheel_rates(motion: Motion, geom: Geometry) -> WheelRates:
    half = motion.yaw_radps * geom.track_width_m / 2
    speeds = {"left": motion.speed_mps - half, "right": motion.speed_mps + half}
    lim = g.DRIVE_RATE_MAX_Q16
    q16 = {s: round(geom.counts_per_tick(v, s) * Q16) for s, v in speeds.items()}
    q16 = {s: min(max(v, -lim), lim) for s, v in q16.items()}
    return WheelRates(
        q16["left"],
        q16["right"],
        geom.speed_mps(q16["left"] / Q16, "left"),
        geom.speed_mps(q16["right"] / Q16, "right"),
    )


@dataclass(frozen=True)
class Pose:
    """Odometry of the axle midpoint from where DRIVE started: x forward, y left, heading left."""

    x_m: float = 0.0
    y_m: float = 0.0
    heading_rad: float = 0.0
    left_counts: int = 0  # the counts this pose was integrated to
    right_counts: int = 0
    tick: int = 0


# The pose after the measured counts moved to (left, right) at `tick`; counts restart from 0 at
# each DRIVE that enters DRIVING (the tick goes back), so the pose carries on from there.
def advance(pose: Pose, left: int, right: int, tick: int, geom: Geometry) -> Pose:
    base = (0, 0) if tick < pose.tick else (pose.left_counts, pose.right_counts)
    dl = geom.metres(left - base[0], "left")
    dr = geom.metres(right - base[1], "right")
    dtheta = (dr - dl) / geom.track_width_m
    mid = pose.heading_rad + dtheta / 2
    d = (dl + dr) / 2
    return Pose(
        pose.x_m + d * math.cos(mid),
        pose.y_m + d * math.sin(mid),
        pose.heading_rad + dtheta,
        left,
        right,
        tick,
    )
