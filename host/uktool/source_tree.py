"""Where the source checkout is: the repository that holds firmware/ and protocol/ beside host/.

The package runs from its checkout (an editable install); the firmware sources, the simavr
harness and the protocol definition are found relative to it, here and nowhere else.
"""

from __future__ import annotations

from pathlib import Path

# host/uktool/source_tree.py -> host/uktool -> host -> the repository root
SOURCE_ROOT = Path(__file__).resolve().parents[2]
FIRMWARE_DIR = SOURCE_ROOT / "firmware"
PROTOCOL_DIR = SOURCE_ROOT / "protocol"
