"""Where a firmware ELF spends the cycles of its control tick, from a uk_sim --profile histogram.

    .venv/bin/python bench/avr_profile.py firmware/build/uno/firmware.elf PROFILE [--ticks N]

The harness writes one "byte-address cycles" line per instruction address executed while the
tick pin PC0 was high. This prints the cycles per tick of each function (from avr-nm) and of each
source line (from avr-addr2line), the most expensive first. bench/tick_cycles.py --profile runs it.
"""

from __future__ import annotations

import argparse
import bisect
import collections
import subprocess
import sys
from pathlib import Path

Symbols = list[tuple[int, int, str]]  # (start, end, name) of each function, by address


# The histogram: byte address -> cycles.
def read_histogram(path: Path) -> dict[int, int]:
    hist: dict[int, int] = {}
    for line in path.read_text().splitlines():
        address, cycles = line.split()
        hist[int(address, 16)] = int(cycles)
    return hist


# Function symbols of the ELF as sorted (start, end, name) triples.
def functions(elf: Path) -> Symbols:
    out = subprocess.run(
        ["avr-nm", "-C", "-S", str(elf)], capture_output=True, text=True, check=True
    ).stdout
    syms = []
    for line in out.splitlines():
        parts = line.split(None, 3)
        if len(parts) == 4 and parts[2] in "tTwW":
            start = int(parts[0], 16)
            syms.append((start, start + int(parts[1], 16), parts[3]))
    return sorted(syms)


# The function holding a byte address, or "?0x..." outside every symbol.
def function_at(syms: Symbols, address: int) -> str:
    i = bisect.bisect_right([s[0] for s in syms], address) - 1
    return syms[i][2] if i >= 0 and address < syms[i][1] else f"?0x{address:x}"


# Cycles per function name.
def by_function(hist: dict[int, int], syms: Symbols) -> collections.Counter:
    agg: collections.Counter = collections.Counter()
    for address, cycles in hist.items():
        agg[function_at(syms, address)] += cycles
    return agg


# Cycles per "file:line" of the innermost inlined source line; library routines (no line
# information: avr-addr2line would name a neighbour's line) count under their own name.
def by_line(hist: dict[int, int], elf: Path, syms: Symbols) -> collections.Counter:
    addresses = sorted(hist)
    out = subprocess.run(
        ["avr-addr2line", "-e", str(elf)] + [hex(a) for a in addresses],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.splitlines()
    agg: collections.Counter = collections.Counter()
    for address, where in zip(addresses, out, strict=True):
        name = function_at(syms, address)
        key = name if name.startswith(("__", "?")) else where.rsplit("/", 1)[-1].split(" ")[0]
        agg[key] += hist[address]
    return agg


# Print the top `rows` entries of both tables, in cycles per tick.
def report(elf: Path, profile: Path, ticks: int, rows: int = 20) -> None:
    hist = read_histogram(profile)
    total = sum(hist.values())
    print(f"profile:         {total / max(ticks, 1):.0f} cycles per tick over {ticks} ticks")
    syms = functions(elf)
    tables = (("function", by_function(hist, syms)), ("source line", by_line(hist, elf, syms)))
    for title, table in tables:
        print(f"  cycles/tick  share  {title}")
        for name, cycles in table.most_common(rows):
            print(f"  {cycles / max(ticks, 1):11.1f} {100 * cycles / total:5.1f} %  {name}")


# Command line.
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("elf", type=Path)
    parser.add_argument("profile", type=Path)
    parser.add_argument("--ticks", type=int, default=1, help="ticks the histogram covers")
    args = parser.parse_args(argv)
    report(args.elf, args.profile, args.ticks)
    return 0


if __name__ == "__main__":
    sys.exit(main())
