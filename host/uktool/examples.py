"""The example missions and worlds that ship with uktool: list them, copy them out.

The files are examples/ of the repository; a wheel carries a copy (uktool.source_tree).
"""

from __future__ import annotations

import re
import shutil
from dataclasses import dataclass
from pathlib import Path

from uktool.errors import UsageError
from uktool.source_tree import examples_dir


@dataclass(frozen=True)
class Example:
    """One shipped example file."""

    name: str  # its path under the examples directory, without .yaml ("worlds/gains-20")
    kind: str  # "mission" or "world"
    description: str  # the first sentence of its leading comment
    path: Path


# The first sentence of a YAML file's leading comment, on one line.
def _description(text: str) -> str:
    words = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        words.append(line.lstrip("#").strip())
    comment = " ".join(words)
    end = re.search(r"\.(\s|$)", comment)
    return comment[: end.start() + 1] if end else comment


# A world file names its physics (or the mission it wraps); anything else is a mission.
def _kind(text: str) -> str:
    keys = {line.split(":")[0] for line in text.splitlines() if line and line[0].isalpha()}
    return "world" if {"physics", "mission"} & keys else "mission"


# Every shipped example, missions first, then by name.
def list_examples(root: Path | None = None) -> list[Example]:
    root = examples_dir() if root is None else root
    found = []
    for path in sorted(root.rglob("*.yaml")):
        text = path.read_text()
        name = path.relative_to(root).with_suffix("").as_posix()
        found.append(Example(name, _kind(text), _description(text), path))
    return sorted(found, key=lambda e: (e.kind != "mission", e.name))


# Copy every example into `dest` (the same layout: worlds refer to ../circle.yaml); refuse to
# overwrite an existing file unless `force`. Returns the files written.
def copy_examples(dest: Path, force: bool = False, root: Path | None = None) -> list[Path]:
    root = examples_dir() if root is None else root
    sources = sorted(p for p in root.rglob("*") if p.is_file())
    targets = [dest / p.relative_to(root) for p in sources]
    existing = [t for t in targets if t.exists()]
    if existing and not force:
        more = f" (and {len(existing) - 1} more)" if len(existing) > 1 else ""
        raise UsageError(f"examples --copy: {existing[0]} exists{more}; pass --force to overwrite")
    if dest.exists() and not dest.is_dir():
        raise UsageError(f"examples --copy: {dest} is not a directory")
    for source, target in zip(sources, targets, strict=True):
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, target)
    return targets
