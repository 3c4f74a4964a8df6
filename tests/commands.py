"""`uktool` run as a user runs it, in a subprocess, for the end-to-end tests."""

from __future__ import annotations

import subprocess
import sys


# `uktool ARGS` in a subprocess: stdout; the test fails with stderr on a non-zero exit.
def uktool_ok(*args: str) -> str:
    proc = subprocess.run(
        [sys.executable, "-m", "uktool", *args],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, f"uktool {' '.join(args)} failed:\n{proc.stderr}"
    return proc.stdout


# A run log's columns against the reference executor's outputs `ref` (replay()) of a table of
# `total` ticks: every logged tick's reference rate and counts are the reference's (a frame or two
# may be lost on a loaded machine's pty: the ticks present say which, never a wrong value).
# Returns the indices of the rows of ticks 1..total.
def assert_log_is_reference(cols: dict, ref: dict, total: int) -> list[int]:
    running = [i for i, t in enumerate(cols["tick"]) if 1 <= t <= total]
    assert len(running) == len({cols["tick"][i] for i in running}) >= total - 20
    for side in ("left", "right"):
        rates, counts = cols[f"{side}_ref_rate_q16"], cols[f"{side}_ref_counts"]
        want_rate, want_pos = ref[side]["rate_q16"], ref[side]["position_q16"]
        for i in running:
            t = cols["tick"][i]
            assert rates[i] == want_rate[t - 1], (side, t)
            assert counts[i] == want_pos[t - 1] >> 16, (side, t)
    return running
