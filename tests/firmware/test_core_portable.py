"""firmware/src/core/ is portable C++: no assembly, no AVR or Arduino header, no pin map.

What the core needs from the AVR (flash tables, avr-libc's CRC step, the add-with-carry chain) it
takes from src/hal/avr/arch.h, and the per-wheel tick's assembly sits in src/hal/avr/ behind
tick_wheels(); the core may only choose such a header with `#if defined(__AVR__)`."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

CORE = Path(__file__).resolve().parents[2] / "firmware" / "src" / "core"
FORBIDDEN = {
    "inline or hand-written assembly": re.compile(r"\basm\b|__asm__|\.S\b\"|\bpgm_read_"),
    "an AVR or avr-libc header": re.compile(r"#\s*include\s*<(avr|util)/"),
    "the Arduino core": re.compile(r"#\s*include\s*[<\"]Arduino\.h"),
    "the pin map": re.compile(r"#\s*include\s*\"[^\"]*board_config\.h\""),
    "a HAL header other than hal.h and arch.h": re.compile(
        r"#\s*include\s*\"\.\./hal/(?!hal\.h\"|avr/arch\.h\")"
    ),
}


# Source lines of a file with // comments removed.
def code_lines(path: Path) -> list[tuple[int, str]]:
    return [(n, line.split("//")[0]) for n, line in enumerate(path.read_text().splitlines(), 1)]


@pytest.mark.parametrize("path", sorted(CORE.iterdir()), ids=lambda p: p.name)
def test_core_file_is_portable(path):
    found = [
        f"{path.name}:{n}: {what}: {line.strip()}"
        for n, line in code_lines(path)
        for what, pattern in FORBIDDEN.items()
        if pattern.search(line)
    ]
    assert not found, "\n".join(found)


def test_the_rule_catches_assembly_and_avr_headers(tmp_path):
    bad = tmp_path / "bad.h"
    bad.write_text('#include <avr/io.h>\nvoid f() { asm("nop"); }\n#include "../hal/avr/timer.h"\n')
    hits = {what for _, line in code_lines(bad) for what, p in FORBIDDEN.items() if p.search(line)}
    assert {
        "an AVR or avr-libc header",
        "inline or hand-written assembly",
        "a HAL header other than hal.h and arch.h",
    } <= hits
