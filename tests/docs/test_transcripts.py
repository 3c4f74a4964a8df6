"""The command transcripts in the docs are the output of the commands as they run today
(tools/transcripts.py), and the check fails when a figure in a transcript changes."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _load():
    spec = importlib.util.spec_from_file_location(
        "doc_transcripts", ROOT / "tools" / "transcripts.py"
    )
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


tr = _load()


def _report(outcome) -> str:
    parts = list(outcome.errors) + [tr.diff(b, new) for b, new in outcome.stale]
    return (
        "\n".join(parts)
        + "\n"
        + tr.summary(outcome)
        + ("\nrun `python tools/transcripts.py --write` and read the diff" if parts else "")
    )


@pytest.mark.slow
def test_doc_transcripts_are_current():
    missing = [
        p
        for p in ("firmware/build/uno/firmware.elf", "firmware/sim/build/uk_sim")
        if not (ROOT / p).exists()
    ]
    if missing:
        pytest.skip(f"the simavr transcripts need {', '.join(missing)} (make -C firmware uno sim)")
    _, _, outcome = tr.run_pages(tr.page_paths())
    print(tr.summary(outcome))
    assert not outcome.errors and not outcome.stale, _report(outcome)
    # Most transcripts run; a skipped one names its reason.
    assert len(outcome.checked) >= 4 * len(outcome.skipped)
    assert all(b.opts.get("reason") for b in outcome.skipped)


PAGE = """# A page

<!-- transcript: status -->
```console
$ uktool status --port "emu://t?realtime=0&state=none"
emu://t?realtime=0&state=none: EMULATOR firmware 0.1.0 (build 00000000), protocol 1, schema X
  control period 10000 µs, table capacity CAP, receive window 192 B
  state IDLE, faults none, table none, last run 0 ticks, uptime 0.0 s
  link: 0 bad CRC, 0 bad frames, 0 overflow bytes, 0 sequence gaps
  driver l298n, pins (docs/wiring.md):
    left  ENA D9, IN1 D8, IN2 D7
    right ENB D10, IN3 D11, IN4 D12
    D6 high while the motors are enabled (unconnected on an L298N)
```

<!-- transcript: echo -->
```console
$ printf 'uploaded 54 bytes in 0.02 s (2700 B/s)\\nuptime 12.5 s\\n'
uploaded 54 bytes in 0.01 s (7422 B/s)
uptime 4.3 s
$ printf 'a\\nb\\nc\\nd\\n'
a
...
d
```

<!-- transcript: later skip reason="needs a real Uno" -->
```console
$ uktool ports
  /dev/ttyACM0 (Arduino Uno, 2341:0043)
```
"""


def _page(tmp_path: Path, text: str) -> Path:
    page = tmp_path / "page.md"
    page.write_text(text, encoding="utf-8")
    return page


def _fix_schema(tmp_path: Path) -> str:
    # The schema hash and the table capacity are whatever the CLI prints today: take them from a
    # real run (the page then says "capacity 854 B", say, and the tests change that figure).
    _, _, outcome = tr.run_pages([_page(tmp_path, PAGE)])
    status = next(new for b, new in outcome.stale if b.name == "status")
    capacity = status[2].split("table capacity ", 1)[1].split(",", 1)[0]
    page = PAGE.replace("schema X\n", status[1].rsplit(", ", 1)[1].join(["", "\n"]), 1)
    return page.replace("table capacity CAP", f"table capacity {capacity}", 1)


# The table capacity figure of a fixed page ("capacity 854 B").
def _capacity(page_text: str) -> str:
    return "capacity " + page_text.split("table capacity ", 1)[1].split(",", 1)[0]


def test_a_current_page_passes_and_a_changed_figure_fails(tmp_path):
    page_text = _fix_schema(tmp_path)
    _, _, outcome = tr.run_pages([_page(tmp_path, page_text)])
    assert not outcome.errors
    assert outcome.stale == [], _report(outcome)  # uptime, duration and rate are masked
    assert [b.name for b in outcome.checked] == ["status", "echo"]
    assert [b.name for b in outcome.skipped] == ["later"]

    cap = _capacity(page_text)
    for old, new, gone, back in [
        (cap, "capacity 904 B", "capacity 904 B", cap),
        ("faults none", "faults PARAMS_CORRUPT", "PARAMS_CORRUPT", "faults none"),
        ("0 sequence gaps", "1 sequence gaps", "1 sequence gaps", "0 sequence gaps"),
        ("uploaded 54 bytes in 0.01", "uploaded 55 bytes in 0.01", "uploaded 55", "uploaded 54"),
        ("\nd\n```", "\nc\n```", "c", "d"),
    ]:
        page = _page(tmp_path, page_text.replace(old, new, 1))
        _, _, outcome = tr.run_pages([page])
        assert len(outcome.stale) == 1, old
        block, lines = outcome.stale[0]
        text = tr.diff(block, lines)
        assert "page.md (transcript" in text, text
        removed = [ln for ln in text.splitlines() if ln.startswith("-") and not ln.startswith("--")]
        added = [ln for ln in text.splitlines() if ln.startswith("+") and not ln.startswith("++")]
        assert any(gone in ln for ln in removed), text
        assert any(back in ln for ln in added), text


def test_write_keeps_masked_figures_and_records_changes(tmp_path):
    fixed = _fix_schema(tmp_path)
    cap = _capacity(fixed)
    page = _page(tmp_path, fixed.replace(cap, "capacity 904 B"))
    texts, _, outcome = tr.run_pages([page])
    tr.write_back(texts, outcome)
    written = page.read_text(encoding="utf-8")
    assert cap in written and "904" not in written
    assert "(7422 B/s)" in written and "uptime 4.3 s" in written  # the doc's own figures kept
    assert "a\n...\nd\n" in written
    _, _, outcome = tr.run_pages([page])
    assert outcome.stale == [] and not outcome.errors


def test_masks_are_narrow():
    m = tr.mask
    assert m("uptime 0.0 s") == m("uptime 4.3 s")
    assert m("in 0.01 s (7422 B/s), verified") == m("in 0.20 s (270 B/s), verified")
    frames = "2 laps, 5236 telemetry frames in"
    assert m(f"{frames} 1.9 s") == m(f"{frames} 52.4 s")
    assert m("(build cff60189)") == m("(build 3f7dc94a)")
    assert m(f"{frames} 1.9 s") != m("2 laps, 5235 telemetry frames in 1.9 s")
    assert m("uploaded 54 bytes") != m("uploaded 55 bytes")
    assert m("lap time: 25.15 s measured") != m("lap time: 25.16 s measured")
    assert m("table capacity 862 B") != m("table capacity 904 B")
    pulse = "forward starts at 80, counts left +0 right"
    assert m(f"{pulse} +143") == m(f"{pulse} +150")
    assert m(f"{pulse} +143") != m(f"{pulse} -143")  # the direction is the diagnosis
    assert m(f"{pulse} +0") != m(f"{pulse} +1")  # still or flickering
    assert m("starts at 80, counts left +12") != m("starts at 96, counts left +12")


def test_unexpected_exit_status_is_an_error(tmp_path):
    page = _page(
        tmp_path,
        "<!-- transcript: x -->\n```console\n$ false\n```\n\n"
        "<!-- transcript: y exit=1:3 -->\n```console\n$ exit 3\n```\n",
    )
    _, _, outcome = tr.run_pages([page])
    assert len(outcome.errors) == 1 and "exited with 1, expected 0" in outcome.errors[0]


def test_unmarked_transcript_is_refused(tmp_path):
    page = _page(tmp_path, "```console\n$ uktool status\nsomething\n```\n")
    with pytest.raises(tr.TranscriptError, match="without a"):
        tr.parse_page(page)
    page = _page(tmp_path, "<!-- transcript: x skip -->\n```console\n$ uktool ports\n```\n")
    with pytest.raises(tr.TranscriptError, match="reason"):
        tr.parse_page(page)


def test_jitter_allows_one_unit_in_the_last_decimal_digit_only():
    doc = ["left  wheel: travel 1.959 m of 1.950 m (+0.44 %), rate error rms 7.5 mm/s"]
    assert tr.shown(doc, [doc[0].replace("7.5 mm/s", "7.4 mm/s")], jitter=True) == doc
    assert tr.shown(doc, [doc[0].replace("+0.44", "+0.45")], jitter=True) == doc
    for changed in (
        doc[0].replace("7.5 mm/s", "7.3 mm/s"),  # two units
        doc[0].replace("7.5 mm/s", "7.50 mm/s"),  # another precision
        doc[0].replace("rms 7.5", "max 7.5"),  # other text
    ):
        assert tr.shown(doc, [changed], jitter=True) == [changed]
    whole = ["run completed: 1 lap, 2618 telemetry frames"]
    assert tr.shown(whole, ["run completed: 1 lap, 2619 telemetry frames"], jitter=True) != whole
    # Without the option a block keeps exact figures.
    assert tr.shown(doc, [doc[0].replace("7.5", "7.4")]) != doc
