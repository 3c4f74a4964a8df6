"""Build hook: the wheel carries the firmware images, the example files and the harness sources.

`build_py` runs the project's own firmware build (`make -C firmware all`, which needs avr-gcc,
avr-libc and arduino-core-avr) and puts into the package, beside the Python modules:

    uktool/firmware_images/<image>/firmware.{hex,elf}, uktool/firmware_images/manifest.json
    uktool/examples/...            (a copy of examples/)
    uktool/sim/harness_src/*.c *.h (the sources of uk_sim, built on first use into the cache)

The sdist carries the same images, built when it is made, in firmware/prebuilt/ (beside the
firmware sources): a wheel built from the sdist takes those and needs no AVR toolchain; a wheel
built from a checkout builds them. An editable install (`pip install -e .`) adds none of them: it
runs from the checkout, which has them in firmware/ and examples/ (uktool.source_tree finds either
place).
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.command.sdist import sdist

ROOT = Path(__file__).resolve().parent
# The images `make -C firmware all` builds, and the board names that flash each one: the old and
# the new Nano bootloader take the same ATmega328P image (only avrdude's baud rate differs).
IMAGES = ("uno", "nano", "mega")
BOARDS = {"uno": "uno", "nano": "nano", "nano-old": "nano", "mega": "mega"}
APT = "apt-get install gcc-avr avr-libc arduino-core-avr make"
PREBUILT = Path("firmware") / "prebuilt"  # in an sdist: the images, as package_images writes them


# The SHA-256 and size of one file, for the manifest.
def _digest(path: Path) -> dict[str, object]:
    return {"bytes": path.stat().st_size, "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}


# Build every image with the firmware Makefile into `build_dir`; a clear error when it fails.
def build_images(build_dir: Path) -> str:
    if shutil.which("avr-gcc") is None or shutil.which("make") is None:
        sys.exit(f"uktool wheel: building the firmware images needs avr-gcc and make ({APT})")
    cmd = ["make", "-s", "-C", str(ROOT / "firmware"), f"BUILD={build_dir}"]
    cmd.append(f"PYTHON={sys.executable}")
    proc = subprocess.run([*cmd, "all"], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        sys.exit(f"uktool wheel: {' '.join(cmd)} all failed:\n{proc.stderr.strip()}")
    found = re.search(r"0x([0-9a-f]{8})u", (build_dir / "gen" / "build_id.h").read_text())
    return found.group(1) if found else "00000000"


# Copy the images into the package and write their manifest (sizes, SHA-256, build id).
def package_images(build_dir: Path, dest: Path) -> None:
    build_id = build_images(build_dir)
    images = {}
    for image in IMAGES:
        (dest / image).mkdir(parents=True, exist_ok=True)
        files = {}
        for kind in ("hex", "elf"):
            target = dest / image / f"firmware.{kind}"
            shutil.copyfile(build_dir / image / f"firmware.{kind}", target)
            files[kind] = _digest(target)
        images[image] = files
    manifest = {"build_id": build_id, "boards": BOARDS, "images": images}
    (dest / "manifest.json").write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")


# The file names a make variable of firmware/sim/Makefile lists (HARNESS_SRC, HEADERS).
def _make_list(makefile: Path, name: str) -> list[str]:
    found = re.search(rf"^{name} := (.*)$", makefile.read_text(), re.MULTILINE)
    if not found:
        sys.exit(f"uktool wheel: {makefile}: no {name} := line")
    return found.group(1).split()


# Copy the simavr harness's sources (those the harness Makefile compiles into uk_sim).
def package_harness(dest: Path) -> None:
    sim = ROOT / "firmware" / "sim"
    dest.mkdir(parents=True, exist_ok=True)
    names = _make_list(sim / "Makefile", "HARNESS_SRC") + _make_list(sim / "Makefile", "HEADERS")
    for name in names:
        shutil.copyfile(sim / name, dest / name)


# The package's firmware_images/: the sdist's prebuilt images when there are, else built now.
def provide_images(build_dir: Path, dest: Path) -> None:
    prebuilt = ROOT / PREBUILT
    if (prebuilt / "manifest.json").is_file():
        shutil.copytree(prebuilt, dest, dirs_exist_ok=True)
    else:
        package_images(build_dir, dest)


class BuildWithFirmware(build_py):
    """build_py that also puts the firmware images, examples and harness sources in the package."""

    # The Python modules first, then the data the checkout keeps outside host/.
    def run(self) -> None:
        super().run()
        if self.editable_mode:
            return
        package = Path(self.build_lib) / "uktool"
        temp = Path(self.get_finalized_command("build").build_temp).resolve() / "firmware"
        provide_images(temp, package / "firmware_images")
        shutil.copytree(ROOT / "examples", package / "examples", dirs_exist_ok=True)
        package_harness(package / "sim" / "harness_src")


class SdistWithFirmware(sdist):
    """sdist that also carries the firmware images (firmware/prebuilt/), built from its sources."""

    # The release tree as MANIFEST.in lists it, plus the images built into it.
    def make_release_tree(self, base_dir: str, files: list[str]) -> None:
        super().make_release_tree(base_dir, files)
        temp = Path(self.get_finalized_command("build").build_temp).resolve() / "sdist-firmware"
        package_images(temp, Path(base_dir) / PREBUILT)


setup(cmdclass={"build_py": BuildWithFirmware, "sdist": SdistWithFirmware})
