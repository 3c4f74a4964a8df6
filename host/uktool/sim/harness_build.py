"""Build the simavr harness (uk_sim) from the sources a wheel carries, once, into the user's cache.

A checkout builds uk_sim with make (firmware/sim/Makefile, uktool.sim.avr.build). An installed
uktool has no Makefile to run: it compiles uktool/sim/harness_src/*.c with the C compiler against
libsimavr and libelf (found with pkg-config), and against the pip mujoco package's libmujoco when
that is installed, into

    $XDG_CACHE_HOME/uktool/sim/<key>/uk_sim     (~/.cache when XDG_CACHE_HOME is unset)

where <key> hashes the sources, the libsimavr version and the MuJoCo library: a new uktool, a new
libsimavr or a new mujoco gets its own build, and an unchanged one is reused at once.
"""

from __future__ import annotations

import fcntl
import hashlib
import importlib.util
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from uktool import progress
from uktool.errors import UkError

INSTALL_HINT = "apt-get install simavr libsimavr-dev libelf-dev pkg-config gcc"
CFLAGS = ("-O2", "-std=gnu11", "-Wall", "-Wextra")


@dataclass(frozen=True)
class HarnessBuild:
    """Everything that decides one cached uk_sim: its sources, compiler flags and output path."""

    sources: tuple[Path, ...]
    cflags: tuple[str, ...]
    libs: tuple[str, ...]
    mujoco: bool  # linked against libmujoco (uk_sim --mjcf works)
    binary: Path


# Why the harness cannot be compiled here (what is missing and how to install it), or None.
def missing(compiler: str | None = None) -> str | None:
    compiler = compiler or os.environ.get("CC", "gcc")
    for tool in (compiler, "pkg-config"):
        if shutil.which(tool) is None:
            return f"{tool} not found (Debian: {INSTALL_HINT})"
    for package, deb in (("simavr", "libsimavr-dev"), ("libelf", "libelf-dev")):
        if subprocess.run(["pkg-config", "--exists", package], check=False).returncode != 0:
            return f"{deb} not installed (pkg-config {package}; Debian: {INSTALL_HINT})"
    return None


# The output of `pkg-config ARGS` as a list of flags.
def _pkg_config(*args: str) -> list[str]:
    out = subprocess.run(["pkg-config", *args], capture_output=True, text=True, check=True)
    return out.stdout.split()


# The pip mujoco package's C flags and link flags, found without importing it (that takes ~0.5 s).
def _mujoco_flags() -> tuple[list[str], list[str]]:
    spec = importlib.util.find_spec("mujoco")
    if spec is None or not spec.submodule_search_locations:
        return [], []
    root = Path(next(iter(spec.submodule_search_locations)))
    libs = sorted(root.glob("libmujoco.so.*"))
    if not libs or not (root / "include" / "mujoco" / "mujoco.h").is_file():
        return [], []
    cflags = ["-DUK_HAVE_MUJOCO", f"-I{root / 'include'}"]
    return cflags, [f"-L{root}", f"-l:{libs[0].name}", f"-Wl,-rpath,{root}"]


# The user's cache directory for uktool ($XDG_CACHE_HOME/uktool, else ~/.cache/uktool).
def cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "uktool"


# The build of the harness sources in `src_dir` for this machine (no compiling yet).
@cache
def plan(src_dir: Path) -> HarnessBuild:
    sources = tuple(sorted(src_dir.glob("*.c")))
    headers = sorted(src_dir.glob("*.h"))
    mj_cflags, mj_libs = _mujoco_flags()
    cflags = (*CFLAGS, *_pkg_config("--cflags", "simavr"), *mj_cflags)
    libs = (*_pkg_config("--libs", "simavr"), "-lelf", *mj_libs, "-lutil", "-lm")
    key = hashlib.sha256()
    for path in (*sources, *headers):
        key.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    key.update(" ".join((*_pkg_config("--modversion", "simavr"), *cflags, *libs)).encode())
    binary = cache_dir() / "sim" / key.hexdigest()[:16] / "uk_sim"
    return HarnessBuild(sources, cflags, libs, bool(mj_cflags), binary)


# Compile uk_sim into the cache unless it is there; a progress line on stderr while it builds.
def ensure_built(src_dir: Path) -> Path:
    why = missing()
    if why:
        raise UkError(f"the simavr robot needs its harness compiled here: {why}")
    build = plan(src_dir)
    if build.binary.is_file():
        return build.binary
    build.binary.parent.mkdir(parents=True, exist_ok=True)
    with open(build.binary.parent / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # parallel first uses build it once
        if not build.binary.is_file():
            _compile(build)
    return build.binary


# Run the compiler into a temporary name and move the result into place.
def _compile(build: HarnessBuild) -> None:
    started = time.monotonic()
    print(f"uktool: building the simavr harness (once) into {build.binary} ...", file=sys.stderr)
    tmp = build.binary.with_name("uk_sim.tmp")
    compiler = os.environ.get("CC", "gcc")
    cmd = [compiler, *build.cflags, "-o", str(tmp), *map(str, build.sources), *build.libs]
    with progress.waiting("building the simavr harness", f"{compiler} into {build.binary.name}"):
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        tail = " / ".join(proc.stderr.strip().splitlines()[-3:])
        raise UkError(f"building the simavr harness failed ({compiler}): {tail}")
    tmp.replace(build.binary)
    mujoco = "with MuJoCo" if build.mujoco else "without MuJoCo (pip install mujoco==4.1.0)"
    took = time.monotonic() - started
    print(f"uktool: simavr harness built {mujoco} in {took:.1f} s", file=sys.stderr)
