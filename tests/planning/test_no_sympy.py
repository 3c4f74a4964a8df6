"""`uktool plan` runs from the generated modules: sympy is never imported at plan time."""

from __future__ import annotations

import subprocess
import sys

from tests.examples import EXAMPLES

PROBE = """
import sys
from uktool.cli import main
try:
    main(["plan", sys.argv[1], "--json"])
finally:
    print("SYMPY" if any(m == "sympy" or m.startswith("sympy.") for m in sys.modules) else "CLEAN")
"""


def test_plan_does_not_import_sympy():
    out = subprocess.run(
        [sys.executable, "-c", PROBE, str(EXAMPLES / "circle.yaml")],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    assert out.stdout.rstrip().endswith("CLEAN"), out.stdout[-300:] + out.stderr[-300:]
