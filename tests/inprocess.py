"""uktool run inside the test process: the CLI with its exit status and output, and the Python
twin served on an endpoint by a thread (cheaper than a subprocess when a test makes many runs)."""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator


# Run `uktool ARGS` in-process: (exit status, stdout, stderr).
def invoke(capsys, *args: str) -> tuple[int, str, str]:
    from uktool.cli import main

    capsys.readouterr()
    try:
        main(list(args))
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


# Run `uktool ARGS` in-process: (exit status, stdout, stderr lines other than progress).
def cli(capsys, *args: str) -> tuple[int, str, list[str]]:
    code, out, err = invoke(capsys, *args)
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("progress: ")]
    return code, out, lines


# Serve a SimDevice on `endpoint` from a daemon thread until the block ends; yields its URL.
@contextlib.contextmanager
def served_twin(device, endpoint) -> Iterator[str]:
    from uktool.sim.server import serve

    stop = threading.Event()
    thread = threading.Thread(target=serve, args=(device, endpoint, stop.is_set), daemon=True)
    thread.start()
    try:
        yield endpoint.url
    finally:
        stop.set()
        thread.join(5)
