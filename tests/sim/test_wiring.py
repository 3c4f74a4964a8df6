"""Wiring faults of the plants (uktool.sim.wiring, firmware/sim/board.c): the Python twin's model,
and the simavr harness driving the real pins of its test firmware's x4 decoder the same way."""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import pytest
import serial

from uktool.errors import InputError
from uktool.sim import avr
from uktool.sim.body import Body
from uktool.sim.options import parse_url
from uktool.sim.plant import PlantParams
from uktool.sim.wiring import WIRING_FAULTS, Wiring, parse_wiring


def test_wiring_option_parses_and_refuses_unknown_names():
    opts = parse_url("emu://?wiring=left_encoder_no_a,motors_swapped")
    assert opts.plant.wiring == ("motors_swapped", "left_encoder_no_a")
    assert opts.plant.harness_args()[-2:] == ["--wiring", "motors_swapped,left_encoder_no_a"]
    with pytest.raises(InputError) as err:
        parse_url("emu://?wiring=motors_crossed")
    assert "wiring" in str(err.value) and "motors_crossed" in str(err.value)
    assert parse_wiring("x", "wiring", "") == ()


def test_missing_channel_toggles_between_two_adjacent_counts():
    # forward through two whole cycles: the decoder sees one channel only
    no_a, no_b = Wiring(("left_encoder_no_a",)), Wiring(("left_encoder_no_b",))
    seen_a = [no_a.input_counts((c, 0), 0) for c in range(9)]
    seen_b = [no_b.input_counts((c, 0), 0) for c in range(9)]
    assert seen_a == [0, 1, 1, 0, 0, 1, 1, 0, 0]  # B alone: +1 on its rise, -1 on its fall
    assert seen_b == [0, 0, -1, -1, 0, 0, -1, -1, 0]  # A alone: -1 on its rise
    backwards = [no_a.input_counts((-c, 0), 0) for c in range(5)]
    assert set(backwards) == {0, 1}  # no progress either way


def test_python_body_applies_each_fault_to_motors_and_encoders():
    params = PlantParams()
    for fault in WIRING_FAULTS:
        body = Body(replace(params, wiring=(fault,)), fine=False, physics=None)
        body.advance((0.4, 0.0), 0.3)  # the left output alone, 0.3 s
        wheels = (body.wheel_counts(0), body.wheel_counts(1))
        inputs = (body.counts(0), body.counts(1))
        turned = 1 if fault == "motors_swapped" else 0
        if fault == "no_motor_power":
            assert wheels == (0, 0)
            continue
        assert abs(wheels[turned]) > 300 and wheels[1 - turned] == 0
        sign = -1 if fault == "left_motor_inverted" else 1
        assert wheels[turned] * sign > 0
        assert inputs == tuple(Wiring((fault,)).input_counts(wheels, i) for i in (0, 1))


# Faults grouped so that every one is on some harness run (the right wheel driven backwards).
HARNESS_GROUPS = [
    ("motors_swapped", "left_encoder_inverted", "right_encoder_no_a"),
    ("encoders_swapped", "left_motor_inverted", "right_encoder_no_b"),
    ("right_motor_inverted", "right_encoder_inverted", "left_encoder_no_a"),
    ("left_encoder_no_b",),
    ("no_motor_power",),
]


@pytest.mark.avr
@pytest.mark.parametrize("faults", HARNESS_GROUPS, ids=lambda g: "+".join(g))
def test_harness_pins_follow_the_python_wiring_model(tmp_path: Path, faults):
    why = avr.tools_missing()
    if why:
        pytest.skip(why)
    avr.build()
    plant = replace(PlantParams(), wiring=faults)
    robot = avr.AvrRobot(avr.TEST_FIRMWARE, plant=plant, truth_path=tmp_path / "truth.csv")
    with robot as r, serial.serial_for_url(r.url, timeout=5) as port:
        for line in ("pwm 500 -300", "pwm 0 0"):
            port.write(line.encode() + b"\n")
            assert port.readline().strip() == b"ok"
            time.sleep(0.3)  # friction stops the wheels in < 0.3 s simulated
        port.write(b"cnt\n")
        firmware = tuple(int(v) for v in port.readline().split())
        r.stop()
    last = r.truth().last()
    wheels = (int(last["counts_left"]), int(last["counts_right"]))
    want = tuple(Wiring(faults).input_counts(wheels, i) for i in (0, 1))
    assert firmware == want, (faults, wheels, firmware, want)
    if "no_motor_power" in faults:
        assert wheels == (0, 0)
    else:
        swapped = "motors_swapped" in faults
        assert abs(wheels[0]) > 200 and abs(wheels[1]) > 200
        left_out_wheel = 1 if swapped else 0  # the wheel the +500 output drives
        inverted = f"{('left', 'right')[left_out_wheel]}_motor_inverted" in faults
        assert (wheels[left_out_wheel] > 0) != inverted


def test_faults_apply_on_a_world_s_mujoco_plant_too():
    pytest.importorskip("mujoco")
    from uktool.sim.body import make_body

    world = Path(__file__).resolve().parents[2] / "examples" / "worlds" / "nominal-circle.yaml"
    body = make_body(
        parse_url(f"emu://?world={world}&wiring=motors_swapped,right_encoder_inverted")
    )
    body.advance((0.4, 0.0), 0.3)  # the left output alone: the right wheel turns
    wheels = (body.wheel_counts(0), body.wheel_counts(1))
    assert abs(wheels[0]) < 5 and wheels[1] > 300
    assert body.counts(1) == -wheels[1]  # its encoder, A and B swapped
    body.close()


def test_a_drive_with_the_encoder_swap_bit_counts_from_zero():
    # the emulator latched the counts a DRIVE starts from unswapped, and every tick's swapped:
    # with the wheels at different counts the first tick jumped by their difference
    from uktool.device.session import Device
    from uktool.wire import generated as g

    with Device.open("emu://swap?realtime=0&state=none") as dev:
        dev.param_set("polarity", 32)
        for pwm in (400, 0):
            dev.drive(g.DriveMode.PWM, pwm, 0, 1000)
            frames = []
            for msg in dev.messages():
                if isinstance(msg, g.Telemetry):
                    frames.append(msg)
                if len(frames) == 30:
                    break
            dev.stop()
            dev.link.poll(0.5)  # the wheel coasts to rest (friction stops it in < 0.3 s)
            dev.link.take_async()
        first = frames[0]
        assert (first.left_meas_counts, first.right_meas_counts) == (0, 0), first
