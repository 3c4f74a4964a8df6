"""The wiring check's diagnosis, from the pulses of each motor output and what the person saw.

Each motor output is pulsed alone, forward and then back, with the PWM ramped up from a low value
until an encoder counts (the dead band), then held a little higher. The counts of both encoder
inputs say which encoder turned and which way; the person watching the wheels (off the ground)
says which wheel turned and which way. From counts alone an inverted motor and an inverted encoder
look the same, and swapped motors look like swapped encoders: the person's eyes tell them apart.

The fixes are the wire changes and, where one exists, the polarity parameter (bit0/bit1 invert
the left/right wheel's counts, bit2/bit3 its motor command, bit4 swaps the motor outputs, bit5 the
encoder inputs; bits 0-3 name wheels and apply after the swaps). `polarity_fix` computes the one
value that fixes everything the pulses showed, whatever the polarity they ran with.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

from uktool.device import pins
from uktool.errors import InputError
from uktool.wire.generated import PARAM_VALUES, PWM_FULL_SCALE

SIDES = ("left", "right")
MIN_COUNTS = 20  # counts a turning wheel's encoder must make over a pulse to show its direction
CROSS_SHARE = 0.2  # the other encoder moving more than this share of the driven one: both moved
FLICKER_SPAN = 2  # an encoder whose count only ever spans this many values makes no progress
# A wheel that starts only above half of full scale: the motor barely reaches its speed range
# (a stiff gearbox, a low supply voltage, a weak driver); the controller has little left to work.
DEADBAND_MAX_PWM = PWM_FULL_SCALE // 2
ENCODER_BIT = {"left": 1, "right": 2}
MOTOR_BIT = {"left": 4, "right": 8}
SWAP_MOTORS_BIT = 16
SWAP_ENCODERS_BIT = 32
DRIVERS = tuple(PARAM_VALUES["driver"])  # l298n, tb6612fng, pwm_dir
SAW_CHOICES = ("left-forward", "left-back", "right-forward", "right-back", "none")


@dataclass(frozen=True)
class BoardPins:
    """Where the wires go on one board (docs/wiring.md)."""

    encoder: dict[str, tuple[str, str]]  # input -> (A pin, B pin)
    motor: dict[str, str]  # output -> its Arduino pins and the driver's terminals


# The wiring check's view of a board's pin map (uktool.device.pins): where each wire goes.
def _wiring_pins(p: pins.BoardPins) -> BoardPins:
    return BoardPins(
        encoder={"left": p.left_encoder, "right": p.right_encoder},
        motor={
            "left": f"{p.left_pwm} PWM, {p.left_in1}/{p.left_in2} IN1/IN2 -> L298N ENA, IN1, "
            "IN2, OUT1/OUT2 (TB6612FNG PWMA, AIN1, AIN2, AO1/AO2)",
            "right": f"{p.right_pwm} PWM, {p.right_in1}/{p.right_in2} IN3/IN4 -> L298N ENB, "
            "IN3, IN4, OUT3/OUT4 (TB6612FNG PWMB, BIN1, BIN2, BO1/BO2)",
        },
    )


UNO_PINS = _wiring_pins(pins.UNO_PINS)
MEGA_PINS = _wiring_pins(pins.MEGA_PINS)


# The pin map of a board by its INFO name (the emulators are wired as an Uno).
def board_pins(board: str) -> BoardPins:
    return MEGA_PINS if board.upper().startswith("MEGA") else UNO_PINS


@dataclass(frozen=True)
class Seen:
    """What the person saw while one motor output was pulsed forward: which wheel, which way."""

    wheel: str | None  # "left", "right", or None: no wheel turned
    forward: bool = True

    @property
    def text(self) -> str:
        """The answer as typed: left-forward, right-back, none."""
        if self.wheel is None:
            return "none"
        return f"{self.wheel}-{'forward' if self.forward else 'back'}"


# Parse one answer (left-forward, left-back, right-forward, right-back, none).
def parse_seen(text: str, source: str, where: str) -> Seen:
    word = text.strip().lower().replace("_", "-").replace("backward", "back")
    if word not in SAW_CHOICES:
        raise InputError(source, where, f"expected one of {', '.join(SAW_CHOICES)}, got {text!r}")
    if word == "none":
        return Seen(None)
    wheel, way = word.split("-")
    return Seen(wheel, way == "forward")


# Parse `--saw left=left-forward,right=right-back` into the answer for each output.
def parse_saw(text: str, source: str = "--saw") -> dict[str, Seen]:
    out: dict[str, Seen] = {}
    for part in (p.strip() for p in text.split(",") if p.strip()):
        output, eq, answer = part.partition("=")
        output = output.strip().lower()
        if not eq or output not in SIDES:
            raise InputError(source, part, "expected OUTPUT=ANSWER with OUTPUT left or right")
        out[output] = parse_seen(answer, source, output)
    missing = [s for s in SIDES if s not in out]
    if missing:
        raise InputError(source, missing[0], "no answer for this motor output")
    return out


@dataclass(frozen=True)
class Pulse:
    """One open-loop pulse of one motor output in one direction, as the encoders counted it."""

    output: str
    sign: int  # +1: forward PWM, -1: back
    start_pwm: int | None  # |PWM| at which an encoder first counted; None: none up to the cap
    run_pwm: int  # |PWM| held after that
    net: tuple[int, int]  # net counts of the left and right encoder inputs over the pulse
    span: tuple[int, int]  # max - min of each input's counts over the pulse


@dataclass(frozen=True)
class OutputTest:
    """One motor output: its forward and back pulses and what the person saw."""

    output: str
    forward: Pulse
    back: Pulse
    seen: Seen


@dataclass(frozen=True)
class Finding:
    """One thing wrong: what, the wire change that fixes it and the parameter fix if any."""

    fault: str  # a stable name for scripts: motors_swapped, left_motor_inverted, ...
    problem: str
    wire_fix: str
    param_fix: str = ""  # "" when no parameter can fix it
    by_polarity: bool = False  # the polarity parameter can fix it

    def lines(self) -> list[str]:
        """The finding as the check prints it."""
        out = [f"{self.fault}: {self.problem}", f"  wires: {self.wire_fix}"]
        if self.param_fix:
            out.append(f"  or in software: {self.param_fix}")
        return out


@dataclass(frozen=True)
class Diagnosis:
    """Everything the check concluded."""

    findings: tuple[Finding, ...]
    polarity_before: int
    polarity_after: int | None  # the value that fixes every polarity finding; None: no such fix
    start_pwm: dict[str, tuple[int | None, int | None]] = field(default_factory=dict)
    # per output: (forward, back) |PWM| at which its wheel started

    @property
    def ok(self) -> bool:
        """True when the wiring is right."""
        return not self.findings


# What an encoder input did over an output's pulses: counts, flicker, weak or still.
def input_kind(test: OutputTest, i: int) -> str:
    span = max(test.forward.span[i], test.back.span[i])
    if abs(test.forward.net[i]) >= MIN_COUNTS:
        return "counts"
    if span == 0:
        return "still"
    return "flicker" if span <= FLICKER_SPAN else "weak"


# The encoder input that followed an output's wheel, or None; raises nothing.
def _counting_input(test: OutputTest) -> int | None:
    counting = [i for i in (0, 1) if input_kind(test, i) == "counts"]
    if len(counting) != 1:
        return None
    return counting[0]


@dataclass
class _Work:
    """The diagnosis being built."""

    tests: dict[str, OutputTest]
    pins: BoardPins
    driver: str
    findings: list[Finding] = field(default_factory=list)
    unfixable: bool = False  # a finding polarity cannot fix (or missing information)

    def add(self, finding: Finding, fixable: bool) -> None:
        """Record a finding."""
        self.findings.append(replace(finding, by_polarity=fixable))
        self.unfixable |= not fixable


# Diagnose the wiring from both outputs' tests; `polarity` is the value the pulses ran with,
# `board` the INFO board name, `driver` the device's driver parameter by name.
def diagnose(
    tests: dict[str, OutputTest], polarity: int, board: str = "UNO", driver: str = "l298n"
) -> Diagnosis:
    work = _Work(tests, board_pins(board), driver)
    moved = _check_outputs(work)
    if moved:
        _check_motors(work)
        _check_encoders(work)
    _check_deadband(work)
    after = None if work.unfixable else polarity_fix(tests, polarity)
    starts = {o: (t.forward.start_pwm, t.back.start_pwm) for o, t in tests.items()}
    return Diagnosis(tuple(work.findings), polarity, after, starts)


# Outputs that turned no wheel; returns False when nothing turned at all.
def _check_outputs(work: _Work) -> bool:
    dead = [o for o in SIDES if work.tests[o].seen.wheel is None]
    for o in dead:
        counted = [i for i in (0, 1) if input_kind(work.tests[o], i) in ("counts", "weak")]
        if counted:
            work.add(
                Finding(
                    f"{o}_output_unseen",
                    f"pulsing the {o} motor output moved the {SIDES[counted[0]]} encoder "
                    f"({work.tests[o].forward.net[counted[0]]:+d} counts) but no wheel was seen "
                    f"to turn",
                    "look again (both wheels off the ground and free?), then run the check again",
                ),
                False,
            )
    if len(dead) == 2 and not work.findings:
        work.add(
            Finding(
                "no_counts",
                "no wheel turned and no encoder counted, up to the PWM cap",
                "check the motor supply (battery charged and switched on, its ground joined to "
                "the Arduino's GND), the driver's enable: L298N ENA/ENB jumpers removed and D9/D10 "
                "wired to them; TB6612FNG STBY wired to D6 and VM powered; and each encoder's "
                "5 V, GND and signal wires",
                f"the device is set for the {work.driver} driver; if yours is another: uktool "
                f"config set driver {'|'.join(d for d in DRIVERS if d != work.driver)}",
            ),
            False,
        )
        return False
    for o in dead:
        if not any(f.fault == f"{o}_output_unseen" for f in work.findings):
            work.add(
                Finding(
                    f"{o}_output_dead",
                    f"the {o} motor output turned no wheel up to the PWM cap",
                    f"check that motor's wires and the driver's channel: "
                    f"{work.pins.motor[o]}, and the motor supply",
                ),
                False,
            )
    return len(dead) < 2


# Motors: which wheel each output turned, and which way.
def _check_motors(work: _Work) -> None:
    wheel = {o: work.tests[o].seen.wheel for o in SIDES}
    live = [o for o in SIDES if wheel[o] is not None]
    if len(live) == 2 and wheel["left"] == wheel["right"]:
        work.add(
            Finding(
                "outputs_share_a_wheel",
                f"both motor outputs turned the {wheel['left']} wheel",
                f"the two motors' cables go to one driver channel: {work.pins.motor['left']}; "
                f"{work.pins.motor['right']}",
            ),
            False,
        )
        return
    if any(wheel[o] != o for o in live):
        work.add(
            Finding(
                "motors_swapped",
                "the left motor output turns the right wheel and the right output the left",
                "swap the two motors' cables between OUT1/OUT2 and OUT3/OUT4 "
                "(TB6612FNG: AO1/AO2 and BO1/BO2)",
                "polarity bit 4 (swap the motor outputs)",
            ),
            True,
        )
    for o in live:
        w = wheel[o]
        assert w is not None
        if not work.tests[o].seen.forward:
            work.add(
                Finding(
                    f"{w}_motor_inverted",
                    f"the {w} wheel turns backwards for a forward command",
                    f"swap that motor's two wires at the driver ({_terminals(o)})",
                    f"polarity bit {MOTOR_BIT[w].bit_length() - 1} (invert the {w} motor)",
                ),
                True,
            )


# The driver terminals of an output.
def _terminals(output: str) -> str:
    return "OUT1/OUT2 or AO1/AO2" if output == "left" else "OUT3/OUT4 or BO1/BO2"


# Encoders: which input followed each turning wheel, which way, or why none did.
def _check_encoders(work: _Work) -> None:
    crossed = 0
    for o in SIDES:
        test = work.tests[o]
        w = test.seen.wheel
        if w is None:
            continue
        i = _counting_input(test)
        if i is None:
            _no_counting_input(work, test, w)
            continue
        crossed += SIDES[i] != w
        other = 1 - i
        if abs(test.forward.net[other]) > CROSS_SHARE * abs(test.forward.net[i]):
            work.add(
                Finding(
                    "both_encoders_moved",
                    f"turning the {w} wheel moved both encoders ({test.forward.net[0]:+d} and "
                    f"{test.forward.net[1]:+d} counts)",
                    "lift both wheels off the ground, and keep the two encoder cables apart",
                ),
                False,
            )
        direction = 1 if test.seen.forward else -1
        if test.forward.net[i] * direction < 0:
            a, b = work.pins.encoder[SIDES[i]]
            work.add(
                Finding(
                    f"{w}_encoder_inverted",
                    f"the {w} wheel's encoder counts down when the wheel turns forward",
                    f"swap its A and B wires ({a} and {b})",
                    f"polarity bit {ENCODER_BIT[w].bit_length() - 1} (invert the {w} counts)",
                ),
                True,
            )
    if crossed:
        left, right = work.pins.encoder["left"], work.pins.encoder["right"]
        work.add(
            Finding(
                "encoders_swapped",
                "the left wheel's encoder is read on the right inputs and the right one's on the "
                "left",
                f"swap the encoder cables: left A/B to {left[0]}/{left[1]}, right A/B to "
                f"{right[0]}/{right[1]}",
                "polarity bit 5 (swap the encoder inputs)",
            ),
            True,
        )


# A wheel turned but no single encoder followed it: a missing channel, a weak or dead encoder.
def _no_counting_input(work: _Work, test: OutputTest, wheel: str) -> None:
    kinds = [input_kind(test, i) for i in (0, 1)]
    if "flicker" in kinds:
        i = kinds.index("flicker")
        a, b = work.pins.encoder[SIDES[i]]
        work.add(
            Finding(
                f"{wheel}_encoder_channel_missing",
                f"while the {wheel} wheel turned, the encoder on the {SIDES[i]} inputs only "
                f"flickered between two counts: one of its channels, A ({a}) or B ({b}), stays "
                f"at one level (a single channel counts +1 and -1 in turn, so the counts cannot "
                f"say which)",
                f"check both signal wires from that encoder to {a} and {b}; turning the wheel "
                f"slowly by hand, the pin whose voltage never changes is the broken one",
            ),
            False,
        )
    elif kinds.count("counts") == 2:
        work.add(
            Finding(
                "both_encoders_moved",
                f"turning the {wheel} wheel moved both encoders",
                "lift both wheels off the ground, and keep the two encoder cables apart",
            ),
            False,
        )
    elif "weak" in kinds:
        i = kinds.index("weak")
        work.add(
            Finding(
                f"{wheel}_encoder_weak",
                f"while the {wheel} wheel turned, the encoder on the {SIDES[i]} inputs made only "
                f"{test.forward.net[i]:+d} counts",
                "check its signal wires for a loose contact and the counts_per_rev setting",
            ),
            False,
        )
    else:
        pins = " and ".join(f"{a}/{b}" for a, b in work.pins.encoder.values())
        work.add(
            Finding(
                f"{wheel}_encoder_silent",
                f"the {wheel} wheel turned but no encoder counted",
                f"check that encoder's 5 V and GND, and its A/B signal wires ({pins})",
            ),
            False,
        )


# A dead band above DEADBAND_MAX_PWM on any output.
def _check_deadband(work: _Work) -> None:
    for o in SIDES:
        test = work.tests[o]
        starts = [p.start_pwm for p in (test.forward, test.back) if p.start_pwm is not None]
        if test.seen.wheel is None or not starts or max(starts) <= DEADBAND_MAX_PWM:
            continue
        share = 100.0 * max(starts) / PWM_FULL_SCALE
        work.add(
            Finding(
                f"{o}_deadband_large",
                f"the wheel on the {o} output starts only at PWM {max(starts)} of "
                f"{PWM_FULL_SCALE} ({share:.0f} % of full scale; above "
                f"{100 * DEADBAND_MAX_PWM // PWM_FULL_SCALE} % leaves the controller little range)",
                "look for a stiff gearbox or a rubbing wheel, and measure the motor supply "
                "under load (a low battery, or an L298N's ~2 V drop on a 6 V motor)",
            ),
            False,
        )


# The polarity value that fixes the motor and encoder mapping the pulses showed (pulses run with
# `polarity`); unchanged unless the tests show every output's wheel and every wheel's encoder.
def polarity_fix(tests: dict[str, OutputTest], polarity: int) -> int:
    new = polarity & (SWAP_MOTORS_BIT | SWAP_ENCODERS_BIT)
    for o in SIDES:
        t = tests[o]
        w, i = t.seen.wheel, _counting_input(t)
        if w is None or i is None:
            return polarity
        if o == "left":  # one output's wheel and one wheel's input decide both swaps
            new ^= SWAP_MOTORS_BIT if w != o else 0
            new ^= SWAP_ENCODERS_BIT if SIDES[i] != w else 0
        # wheel w keeps the inversion of the command that drove it, times the way it turned
        if bool(polarity & MOTOR_BIT[o]) != (not t.seen.forward):
            new |= MOTOR_BIT[w]
        counted_down = t.forward.net[i] * (1 if t.seen.forward else -1) < 0
        if bool(polarity & ENCODER_BIT[SIDES[i]]) != counted_down:
            new |= ENCODER_BIT[w]
    return new


# One input's counts over a pulse as text: the net count, or how it flickered. Two adjacent
# values (a single channel's +1/-1) are shown as such: where between them the pulse ended is
# chance (the wheel's phase when it stopped), so the net count would say nothing.
def _counts_text(side: str, net: int, span: int) -> str:
    if span == 1:
        return f"{side} ±1 (flickered over 2 values)"
    if span > abs(net):
        return f"{side} {net:+d} (flickered over {span + 1} values)"
    return f"{side} {net:+d}"


# A pulse's figures as text: the start PWM and the counts of both inputs.
def _pulse_text(p: Pulse) -> str:
    start = "nothing counted up to the cap" if p.start_pwm is None else f"starts at {p.start_pwm}"
    counts = [_counts_text(*c) for c in zip(SIDES, p.net, p.span, strict=True)]
    return f"{start}, counts {' '.join(counts)}"


# The check's report as lines: each output's pulses, then the findings and the fix.
def report_lines(d: Diagnosis, tests: dict[str, OutputTest]) -> list[str]:
    lines = []
    for o in SIDES:
        if o in tests:
            t = tests[o]
            lines.append(
                f"{o} output: seen {t.seen.text}; forward {_pulse_text(t.forward)}; "
                f"back {_pulse_text(t.back)}"
            )
    if d.ok:
        starts = [s for pair in d.start_pwm.values() for s in pair if s is not None]
        share = 100.0 * max(starts) / PWM_FULL_SCALE if starts else 0.0
        lines.append(f"wiring OK (the wheels start by PWM {max(starts, default=0)}: {share:.1f} %)")
        return lines
    for f in d.findings:
        lines.extend(f.lines())
    if d.polarity_after is not None and d.polarity_after != d.polarity_before:
        lines.append(
            f"polarity fix: {d.polarity_before} -> {d.polarity_after} "
            f"(uktool check --fix, or uktool config set polarity {d.polarity_after})"
        )
    elif any(f.by_polarity for f in d.findings):
        lines.append("fix the wiring faults without a software fix first, then check again")
    return lines


# A diagnosis (and its pulses) as a JSON-ready document.
def diagnosis_document(d: Diagnosis, tests: dict[str, OutputTest]) -> dict[str, object]:
    return {
        "wiring_ok": d.ok,
        "polarity_before": d.polarity_before,
        "polarity_after": d.polarity_after,
        "start_pwm": {o: list(pair) for o, pair in d.start_pwm.items()},
        "findings": [asdict(f) for f in d.findings],
        "outputs": {
            o: {
                "seen": t.seen.text,
                **{
                    name: {
                        "start_pwm": p.start_pwm,
                        "run_pwm": p.run_pwm,
                        "counts": list(p.net),
                        "span": list(p.span),
                    }
                    for name, p in (("forward", t.forward), ("back", t.back))
                },
            }
            for o, t in tests.items()
        },
    }
