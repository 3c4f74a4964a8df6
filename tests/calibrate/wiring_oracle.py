"""The test's oracle for the wiring check: what a person watching the wheels sees, and what the
encoders count, for injected wiring faults (uktool.sim.wiring) under a polarity value applied
as the firmware applies it (swaps first, then bits 0-3 per wheel)."""

from __future__ import annotations

from uktool.calibrate.wiring import (
    ENCODER_BIT,
    MOTOR_BIT,
    SIDES,
    SWAP_ENCODERS_BIT,
    SWAP_MOTORS_BIT,
    OutputTest,
    Pulse,
    parse_seen,
)
from uktool.sim.wiring import Wiring

TURN_COUNTS = 150  # how far the synthetic pulses turn a wheel

# The finding `uktool check` must report for each injected fault (test_wiring_diagnosis.py has
# the pure version of the same table, with whether polarity fixes it).
FINDING = {
    "motors_swapped": "motors_swapped",
    "encoders_swapped": "encoders_swapped",
    "left_motor_inverted": "left_motor_inverted",
    "right_motor_inverted": "right_motor_inverted",
    "left_encoder_inverted": "left_encoder_inverted",
    "right_encoder_inverted": "right_encoder_inverted",
    "left_encoder_no_a": "left_encoder_channel_missing",
    "left_encoder_no_b": "left_encoder_channel_missing",
    "right_encoder_no_a": "right_encoder_channel_missing",
    "right_encoder_no_b": "right_encoder_channel_missing",
    "no_motor_power": "no_counts",
}


# What the person sees when `output`'s command is driven forward: "left-forward", ..., "none".
def person_sees(faults: tuple[str, ...], polarity: int, output: str) -> str:
    wiring = Wiring(faults)
    sign = -1.0 if polarity & MOTOR_BIT[output] else 1.0
    channel = SIDES.index(output) ^ (1 if polarity & SWAP_MOTORS_BIT else 0)
    out = [0.0, 0.0]
    out[channel] = 0.5 * sign
    duty = wiring.wheel_duty((out[0], out[1]))
    turning = [w for w in (0, 1) if duty[w] != 0.0]
    if not turning:
        return "none"
    w = turning[0]
    return f"{SIDES[w]}-{'forward' if duty[w] > 0 else 'back'}"


# The --saw text for both outputs.
def saw_text(faults: tuple[str, ...], polarity: int) -> str:
    return ",".join(f"{o}={person_sees(faults, polarity, o)}" for o in SIDES)


# TELEMETRY's counts of both wheels for the wheels' true counts.
def telemetry_counts(
    faults: tuple[str, ...], polarity: int, wheel_counts: tuple[int, int]
) -> tuple[int, int]:
    wiring = Wiring(faults)
    out = []
    for j, side in enumerate(SIDES):
        c = wiring.input_counts(wheel_counts, j ^ (1 if polarity & SWAP_ENCODERS_BIT else 0))
        out.append(-c if polarity & ENCODER_BIT[side] else c)
    return out[0], out[1]


# A synthetic pulse: the driven wheel turns TURN_COUNTS the way it goes, from `start` counts.
def synthetic_pulse(
    faults: tuple[str, ...], polarity: int, output: str, sign: int, start: tuple[int, int]
) -> Pulse:
    seen = parse_seen(person_sees(faults, polarity, output), "oracle", output)
    path = [start]
    if seen.wheel is not None:
        w = SIDES.index(seen.wheel)
        step = sign * (1 if seen.forward else -1)
        for _ in range(TURN_COUNTS):
            c = list(path[-1])
            c[w] += step
            path.append((c[0], c[1]))
    base = telemetry_counts(faults, polarity, start)
    seq = [telemetry_counts(faults, polarity, p) for p in path]
    rel = [(a - base[0], b - base[1]) for a, b in seq]
    moved = any(r != (0, 0) for r in rel)
    net = rel[-1]
    span = tuple(max(r[i] for r in rel) - min(r[i] for r in rel) for i in (0, 1))
    return Pulse(output, sign, 80 if moved else None, 176 if moved else 0, net, (span[0], span[1]))


# Both outputs' synthetic tests as the check would record them.
def synthetic_tests(faults: tuple[str, ...], polarity: int) -> dict[str, OutputTest]:
    tests = {}
    for k, o in enumerate(SIDES):
        start = (37 + k, 102 - k)  # wheels rest at some phase, not at 0
        fwd = synthetic_pulse(faults, polarity, o, 1, start)
        back = synthetic_pulse(faults, polarity, o, -1, start)
        seen = parse_seen(person_sees(faults, polarity, o), "oracle", o)
        tests[o] = OutputTest(o, fwd, back, seen)
    return tests


# The polarity bit that fixes each fixable fault, from the parameter's definition (bits 0-3 name
# wheels, 4 and 5 swap the outputs and the inputs): the value a correct check must propose.
FIX_BITS = {
    "left_encoder_inverted": 1,
    "right_encoder_inverted": 2,
    "left_motor_inverted": 4,
    "right_motor_inverted": 8,
    "motors_swapped": 16,
    "encoders_swapped": 32,
}


# The polarity value that makes a robot with these faults behave as one wired right.
def right_polarity(faults: tuple[str, ...]) -> int:
    return sum(FIX_BITS.get(f, 0) for f in set(faults))
