"""The release path a new user takes: sdist -> wheel -> a fresh venv -> uktool outside the repo.

The sdist is built from this checkout and unpacked elsewhere; the wheel is built from it with the
project's own build hook (setup.py: make -C firmware), without a checkout or .git. The venv sees
the wheel's uktool only: its dependencies come from the test venv's site-packages through a path
line (a .pth entry, whose own .pth files, among them the editable install's, are not read), and
PYTHONPATH is cleared, so the repository's host/ is nowhere on sys.path. From a directory outside
the repository it runs demo, examples, flash --dry-run, emulate --target avr with status against
it, and check on the Python emulator, and it finds the live view's page files in the package. A
second test rebuilds the images from the checkout in another directory and compares them byte
for byte with the wheel's.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import sysconfig
import tarfile
import threading
from dataclasses import dataclass
from pathlib import Path

import pytest

import uktool

ROOT = Path(__file__).resolve().parents[2]
IMAGES = ("uno", "nano", "mega")

pytestmark = [pytest.mark.slow, pytest.mark.firmware]


@dataclass(frozen=True)
class Installed:
    """The wheel installed in a fresh venv, and where to run it from."""

    venv: Path
    package: Path  # .../site-packages/uktool of the venv
    workdir: Path  # outside the repository
    env: dict[str, str]

    def uktool(self, *args: str, timeout_s: float = 120) -> subprocess.CompletedProcess[str]:
        """Run the venv's `uktool ARGS` in the work directory."""
        return subprocess.run(
            [str(self.venv / "bin" / "uktool"), *args],
            cwd=self.workdir,
            env=self.env,
            capture_output=True,
            text=True,
            timeout=timeout_s,
            check=False,
        )


# The environment of a user's shell: no PYTHONPATH, no uktool variables, a cache of its own.
def _clean_env(home: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "UKTOOL_"))}
    env["XDG_CACHE_HOME"] = str(home / "cache")
    return env


# Run a build step; on failure show its output in the assertion.
def _step(cmd: list[str], cwd: Path, env: dict[str, str]) -> None:
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, f"{cmd}: {proc.stdout}\n{proc.stderr}"


# A directory every xdist worker of this session shares (the session's own with one process).
def _session_dir(tmp_path_factory) -> Path:
    if os.environ.get("PYTEST_XDIST_WORKER"):
        shared = tmp_path_factory.getbasetemp().parent / "uktool-wheel"
        shared.mkdir(exist_ok=True)
        return shared
    return tmp_path_factory.mktemp("uktool-wheel")


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Installed:
    """The wheel built and installed once per session: sdists built at once in one source
    directory would share its release tree, so workers take turns under a lock."""
    from importlib.metadata import version

    if shutil.which("avr-gcc") is None:
        pytest.skip("avr-gcc not installed (Debian: apt-get install gcc-avr avr-libc)")
    if int(version("setuptools").split(".")[0]) < 77:  # license = "MIT" (PEP 639)
        pytest.fail("the wheel build needs setuptools>=77 (the dev extra): pip install -e '.[dev]'")
    tmp = _session_dir(tmp_path_factory)
    with open(tmp / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (tmp / "installed").is_file():
            _build_and_install(tmp)
            (tmp / "installed").touch()
    site = tmp / "venv" / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}"
    return Installed(tmp / "venv", site / "site-packages" / "uktool", tmp / "work", _clean_env(tmp))


# sdist from the checkout, unpacked elsewhere; its wheel; a fresh venv with the wheel installed.
def _build_and_install(tmp: Path) -> None:
    env = _clean_env(tmp)
    py = sys.executable
    sdist_code = f"import setuptools.build_meta as b; b.build_sdist({str(tmp)!r})"
    _step([py, "-c", sdist_code], ROOT, env)
    (sdist,) = tmp.glob("uktool-*.tar.gz")
    with tarfile.open(sdist) as tar:
        tar.extractall(tmp / "src", filter="data")
    (src,) = (tmp / "src").iterdir()
    assert not (src / ".git").exists() and not (src / "firmware" / "build").exists()
    # the sdist carries the images too, built when it was made (its wheel copies them)
    sdist_manifest = json.loads((src / "firmware" / "prebuilt" / "manifest.json").read_text())
    assert sorted(sdist_manifest["images"]) == ["mega", "nano", "uno"]
    for image in sdist_manifest["images"]:
        assert (src / "firmware" / "prebuilt" / image / "firmware.hex").is_file()
    pip = [py, "-m", "pip"]
    _step([*pip, "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", str(tmp), "."], src, env)
    (wheel,) = tmp.glob("uktool-*.whl")
    venv = tmp / "venv"
    _step([py, "-m", "venv", "--without-pip", str(venv)], tmp, env)
    site = venv / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}"
    (site / "site-packages" / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    install = [*pip, "--python", str(venv / "bin" / "python"), "install", "-q"]
    _step([*install, "--no-deps", "--no-index", str(wheel)], tmp, env)
    (tmp / "work").mkdir()


# The packaged images' manifest.
def _manifest(inst: Installed) -> dict:
    return json.loads((inst.package / "firmware_images" / "manifest.json").read_text())


def test_wheel_installs_and_works_outside_the_repository(installed):
    inst = installed
    probe = [str(inst.venv / "bin" / "python"), "-c", "import uktool, sys; print(uktool.__file__)"]
    where = subprocess.run(probe, cwd=inst.workdir, env=inst.env, capture_output=True, text=True)
    assert Path(where.stdout.strip()) == inst.package / "__init__.py", where.stderr
    version = inst.uktool("--version")
    assert version.stdout.strip() == f"uktool, version {uktool.__version__}"

    manifest = _manifest(inst)
    assert manifest["boards"] == {"uno": "uno", "nano": "nano", "nano-old": "nano", "mega": "mega"}
    for image in IMAGES:
        for kind in ("hex", "elf"):
            data = (inst.package / "firmware_images" / image / f"firmware.{kind}").read_bytes()
            entry = manifest["images"][image][kind]
            assert (
                len(data) == entry["bytes"] and hashlib.sha256(data).hexdigest() == entry["sha256"]
            )

    for name in ("index.html", "live.js", "live.css"):  # the page of `uktool run --live`
        assert (inst.package / "live" / "page" / name).is_file(), name
    served = [str(inst.venv / "bin" / "python"), "-c", _ASSET_PROBE]
    probe = subprocess.run(served, cwd=inst.workdir, env=inst.env, capture_output=True, text=True)
    assert probe.returncode == 0 and probe.stdout.split() == ["ok"] * 3, probe.stderr

    listed = inst.uktool("examples")
    assert listed.returncode == 0, listed.stderr
    names = [line.split()[0] for line in listed.stdout.splitlines()]
    assert len(names) == 9 and names[0] == "circle" and "worlds/gains-20" in names

    demo = inst.uktool("demo", "--port", "emu://demo?realtime=0&mismatch=0.2", timeout_s=180)
    assert demo.returncode == 0, demo.stderr
    assert "lap time: 25.132741 s" in demo.stdout
    assert (inst.workdir / "out" / "demo" / "report.html").is_file()

    _check_flash_dry_run(inst)
    _check_emulate_avr(inst, manifest["build_id"])
    # The wiring check on the emulator, answered as a person watching a well-wired robot would.
    checked = inst.uktool(
        "check",
        "--port",
        "emu://pkg?realtime=0&state=none",
        "--saw",
        "left=left-forward,right=right-forward",
        timeout_s=180,
    )
    assert checked.returncode == 0, checked.stdout + checked.stderr
    assert "wiring OK" in checked.stdout, checked.stdout


# The live page's files as its server reads them from the installed package.
_ASSET_PROBE = (
    "from uktool.live.server import ASSETS, asset\n"
    "for name in sorted({n for n, _ in ASSETS.values()}):\n"
    "    print('ok' if asset(name).strip() else 'empty')\n"
)


# flash --dry-run names the packaged HEX (with avrdude), or says avrdude is missing and fails.
def _check_flash_dry_run(inst: Installed) -> None:
    dry = inst.uktool("flash", "--board", "uno", "--dry-run")
    if shutil.which("avrdude") is None:
        assert dry.returncode == 1 and "avrdude not found: install it" in dry.stderr
        return
    assert dry.returncode == 0, dry.stderr
    found = re.search(r"-U flash:w:(.+):i$", dry.stdout.strip())
    assert found, dry.stdout
    hex_path = Path(found.group(1))
    assert hex_path == inst.package / "firmware_images" / "uno" / "firmware.hex"
    assert hex_path.is_file()


# emulate --target avr builds its harness into the cache, serves the packaged ELF, answers status.
def _check_emulate_avr(inst: Installed, build_id: str) -> None:
    from uktool.sim.harness_build import missing

    cmd = [str(inst.venv / "bin" / "uktool"), "emulate", "--target", "avr"]
    proc = subprocess.Popen(
        cmd,
        cwd=inst.workdir,
        env=inst.env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    why = missing()
    if why:
        _, err = proc.communicate(timeout=60)
        assert proc.returncode != 0 and "apt-get install simavr libsimavr-dev" in err
        return
    assert proc.stdout is not None
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.append(proc.stdout.readline()), daemon=True)
    reader.start()
    reader.join(90)
    try:
        assert lines and lines[0].startswith("socket://127.0.0.1:"), lines
        status = inst.uktool("status", "--port", lines[0].strip(), timeout_s=60)
        assert status.returncode == 0, status.stderr
        assert "UNO firmware" in status.stdout and f"(build {build_id})" in status.stdout
    finally:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "uktool: building the simavr harness (once) into " in err
    assert str(Path(inst.env["XDG_CACHE_HOME"]) / "uktool" / "sim") in err


def test_packaged_images_are_rebuilt_byte_for_byte_from_the_checkout(installed, tmp_path):
    env = _clean_env(tmp_path)
    build = tmp_path / "rebuild"  # another source directory (the checkout) and build directory
    make = [
        "make",
        "-s",
        "-C",
        str(ROOT / "firmware"),
        f"BUILD={build}",
        f"PYTHON={sys.executable}",
    ]
    _step([*make, "all"], ROOT, env)
    manifest = _manifest(installed)
    id_line = (build / "gen" / "build_id.h").read_text()
    assert f"0x{manifest['build_id']}u" in id_line
    for image in IMAGES:
        for kind in ("hex", "elf"):
            packaged = installed.package / "firmware_images" / image / f"firmware.{kind}"
            rebuilt = build / image / f"firmware.{kind}"
            assert packaged.read_bytes() == rebuilt.read_bytes(), f"{image} {kind} differs"
