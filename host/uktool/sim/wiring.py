"""Wiring faults between the MCU and the plant, the same on both emulators (firmware/sim/board.c).

A fault list such as `motors_swapped,left_encoder_no_a` (emu:// option `wiring=`, uk_sim
`--wiring`) says how the robot was wired wrongly. The chain, from the MCU's outputs to the pins
it reads back:

    motor output o  --motors_swapped-->  the motor of wheel w  --<side>_motor_inverted-->  wheel w
    wheel w's encoder  --<side>_encoder_inverted (A and B wires swapped)-->
        --encoders_swapped-->  encoder input i  --<side>_encoder_no_a / no_b: that pin stays low

Per-wheel faults name the physical wheel (its motor, its encoder); the swaps are the cables
crossed between the sides. `no_motor_power`: the H-bridge drives nothing (no supply, STBY low,
enable jumper off). A missing channel behaves as the firmware's x4 decoder does with that pin
held low: the count follows the live channel's level only, so it toggles between two adjacent
values as the wheel turns (B alone: +1 when B rises, -1 when it falls; A alone: -1 when A rises,
+1 when it falls).
"""

from __future__ import annotations

from dataclasses import dataclass

from uktool.errors import InputError

# The fault names, in the order of their bits in firmware/sim/plant.h's UK_WIRING_* flags.
WIRING_FAULTS = (
    "motors_swapped",
    "encoders_swapped",
    "left_motor_inverted",
    "right_motor_inverted",
    "left_encoder_inverted",
    "right_encoder_inverted",
    "left_encoder_no_a",
    "left_encoder_no_b",
    "right_encoder_no_a",
    "right_encoder_no_b",
    "no_motor_power",
)
SIDES = ("left", "right")


# Parse a comma list of fault names (blank: none) into the sorted tuple PlantParams keeps.
def parse_wiring(source: str, field: str, text: str) -> tuple[str, ...]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    for name in names:
        if name not in WIRING_FAULTS:
            raise InputError(
                source, field, f"unknown wiring fault {name!r} (known: {', '.join(WIRING_FAULTS)})"
            )
    return tuple(sorted(set(names), key=WIRING_FAULTS.index))


@dataclass(frozen=True)
class Wiring:
    """A set of wiring faults, applied to the motor duties and to the encoder counts."""

    faults: tuple[str, ...] = ()

    # True when the named fault is present.
    def has(self, name: str) -> bool:
        return name in self.faults

    # Each wheel's motor duty from the MCU's two output duties (left output, right output).
    def wheel_duty(self, out_duty: tuple[float, float]) -> tuple[float, float]:
        if self.has("no_motor_power"):
            return (0.0, 0.0)
        swapped = self.has("motors_swapped")
        duty = [out_duty[1 - w if swapped else w] for w in (0, 1)]
        for w, side in enumerate(SIDES):
            if self.has(f"{side}_motor_inverted"):
                duty[w] = -duty[w]
        return (duty[0], duty[1])

    # The wheel whose encoder reaches input `i`.
    def source_wheel(self, i: int) -> int:
        return 1 - i if self.has("encoders_swapped") else i

    # The count input `i`'s decoder holds, from the wheels' true counts (up to a constant offset
    # while a channel is missing, which the device's per-tick deltas never see).
    def input_counts(self, wheel_counts: tuple[int, int], i: int) -> int:
        w = self.source_wheel(i)
        side = SIDES[w]
        count = -wheel_counts[w] if self.has(f"{side}_encoder_inverted") else wheel_counts[w]
        no_a, no_b = self.has(f"{side}_encoder_no_a"), self.has(f"{side}_encoder_no_b")
        if no_a and no_b:
            return 0
        phase = count & 3
        if no_a:
            return int(phase in (1, 2))  # the level of B: the decoder sees 00 <-> 01
        if no_b:
            return -int(phase >= 2)  # minus the level of A: the decoder sees 00 <-> 10
        return count
