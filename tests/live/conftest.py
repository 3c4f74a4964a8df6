"""The headless Chromium the live view's page tests drive (tools/headless_chromium.py).

A machine without Chromium fails these tests, it does not skip them: CI installs it (./dev setup
puts Debian's `chromium` on the machine), and a live page nobody has looked at is untested.
"""

from __future__ import annotations

import pytest


@pytest.fixture
def browser():
    """A headless Chromium with one blank page, closed after the test."""
    from headless_chromium import Chromium, find_chromium

    executable = find_chromium()
    if executable is None:
        pytest.fail(
            "chromium not found: the live view's page test needs it "
            "(apt-get install chromium; ./dev setup installs it)"
        )
    with Chromium(executable) as chromium:
        yield chromium
