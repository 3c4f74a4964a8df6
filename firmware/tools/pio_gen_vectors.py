"""PlatformIO pre-script for the `native` env: generate the golden-vector include the tests use."""

import subprocess
import sys
from pathlib import Path

Import("env")  # noqa: F821  (provided by PlatformIO's SCons environment)

root = Path(env["PROJECT_DIR"])  # noqa: F821
out = root / "firmware" / "build" / "gen" / "golden_vectors.inc"
out.parent.mkdir(parents=True, exist_ok=True)
subprocess.check_call([sys.executable, str(root / "firmware" / "tools" / "gen_vectors.py"),
                       str(root / "protocol" / "vectors"), str(out)])
