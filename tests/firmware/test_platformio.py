"""platformio.ini parses, names the three boards and a native env, points into firmware/ and uses
the Makefile's compiler flags (PlatformIO cannot fetch its toolchains here, so the file is checked
by reading it)."""

from __future__ import annotations

import configparser
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FIRMWARE = ROOT / "firmware"


@pytest.fixture(scope="module")
def ini() -> configparser.ConfigParser:
    """The parsed platformio.ini."""
    cp = configparser.ConfigParser(inline_comment_prefixes=(";",))
    cp.read(ROOT / "platformio.ini")
    return cp


# The value of `key` in an env section, following PlatformIO's `extends`.
def env_value(cp: configparser.ConfigParser, section: str, key: str) -> str:
    while section:
        if cp.has_option(section, key):
            return cp.get(section, key)
        section = cp.get(section, "extends", fallback="")
    return ""


def test_envs_and_boards(ini):
    assert ini.get("platformio", "src_dir") == "firmware"
    boards = {
        "env:uno": "uno",
        "env:nanoatmega328new": "nanoatmega328new",  # PlatformIO's new-bootloader Nano
        "env:nanoatmega328": "nanoatmega328",  # PlatformIO's old-bootloader Nano
        "env:megaatmega2560": "megaatmega2560",
    }
    for section, board in boards.items():
        assert ini.has_section(section), section
        assert env_value(ini, section, "board") == board
        assert env_value(ini, section, "platform") == "atmelavr"
        assert env_value(ini, section, "framework") == "arduino"
    assert env_value(ini, "env:native", "platform") == "native"


def test_sources_named_exist(ini):
    src_dir = ROOT / ini.get("platformio", "src_dir")
    assert (src_dir / "firmware.ino").is_file()
    for section in ("env:uno", "env:native"):
        for entry in re.findall(r"\+<([^>]+)>", env_value(ini, section, "build_src_filter")):
            assert (src_dir / entry).exists(), f"{section}: {entry}"
    avr_filter = env_value(ini, "env:uno", "build_src_filter")
    assert "+<firmware.ino>" in avr_filter and "+<src/>" in avr_filter
    assert "-<src/hal/native/>" in avr_filter
    for section in ("env:uno", "env:native"):
        for inc in re.findall(r"-I(\S+)", env_value(ini, section, "build_flags")):
            if "build/gen" not in inc:
                assert (ROOT / inc).is_dir(), f"{section}: include {inc}"


def test_flags_match_the_makefile(ini):
    makefile = (FIRMWARE / "Makefile").read_text()
    avr_flags = env_value(ini, "env:uno", "build_flags").split()
    for flag in (
        "-fno-exceptions",
        "-fno-threadsafe-statics",
        "-fno-rtti",
        "-ffunction-sections",
        "-fdata-sections",
        "-mcall-prologues",
        "-mrelax",
    ):
        assert flag in avr_flags, flag
        assert flag in makefile, flag
    native_flags = env_value(ini, "env:native", "build_flags").split()
    for flag in ("-std=c++11", "-Wall", "-Wextra", "-Werror", "-fsanitize=address,undefined"):
        assert flag in native_flags, flag
        assert flag in makefile, flag
