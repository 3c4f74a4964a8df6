"""The AVR image check: the real images pass it, and it does catch software division, floating
point and budget overruns (checked on small ELFs compiled here with avr-gcc)."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CHECK = ROOT / "firmware" / "tools" / "check_elf.py"
MAKEFILE = (ROOT / "firmware" / "Makefile").read_text()


# A board's flash and static RAM budgets as the Makefile sets them (FLASH_uno := 24576, ...).
def budget(board: str) -> tuple[int, int]:
    found = dict(re.findall(r"^(FLASH_\w+|RAM_\w+)\s*:=\s*(\d+)", MAKEFILE, re.M))
    return int(found[f"FLASH_{board}"]), int(found[f"RAM_{board}"])


BUDGETS = {board: budget(board) for board in ("uno", "nano", "mega")}

pytestmark = pytest.mark.skipif(shutil.which("avr-gcc") is None, reason="avr-gcc not installed")


# Run check_elf.py on an ELF; returns (exit status, stdout + stderr).
def run_check(elf: Path, flash: int, ram: int) -> tuple[int, str]:
    p = subprocess.run(
        [
            sys.executable,
            str(CHECK),
            str(elf),
            "--board",
            "t",
            "--flash-max",
            str(flash),
            "--ram-max",
            str(ram),
        ],
        capture_output=True,
        text=True,
    )
    return p.returncode, p.stdout + p.stderr


# Compile a C program for the ATmega328P.
def avr_elf(tmp_path: Path, name: str, source: str) -> Path:
    c, elf = tmp_path / f"{name}.c", tmp_path / f"{name}.elf"
    c.write_text(source)
    subprocess.run(["avr-gcc", "-mmcu=atmega328p", "-Os", "-o", str(elf), str(c)], check=True)
    return elf


@pytest.mark.parametrize("board", sorted(BUDGETS))
def test_built_images_pass(board):
    elf = ROOT / "firmware" / "build" / board / "firmware.elf"
    if not elf.exists():
        pytest.skip(f"{elf} not built (make -C firmware)")
    status, out = run_check(elf, *BUDGETS[board])
    assert status == 0, out
    assert "flash" in out and "RAM" in out


def test_division_is_caught(tmp_path):
    elf = avr_elf(
        tmp_path, "div", "volatile long a = 1000, b = 7;\nint main(void) { a = a / b; return 0; }\n"
    )
    status, out = run_check(elf, 32768, 2048)
    assert status == 1
    assert "__divmodsi4" in out


def test_float_is_caught(tmp_path):
    elf = avr_elf(
        tmp_path,
        "flt",
        "volatile float x = 1.5f; volatile int y;\n"
        "int main(void) { y = (int)(x * 3.0f); return 0; }\n",
    )
    status, out = run_check(elf, 32768, 2048)
    assert status == 1
    assert "__mulsf3" in out or "__fixsfsi" in out


def test_budget_overrun_is_caught(tmp_path):
    elf = avr_elf(
        tmp_path,
        "big",
        "volatile unsigned char buf[1500];\nint main(void) { buf[3] = 1; return buf[7]; }\n",
    )
    status, out = run_check(elf, 32768, 1228)
    assert status == 1
    assert "static RAM" in out
    status, _ = run_check(elf, 32768, 2048)
    assert status == 0


def test_the_atmega328p_budgets_are_the_projects():
    # 24,576 B of the 32,256 an Uno has beside its bootloader; 1,228 B of static RAM (60 %).
    assert BUDGETS["uno"] == BUDGETS["nano"] == (24576, 1228)
