"""Encoder and motor direction from the direction run (the left motor alone, then the right).

Counts must increase when a wheel drives the robot forward (docs/architecture.md). From the
counts alone a reversed motor and a reversed encoder look the same (the count goes down), so the
person watching the wheels on blocks says which way each wheel turned; the polarity parameter's
bits then fix either in software (bit0/bit1 invert the left/right encoder, bit2/bit3 the left/
right motor), or the wires are swapped as the advice says.
"""

from __future__ import annotations

from dataclasses import dataclass

from uktool.calibrate.wiring import CROSS_SHARE, ENCODER_BIT, MIN_COUNTS, MOTOR_BIT, UNO_PINS

# The thresholds, bits and pins are the wiring check's (wiring.py), which generalises this to
# swapped motors and encoders, missing channels and dead outputs.
MOTOR_PINS = {
    "left": "OUT1/OUT2 (L298N) or AO1/AO2 (TB6612FNG)",
    "right": "OUT3/OUT4 (L298N) or BO1/BO2 (TB6612FNG)",
}
ENCODER_PINS = {s: "{} (A) and {} (B)".format(*UNO_PINS.encoder[s]) for s in ("left", "right")}


class WiringError(ValueError):
    """A fault polarity cannot fix: a wheel that does not count, or wheels swapped."""


@dataclass(frozen=True)
class WheelDirection:
    """What the direction run showed for one wheel."""

    wheel: str
    counts: int  # counts of this wheel's encoder while its motor was driven forward
    other_counts: int  # counts of the other encoder meanwhile
    motor_forward: bool  # the person saw the wheel turn forward
    encoder_ok: bool  # counts went up for a forward turn (after the motor's direction)

    @property
    def ok(self) -> bool:
        """True when nothing needs fixing."""
        return self.motor_forward and self.encoder_ok


# Check one wheel's run; raises WiringError when polarity cannot fix what was seen.
def check_wheel(
    wheel: str, counts: int, other_counts: int, motor_forward: bool, pwm: int
) -> WheelDirection:
    other = "right" if wheel == "left" else "left"
    if abs(counts) < MIN_COUNTS:
        if abs(other_counts) >= MIN_COUNTS:
            raise WiringError(
                f"driving the {wheel} motor moved the {other} encoder ({other_counts} counts) "
                f"and not the {wheel} one: the encoder cables ({ENCODER_PINS['left']} vs "
                f"{ENCODER_PINS['right']}) or the motor outputs are swapped between the sides"
            )
        raise WiringError(
            f"the {wheel} encoder counted {counts} while its motor was driven at PWM {pwm}: "
            f"check the motor supply and the H-bridge, the encoder's 5 V and GND, and its "
            f"signal wires on {ENCODER_PINS[wheel]}"
        )
    if abs(other_counts) > CROSS_SHARE * abs(counts):
        raise WiringError(
            f"driving the {wheel} motor also moved the {other} encoder ({other_counts} counts "
            f"vs {counts}): is the robot on blocks, and are the encoder cables separate?"
        )
    moved = 1 if motor_forward else -1
    return WheelDirection(wheel, counts, other_counts, motor_forward, counts * moved > 0)


# The polarity value that fixes what was seen, starting from the value the run used.
def fixed_polarity(polarity: int, wheels: list[WheelDirection]) -> int:
    for w in wheels:
        if not w.motor_forward:
            polarity ^= MOTOR_BIT[w.wheel]
        if not w.encoder_ok:
            polarity ^= ENCODER_BIT[w.wheel]
    return polarity


# One line of advice per wheel: what is wrong and the two ways to fix it.
def advice(w: WheelDirection) -> str:
    if w.ok:
        return f"{w.wheel}: motor and encoder turn the right way ({w.counts:+d} counts forward)"
    parts = []
    if not w.motor_forward:
        parts.append(
            f"the motor turns backwards: swap its two wires at {MOTOR_PINS[w.wheel]}, "
            f"or set polarity bit {MOTOR_BIT[w.wheel].bit_length() - 1}"
        )
    if not w.encoder_ok:
        parts.append(
            f"the encoder counts backwards: swap its A and B wires "
            f"({ENCODER_PINS[w.wheel]}), or set polarity bit "
            f"{ENCODER_BIT[w.wheel].bit_length() - 1}"
        )
    return f"{w.wheel}: " + "; ".join(parts)
