"""The bad-input corpus (tests/corpus, listed in docs/bad-input.md): every broken mission and
table gives its own one-line error and exit status from the real CLI, and no upload frame reaches
the device (a faulty:// port that records every byte wraps the emulator)."""

from __future__ import annotations

import signal
from pathlib import Path

import pytest
import yaml

from uktool import progress
from uktool.sim.faulty import faulty_url
from uktool.wire import generated as g
from uktool.wire.codec import Deframer

CORPUS = Path(__file__).resolve().parents[1] / "corpus"
EXPECTED = yaml.safe_load((CORPUS / "expected.yaml").read_text(encoding="utf-8"))
UPLOAD_TYPES = {g.MsgType.UPLOAD_BEGIN, g.MsgType.UPLOAD_DATA, g.MsgType.UPLOAD_COMMIT}
TIME_LIMIT_S = 5  # a command that runs longer than this has not refused its input


def cases(kind: str, commands: tuple[str, ...]) -> list:
    out = []
    for name, exp in EXPECTED[kind].items():
        for cmd in commands:
            if cmd not in exp.get("commands", commands):
                continue
            marks = [pytest.mark.xfail(strict=True, reason=exp["xfail"])] if "xfail" in exp else []
            out.append(pytest.param(kind, name, cmd, exp, marks=marks, id=f"{cmd}-{name}"))
    return out


def test_every_corpus_file_has_an_expectation():
    for kind, ext in (("missions", "yaml"), ("tables", "ukt")):
        assert sorted(p.name for p in (CORPUS / kind).glob(f"*.{ext}")) == sorted(EXPECTED[kind])


# Run `uktool args` in-process from `cwd`; returns (exit status, stderr lines).
def run_cli(args: list[str], cwd: Path, capsys, monkeypatch) -> tuple[int, list[str]]:
    from uktool.cli import main

    def too_long(signum, frame):
        raise TimeoutError(f"uktool {' '.join(args[:2])} ran {TIME_LIMIT_S} s")

    monkeypatch.chdir(cwd)
    capsys.readouterr()
    old = signal.signal(signal.SIGALRM, too_long)
    signal.alarm(TIME_LIMIT_S)
    try:
        main(args)
        code = 0
    except SystemExit as exc:
        code = exc.code
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    err = [  # progress lines (a step that ran over 2 s on a busy machine) are not the error
        ln
        for ln in capsys.readouterr().err.splitlines()
        if ln.strip() and not ln.lstrip("\r").startswith(progress.PREFIX)
    ]
    return code, err


# The message types among the bytes the host wrote (frames that do not decode are skipped).
def sent_types(record: Path) -> set[int]:
    if not record.exists():
        return set()
    return {f.type for f in Deframer().feed(record.read_bytes())}


@pytest.mark.parametrize(
    ("kind", "name", "command", "exp"),
    cases("missions", ("plan", "compile", "upload")) + cases("tables", ("upload",)),
)
def test_bad_input_gives_its_one_line_error(
    kind, name, command, exp, tmp_path, capsys, monkeypatch
):
    record, state = tmp_path / "sent.bin", tmp_path / "emu.json"
    port = faulty_url(f"emu://bad?realtime=0&state={state}", record=str(record))
    args = {
        "plan": ["plan", name],
        "compile": ["compile", name, "-o", str(tmp_path / "out.ukt")],
        "upload": ["upload", name, "--port", port],
    }[command]
    code, err = run_cli(args, CORPUS / kind, capsys, monkeypatch)
    assert not sent_types(record) & UPLOAD_TYPES, "an upload frame was sent"
    assert not state.exists() or command != "upload" or exp["exit"] != 2
    assert not (tmp_path / "out.ukt").exists()
    if command == "plan" and exp.get("plan") == "infeasible":
        assert (code, len(err)) == (4, 1), err  # planned, printed, and reported infeasible
        assert err[0].startswith(f"uktool: {name}: infeasible: "), err
        return
    assert (code, len(err)) == (exp["exit"], 1), err
    want = "uktool: " + exp["message"].replace("PORT", port)
    assert err[0] == want if "xfail" not in exp else err[0].startswith(want)
    if exp["exit"] == 2:
        assert not record.exists(), "input errors must be found before the port is opened"
