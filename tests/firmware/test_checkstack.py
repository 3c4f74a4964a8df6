"""The worst-case stack check (firmware/tools/checkstack.py): the real images pass it with their
figures on the budget line, and on small ELFs compiled here it measures a known frame, adds the
deepest interrupt handler, and fails on recursion, an unknown indirect call, a handler that
re-enables interrupts, and a total above the RAM."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TOOLS = ROOT / "firmware" / "tools"
CHECKSTACK = TOOLS / "checkstack.py"
MCU = {"uno": "atmega328p", "nano": "atmega328p", "mega": "atmega2560"}

pytestmark = pytest.mark.skipif(shutil.which("avr-gcc") is None, reason="avr-gcc not installed")


# Run checkstack.py; returns (exit status, stdout + stderr).
def run(elf: Path, mcu: str = "atmega328p", *extra: str) -> tuple[int, str]:
    p = subprocess.run(
        [sys.executable, str(CHECKSTACK), str(elf), "--mcu", mcu, "-v", *extra],
        capture_output=True,
        text=True,
    )
    return p.returncode, p.stdout + p.stderr


# Compile a C program for the ATmega328P (-Os, as the firmware).
def avr_elf(tmp_path: Path, name: str, source: str, *flags: str) -> Path:
    c, elf = tmp_path / f"{name}.c", tmp_path / f"{name}.elf"
    c.write_text(source)
    subprocess.run(
        ["avr-gcc", "-mmcu=atmega328p", "-Os", *flags, "-o", str(elf), str(c)], check=True
    )
    return elf


# The figure after `label` in checkstack's first line ("stack N B (main M B + ...").
def figure(out: str, label: str) -> int:
    return int(out.split(label, 1)[1].split()[0])


FRAME = """
#include <avr/interrupt.h>
volatile unsigned char sink;
ISR(TIMER2_COMPA_vect) { sink++; }
__attribute__((noinline)) void leaf(void) {
    volatile unsigned char buf[200];
    for (unsigned char i = 0; i < 200; ++i) buf[i] = i;
    sink = buf[sink];
}
int main(void) { leaf(); for (;;) {} }
"""


@pytest.mark.parametrize("board", sorted(MCU))
def test_built_images_pass(board):
    elf = ROOT / "firmware" / "build" / board / "firmware.elf"
    if not elf.exists():
        pytest.skip(f"{elf} not built (make -C firmware)")
    status, out = run(elf, MCU[board])
    assert status == 0, out
    assert figure(out, "stack") > 100  # main's frame alone is larger
    assert "__vector_" in out  # the interrupt handlers were found


def test_budget_line_has_the_stack(tmp_path):
    elf = ROOT / "firmware" / "build" / "uno" / "firmware.elf"
    if not elf.exists():
        pytest.skip(f"{elf} not built (make -C firmware)")
    p = subprocess.run(
        [
            sys.executable,
            str(TOOLS / "check_elf.py"),
            str(elf),
            "--board",
            "uno",
            "--flash-max",
            "24576",
            "--ram-max",
            "1228",
            "--mcu",
            "atmega328p",
        ],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    assert "flash" in p.stdout and "RAM" in p.stdout and "stack" in p.stdout


def test_known_frame_and_handler(tmp_path):
    status, out = run(avr_elf(tmp_path, "frame", FRAME))
    assert status == 0, out
    main = figure(out, "(main")
    assert 200 + 2 + 2 <= main <= 200 + 40  # the array, two return addresses, a few saves
    assert "__vector_7" in out  # TIMER2_COMPA on top of main
    assert figure(out, "stack") > main


def test_budget_exceeded_fails(tmp_path):
    elf = avr_elf(tmp_path, "frame", FRAME)
    status, out = run(elf, "atmega328p", "--static-ram", "1900")
    assert status == 1
    assert "exceeds the 2048 B of RAM" in out
    assert run(elf, "atmega328p", "--static-ram", "1500")[0] == 0


def test_recursion_fails(tmp_path):
    src = """
    volatile unsigned char n = 5;
    __attribute__((noinline)) unsigned char down(unsigned char k) {
        return k ? (unsigned char)(down(k - 1) + n) : 0;
    }
    int main(void) { n = down(n); for (;;) {} }
    """
    status, out = run(avr_elf(tmp_path, "rec", src))
    assert status == 1
    assert "recursion" in out or "calls itself" in out


def test_unknown_indirect_call_fails(tmp_path):
    src = """
    volatile unsigned char n;
    __attribute__((noinline)) void a(void) { n = 1; }
    __attribute__((noinline)) void b(void) { n = 2; }
    void (*volatile fp)(void) = a;
    int main(void) { if (n) fp = b; fp(); for (;;) {} }
    """
    status, out = run(avr_elf(tmp_path, "ind", src))
    assert status == 1
    assert "indirect call" in out


def test_nesting_handler_fails(tmp_path):
    src = """
    #include <avr/interrupt.h>
    volatile unsigned char sink;
    ISR(TIMER2_COMPA_vect, ISR_NOBLOCK) { sink++; }
    int main(void) { for (;;) {} }
    """
    status, out = run(avr_elf(tmp_path, "nest", src))
    assert status == 1
    assert "re-enables interrupts" in out
