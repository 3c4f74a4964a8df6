#!/usr/bin/env python3
"""Print an AVR image's flash and static RAM use and fail on budget overruns or forbidden symbols.

Forbidden: software division (__divmod*/__udivmod*, __div*/__udiv*), floating point (__*sf*,
__fix*, __float*, __*df*), 64-bit multiply/divide helpers and heap allocation (malloc/free...).
With --mcu, also the worst-case stack depth (tools/checkstack.py): static RAM + the deepest
main path + the deepest interrupt handler + a margin must fit the MCU's RAM.
Usage: check_elf.py ELF --board NAME --flash-max BYTES --ram-max BYTES [--mcu MCU]
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import checkstack

FORBIDDEN = [
    re.compile(r"^__u?divmod[qhsd]i4$"),
    re.compile(r"^__u?div[qhsd]i3$"),
    re.compile(r"^__u?mod[qhsd]i3$"),
    re.compile(r"^__muldi3$"),
    re.compile(r"^__\w*[sd]f\d?$"),
    re.compile(r"^__(fix|float|extend|trunc)\w*$"),
    re.compile(r"^(malloc|free|calloc|realloc|__malloc\w*|__brkval)$"),
]


# Section sizes of the ELF from avr-size -A, as {name: bytes}.
def section_sizes(elf: str) -> dict[str, int]:
    out = subprocess.run(["avr-size", "-A", elf], check=True, capture_output=True, text=True).stdout
    sizes = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            sizes[parts[0]] = int(parts[1])
    return sizes


# Names of every symbol the ELF defines or references.
def symbols(elf: str) -> set[str]:
    out = subprocess.run(["avr-nm", elf], check=True, capture_output=True, text=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.split()}


# Check one image; returns the list of problems (empty when it passes).
def check(elf: str, board: str, flash_max: int, ram_max: int, mcu: str | None = None,
          stack_margin: int = checkstack.MARGIN) -> list[str]:
    sizes = section_sizes(elf)
    flash = sizes.get(".text", 0) + sizes.get(".data", 0)
    ram = sizes.get(".data", 0) + sizes.get(".bss", 0) + sizes.get(".noinit", 0)
    eeprom = sizes.get(".eeprom", 0)
    problems = []
    stack = ""
    if mcu is not None:
        rep, total, ram_size, stack_problems = checkstack.check(elf, mcu, ram, stack_margin)
        problems += stack_problems
        worst = f"{rep.worst:4d} B" if rep is not None else "unbounded"
        stack = (f", stack {worst} (RAM + stack + {stack_margin} B: {total} / {ram_size} B)")
    print(f"firmware {board:5s}: flash {flash:6d} / {flash_max} B "
          f"({100 * flash / flash_max:4.1f} %), RAM {ram:5d} / {ram_max} B "
          f"({100 * ram / ram_max:4.1f} %){stack}, EEPROM data {eeprom} B")
    if flash > flash_max:
        problems.append(f"flash {flash} B exceeds the budget of {flash_max} B")
    if ram > ram_max:
        problems.append(f"static RAM {ram} B exceeds the budget of {ram_max} B")
    bad = sorted(s for s in symbols(elf) if any(p.match(s) for p in FORBIDDEN))
    if bad:
        problems.append("forbidden routines linked (division, floating point, 64-bit multiply or "
                        "heap): " + ", ".join(bad))
    return problems


# Command-line entry.
def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("elf")
    ap.add_argument("--board", required=True)
    ap.add_argument("--flash-max", type=int, required=True)
    ap.add_argument("--ram-max", type=int, required=True)
    ap.add_argument("--mcu", choices=sorted(checkstack.MCUS), help="also check the stack depth")
    ap.add_argument("--stack-margin", type=int, default=checkstack.MARGIN)
    args = ap.parse_args()
    problems = check(args.elf, args.board, args.flash_max, args.ram_max, args.mcu,
                     args.stack_margin)
    for p in problems:
        print(f"firmware {args.board}: FAIL: {p}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
