"""The robot's body under the Python emulator: the ideal plant or a world's MuJoCo physics, and
the truth log of its true pose during runs.

    body = make_body(opts)            # from emu:// options: plant, world, truth
    body.advance(duty, t_s); body.counts(w); body.pose()
    body.run_started(); body.tick(run_tick, period_s)   # truth rows, if a truth file is set

Without a world it is today's ideal plant (plant.py, drive.py), bit for bit. A world with
`physics: ideal` gives the ideal plant the world's geometry and motors; `physics: mujoco` runs the
world's MJCF (uktool.world.mjcf) in MuJoCo.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import IO

from uktool.errors import InputError
from uktool.sim import plant as pm
from uktool.sim.drive import advance_plant
from uktool.sim.options import EmuOptions
from uktool.sim.wiring import Wiring
from uktool.world.model import Nominal, World, load_world
from uktool.world.physics import MujocoPlant, world_xml
from uktool.world.truth import Pose, TruthRow, TruthWriter


# The nominal robot of an ideal plant's parameters.
def nominal_of(p: pm.PlantParams) -> Nominal:
    return Nominal(
        wheel_radius_m=p.wheel_radius_m,
        track_width_m=p.track_width_m,
        counts_per_rev=p.counts_per_rev,
        gain_radps_per_duty=p.gain_radps_per_duty,
        time_constant_s=p.time_constant_s,
        deadband_duty=p.deadband_duty,
        friction_radps=p.friction_radps,
    )


# The ideal plant with a world's true geometry and motors (physics: ideal).
def ideal_params(p: pm.PlantParams, w: World) -> pm.PlantParams:
    return replace(
        p,
        wheel_radius_m=w.wheel_radius_m[0],
        track_width_m=w.track_width_m,
        counts_per_rev=w.counts_per_rev,
        time_constant_s=w.time_constant_s[0],
        deadband_duty=w.deadband_duty[0],
        friction_radps=w.friction_radps[0],
        gain_mismatch=(w.motor_gain[0] - 1.0, w.motor_gain[1] - 1.0),
    )


class Body:
    """The plant the emulator drives, its encoders, its true pose and the truth log."""

    def __init__(self, params: pm.PlantParams, fine: bool, physics: MujocoPlant | None) -> None:
        self.params = params
        self.fine = fine
        self.physics = physics
        self.wiring = Wiring(params.wiring)
        self.state = pm.PlantState()
        self._truth: TruthWriter | None = None
        self._truth_file: IO[str] | None = None
        self._run = 0
        self._origin = Pose(0.0, 0.0, 0.0)

    # Write truth rows to `path` from now on (header first).
    def open_truth(self, path: str) -> None:
        try:
            self._truth_file = open(path, "w", buffering=1)  # noqa: SIM115 (lives with the body)
        except OSError as exc:
            raise InputError(path, "truth", f"cannot write ({exc.strerror})") from None
        self._truth = TruthWriter(self._truth_file)

    # Bring the plant up to `t_s` with the MCU's output duties (left, right) held since the last
    # call; the wiring decides which wheel each drives, and which way.
    def advance(self, duty: tuple[float, float], t_s: float) -> None:
        duty = self.wiring.wheel_duty(duty)
        if self.physics is not None:
            self.physics.advance(duty, t_s)
        else:
            self.state = advance_plant(self.params, self.state, duty, t_s, self.fine)

    # Wheel `w`'s true encoder count now.
    def wheel_counts(self, w: int) -> int:
        if self.physics is not None:
            return self.physics.counts(w)
        return pm.counts(self.params, self.state, w)

    # The count encoder input `i`'s decoder holds now (the wiring between encoders and pins).
    def counts(self, i: int) -> int:
        if not self.wiring.faults:
            return self.wheel_counts(i)
        return self.wiring.input_counts((self.wheel_counts(0), self.wheel_counts(1)), i)

    # The true pose now, in the world frame.
    def pose(self) -> Pose:
        if self.physics is not None:
            return self.physics.pose()
        return Pose(self.state.x_m, self.state.y_m, self.state.heading_rad)

    # Each wheel's slip now, m/s (the ideal plant's wheels never slip).
    def slip_mps(self) -> tuple[float, float]:
        return self.physics.slip_mps() if self.physics is not None else (0.0, 0.0)

    # A RUN began now: the truth's frame is the pose now; its row for tick 0.
    def run_started(self) -> None:
        self._run += 1
        self._origin = self.pose()
        self.tick(0, 0.0)

    # The truth row of run tick `tick` (the pose when it latched the encoders), if logging.
    def tick(self, tick: int, period_s: float) -> None:
        if self._truth is None:
            return
        p = self.pose().relative_to(self._origin)
        slip = self.slip_mps()
        self._truth.write(
            TruthRow(self._run, tick, tick * period_s, p.x_m, p.y_m, p.heading_rad, *slip)
        )

    # Close the truth file.
    def close(self) -> None:
        if self._truth_file is not None:
            self._truth_file.close()
            self._truth_file = self._truth = None


# The body an emulator's options ask for.
def make_body(opts: EmuOptions) -> Body:
    params, physics = opts.plant, None
    if opts.world is not None:
        world = load_world(opts.world, nominal_of(opts.plant))
        if world.physics == "ideal":
            params = ideal_params(opts.plant, world)
        else:
            if any(at is not None for at in opts.plant.block_at_s):
                raise InputError(opts.world, "physics", "block needs the ideal plant, not mujoco")
            physics = MujocoPlant(world_xml(world))
    body = Body(params, opts.plant_step == "fine", physics)
    if opts.truth is not None:
        body.open_truth(str(Path(opts.truth)))
    return body
