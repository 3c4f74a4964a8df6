"""`uktool config` against both emulated robots: names and units, backup and restore."""

from __future__ import annotations

import contextlib
import io
import json

import pytest

from uktool.cli import main
from uktool.wire import generated as g


# Run `uktool ARGS...` in this process: (exit status, stdout, stderr).
def uktool(*args: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    rc = 0
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main(list(args))
        except SystemExit as exc:
            rc = int(exc.code or 0)
    return rc, out.getvalue(), err.getvalue()


# Every parameter's raw value, as `config list --json` gives it.
def raw_params(url: str) -> dict[str, int]:
    rc, out, err = uktool("config", "list", "--port", url, "--json")
    assert rc == 0, err
    return {n: e["raw"] for n, e in json.loads(out).items()}


def test_get_and_set_speak_real_units(robot_factory):
    with robot_factory() as robot:
        rc, out, err = uktool("config", "set", "kp", "12.25", "--port", robot.url)
        assert rc == 0 and out.strip() == "kp = 12.25 PWM per (count/tick)", err
        assert raw_params(robot.url)["kp"] == 802816  # 12.25 * 65536 on the wire
        rc, out, _ = uktool("config", "get", "stop_ramp", "--port", robot.url)
        assert out.strip() == "stop_ramp = 0.5 counts/tick per tick"
        rc, out, _ = uktool("config", "set", "deadband_right", "64", "--port", robot.url)
        assert out.strip() == "deadband_right = 64 PWM"
        rc, out, _ = uktool("config", "list", "--port", robot.url)
        assert "kp" in out and "range [0, 256] PWM per (count/tick)" in out


@pytest.mark.parametrize(
    "args, message",
    [
        (
            ("set", "kp", "300"),
            "command line: kp: must be in [0, 256] PWM per (count/tick), got 300",
        ),
        (("set", "polarity", "1.5"), "polarity: must be a whole number of bits, got 1.5"),
        (("set", "kp", "fast"), "kp: expected a number in PWM per (count/tick), got 'fast'"),
        (("get", "speed"), "speed: unknown device parameter (known: kp, ki, kx"),
    ],
)
def test_bad_values_are_one_line_errors_and_change_nothing(args, message):
    rc, _out, err = uktool("config", *args, "--port", "emu://cfg-bad?realtime=0&state=none")
    assert rc == 2 and message in err and len(err.strip().splitlines()) == 1, err


def test_backup_and_restore_round_trip(robot_factory, tmp_path):
    backup = tmp_path / "params.json"
    with robot_factory() as robot:
        uktool("config", "set", "kp", "3.5", "--port", robot.url)
        before = raw_params(robot.url)
        rc, out, err = uktool("config", "backup", str(backup), "--port", robot.url)
        assert rc == 0, err
        doc = json.loads(backup.read_text())
        assert doc["schema_hash"] == f"0x{g.SCHEMA_HASH:08X}" and doc["firmware"]
        assert doc["params"]["kp"]["value"] == 3.5
        for name, value in (("kp", "20"), ("deadband_left", "5"), ("stall_time_ms", "0")):
            uktool("config", "set", name, value, "--port", robot.url)
        assert raw_params(robot.url) != before
        rc, out, err = uktool("config", "restore", str(backup), "--port", robot.url)
        assert rc == 0, err
        assert "3 changed: kp, deadband_left, stall_time_ms" in out
        assert raw_params(robot.url) == before


def test_restore_refuses_another_schema_and_any_bad_value_before_writing(robot_factory, tmp_path):
    with robot_factory() as robot:
        good = tmp_path / "good.json"
        uktool("config", "backup", str(good), "--port", robot.url)
        before = raw_params(robot.url)
        doc = json.loads(good.read_text())
        other = dict(doc, schema_hash="0x0BADF00D")
        (tmp_path / "other.json").write_text(json.dumps(other))
        rc, _, err = uktool("config", "restore", str(tmp_path / "other.json"), "--port", robot.url)
        assert rc == 2 and "0x0BADF00D" in err and f"0x{g.SCHEMA_HASH:08X}" in err, err
        doc["params"]["kp"]["raw"] = 1  # would change kp, but a later value is out of range
        doc["params"]["polarity"]["raw"] = 99
        (tmp_path / "bad.json").write_text(json.dumps(doc))
        rc, _, err = uktool("config", "restore", str(tmp_path / "bad.json"), "--port", robot.url)
        assert rc == 2 and "bad.json: params.polarity.raw: must be in [0, 63], got 99" in err
        assert raw_params(robot.url) == before  # nothing was written


# `upload` names the parameters it sets as `config` does: real value and unit, raw in brackets.
def test_upload_prints_the_parameters_it_sets_in_real_units(tmp_path):
    from tests.examples import EXAMPLES

    mission = tmp_path / "gains.yaml"
    mission.write_text(
        (EXAMPLES / "circle.yaml").read_text() + "\ncontroller:\n  kp: 19.65\n  deadband_left: 63\n"
    )
    url = "emu://up-units?realtime=0&state=none"
    rc, out, err = uktool("upload", str(mission), "--port", url)
    assert rc == 0, err
    assert "set kp = 19.65 PWM per (count/tick) [raw 1287782]" in out.splitlines()
    assert "set deadband_left = 63 PWM" in out.splitlines()
    rc, out, err = uktool("upload", str(mission), "--port", url, "--json", "--force")
    assert rc == 0, err
    kp = json.loads(out)["params_set"]["kp"]  # state=none: a fresh device, so set again
    assert kp == {"value": pytest.approx(19.65, abs=1 / 65536), "raw": 1287782, "unit": kp["unit"]}


# `config set baud` says when the new rate applies and how to reach the device then.
def test_setting_baud_says_it_takes_effect_after_a_reset(tmp_path):
    url = f"emu://baud?realtime=0&state={tmp_path / 'emu.json'}"
    rc, out, err = uktool("config", "set", "baud", "9600", "--port", url)
    assert rc == 0, err
    first, note = out.strip().splitlines()
    assert first == "baud = 9600 bit/s"
    assert "after the device's next reset" in note and "--baud 9600" in note
    rc, out, _ = uktool("config", "get", "baud", "--port", url, "--baud", "9600")
    assert out.strip() == "baud = 9600 bit/s"
    rc, out, _ = uktool("config", "set", "baud", "9600", "--port", url, "--baud", "9600")
    assert out.strip() == "baud = 9600 bit/s"  # already the line's rate: nothing more to say
    rc, _, err = uktool("config", "set", "baud", "4800", "--port", url)
    assert rc == 2 and "baud: must be in [9600, 115200] bit/s, got 4800" in err


def test_driver_by_name_and_status_shows_its_pins(robot_factory):
    with robot_factory() as robot:
        rc, out, err = uktool("config", "set", "driver", "tb6612fng", "--port", robot.url)
        assert rc == 0 and out.strip() == "driver = tb6612fng (1)", err
        assert raw_params(robot.url)["driver"] == g.PARAM_VALUES["driver"]["tb6612fng"]
        rc, out, _ = uktool("config", "list", "--port", robot.url)
        assert "tb6612fng" in out and "one of l298n (0), tb6612fng (1), pwm_dir (2)" in out
        rc, out, err = uktool("status", "--port", robot.url)
        assert rc == 0, err
        assert (
            "  driver tb6612fng, pins (docs/wiring.md):\n    left  PWMA D9, AIN1 D8, AIN2 D7\n"
            in out
        )
        assert "\n    STBY D6, high while the motors are enabled\n" in out
        uktool("config", "set", "driver", "2", "--port", robot.url)
        rc, out, _ = uktool("status", "--port", robot.url, "--json")
        doc = json.loads(out)
        assert doc["driver"] == "pwm_dir" and doc["pins"][0] == "left  PWM D9, DIR D8 (D7 held low)"
        rc, _out, err = uktool("config", "set", "driver", "drv8833", "--port", robot.url)
        assert rc == 2
        assert "driver: expected one of l298n, tb6612fng, pwm_dir, got 'drv8833'" in err
        assert raw_params(robot.url)["driver"] == 2  # refused: unchanged


def test_baud_takes_effect_after_a_reset_and_the_host_follows_with_baud(tmp_path):
    from uktool.device.session import Device

    url = f"emu://baud?realtime=0&state={tmp_path / 'baud.json'}"
    with Device.open(url) as dev:
        assert dev.param_set("baud", 9600) == 9600
        line = dev.stream.device.to_host
        assert line.char_us == pytest.approx(10e6 / 115200)  # not before the reset
        dev.stream.reset_device()
        assert line.char_us == pytest.approx(10e6 / 9600)  # 1.04 ms a byte from now on
    rc, out, err = uktool("status", "--port", url, "--baud", "9600")
    assert rc == 0 and "state IDLE" in out, err
    rc, _out, err = uktool("status", "--port", url, "--baud", "300")
    assert rc == 2 and "'--baud': 300 is not in the range 9600<=x<=115200" in err
