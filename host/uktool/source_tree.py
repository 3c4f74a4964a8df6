"""Where uktool's files outside the Python modules are: in the installed package, or in a checkout.

A wheel carries the firmware images (uktool/firmware_images/), the example files
(uktool/examples/) and the simavr harness sources (uktool/sim/harness_src/), put there by
setup.py's build hook. A checkout (an editable install) has none of them in host/uktool: the
same files are firmware/build/<image>/, examples/ and firmware/sim/ of the repository, beside the
firmware sources and protocol/. Every path to them is found here and nowhere else.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from uktool.errors import UsageError

PACKAGE_DIR = Path(__file__).resolve().parent
# host/uktool/source_tree.py -> host/uktool -> host -> the repository root (in a checkout)
SOURCE_ROOT = PACKAGE_DIR.parents[1]
FIRMWARE_DIR = SOURCE_ROOT / "firmware"
PROTOCOL_DIR = SOURCE_ROOT / "protocol"
PACKAGED_IMAGES = PACKAGE_DIR / "firmware_images"
PACKAGED_EXAMPLES = PACKAGE_DIR / "examples"
PACKAGED_HARNESS = PACKAGE_DIR / "sim" / "harness_src"


# True when uktool runs from a checkout of its repository (firmware sources beside host/).
def is_checkout() -> bool:
    return (FIRMWARE_DIR / "Makefile").is_file() and (SOURCE_ROOT / "host" / "uktool").is_dir()


# The firmware source directory, or a UsageError saying there is none (a pip install).
def firmware_sources(what: str) -> Path:
    if not is_checkout():
        raise UsageError(
            f"{what}: needs the uktool source tree (firmware/ beside host/), and this uktool is "
            f"installed from a package ({PACKAGE_DIR}); clone the repository and run it there"
        )
    return FIRMWARE_DIR


@dataclass(frozen=True)
class Images:
    """Where the firmware images are: the package's (with their manifest) or a checkout's build."""

    root: Path  # <root>/<image>/firmware.{hex,elf}
    packaged: bool  # True: the wheel's images; False: the checkout's firmware/build/
    manifest: dict  # the wheel's manifest.json ({} for a checkout's build)

    def path(self, image: str, kind: str = "hex") -> Path:
        """One image file: kind "hex" (what avrdude writes) or "elf" (what simavr runs)."""
        return self.root / image / f"firmware.{kind}"


# The firmware images this uktool has: the package's, else the checkout's build directory.
def images() -> Images:
    manifest = PACKAGED_IMAGES / "manifest.json"
    if manifest.is_file():
        return Images(PACKAGED_IMAGES, True, json.loads(manifest.read_text()))
    return Images(FIRMWARE_DIR / "build", False, {})


# The directory of the example missions and worlds: the package's copy, else the checkout's.
def examples_dir() -> Path:
    if PACKAGED_EXAMPLES.is_dir():
        return PACKAGED_EXAMPLES
    if (SOURCE_ROOT / "examples").is_dir():
        return SOURCE_ROOT / "examples"
    raise UsageError(
        f"no example files in this uktool ({PACKAGED_EXAMPLES} is missing); reinstall it"
    )
