"""Which Arduino pins drive the motors, per board and per `driver` parameter value.

The firmware's pin map is firmware/src/hal/avr/board_config.h (drawn in docs/wiring.md); this is
the same map for people, so `uktool status` can say what to wire where. Pure data, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

from uktool.wire import generated as g


@dataclass(frozen=True)
class BoardPins:
    """The motor and encoder pins of one board (Arduino names)."""

    left_pwm: str
    left_in1: str
    left_in2: str
    right_pwm: str
    right_in1: str
    right_in2: str
    left_encoder: tuple[str, str]  # (A, B)
    right_encoder: tuple[str, str]
    stby: str = "D6"


UNO_PINS = BoardPins("D9", "D8", "D7", "D10", "D11", "D12", ("D2", "D4"), ("D3", "D5"))
MEGA_PINS = BoardPins("D11", "D8", "D7", "D12", "D9", "D10", ("A8", "A10"), ("A9", "A11"))
# INFO.board -> pins; the emulators model an Uno (simavr runs the ATmega328P image).
BOARD_PINS = {
    g.Board.UNO: UNO_PINS,
    g.Board.NANO: UNO_PINS,
    g.Board.SIMAVR: UNO_PINS,
    g.Board.EMULATOR: UNO_PINS,
    g.Board.MEGA2560: MEGA_PINS,
}
DRIVER_NAMES = {v: n for n, v in g.PARAM_VALUES["driver"].items()}


# One line per wheel and one for STBY: what each pin means for this driver on this board.
def pin_lines(board: int, driver: int) -> list[str]:
    p = BOARD_PINS.get(g.Board(board)) if board in set(g.Board) else None
    if p is None:
        return [f"no pin map for board {board}"]
    name = DRIVER_NAMES.get(driver)
    if name == "pwm_dir":
        return [
            f"left  PWM {p.left_pwm}, DIR {p.left_in1} ({p.left_in2} held low)",
            f"right PWM {p.right_pwm}, DIR {p.right_in1} ({p.right_in2} held low)",
            f"{p.stby} high while the motors are enabled",
        ]
    if name == "tb6612fng":
        return [
            f"left  PWMA {p.left_pwm}, AIN1 {p.left_in1}, AIN2 {p.left_in2}",
            f"right PWMB {p.right_pwm}, BIN1 {p.right_in1}, BIN2 {p.right_in2}",
            f"STBY {p.stby}, high while the motors are enabled",
        ]
    if name == "l298n":
        return [
            f"left  ENA {p.left_pwm}, IN1 {p.left_in1}, IN2 {p.left_in2}",
            f"right ENB {p.right_pwm}, IN3 {p.right_in1}, IN4 {p.right_in2}",
            f"{p.stby} high while the motors are enabled (unconnected on an L298N)",
        ]
    return [f"unknown driver {driver}"]
