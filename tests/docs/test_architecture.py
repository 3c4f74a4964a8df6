"""docs/architecture.md names every package and file group of the tree, with its rule."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "architecture.md"
PACKAGE_DIR = ROOT / "host" / "uktool"


# Every uktool package as a path relative to host/uktool ("planning/dynamics/", ...).
def host_packages() -> list[str]:
    return sorted(
        f"{init.parent.relative_to(PACKAGE_DIR).as_posix()}/"
        for init in PACKAGE_DIR.rglob("__init__.py")
        if init.parent != PACKAGE_DIR and "generated" not in init.parent.parts
    )


# The top-level modules of the package (cli.py, errors.py, ...).
def host_modules() -> list[str]:
    return sorted(p.name for p in PACKAGE_DIR.glob("*.py") if p.name != "__init__.py")


# Folders and files a newcomer meets that the page must explain.
def tree_groups() -> list[str]:
    firmware = [
        f"src/{p.relative_to(ROOT / 'firmware' / 'src').as_posix()}/"
        for p in (ROOT / "firmware" / "src").rglob("*")
        if p.is_dir()
    ]
    firmware += [
        f"{p.name}/" for p in (ROOT / "firmware").iterdir() if p.is_dir() and p.name != "build"
    ]
    tools = [f"tools/{p.name}" for p in (ROOT / "tools").glob("*.py")]
    tools += [
        f"tools/ukgen/{p.name}"
        for p in (ROOT / "tools" / "ukgen").glob("*.py")
        if p.name not in ("__init__.py", "run.py")
    ]
    top = [
        f"{p.name}/"
        for p in ROOT.iterdir()
        if p.is_dir() and not p.name.startswith(".") and p.name not in ("host", "out")
    ]
    tests = [
        f"{p.name}/"
        for p in (ROOT / "tests").iterdir()
        if p.is_dir() and not p.name.startswith("__")
    ]
    return sorted(set(firmware + tools + top + tests))


# The page's text with code spans kept, for plain substring checks.
def doc_text() -> str:
    return DOC.read_text(encoding="utf-8")


@pytest.mark.parametrize("package", host_packages())
def test_every_host_package_is_named_with_its_rule(package):
    text = doc_text()
    rows = [line for line in text.splitlines() if line.startswith(f"| `{package}` |")]
    assert rows, f"docs/architecture.md has no table row for host package `{package}`"
    assert rows[0].count("|") >= 4 and rows[0].rstrip("| ").strip(), rows[0]


@pytest.mark.parametrize("module", host_modules())
def test_every_top_level_module_is_named(module):
    assert f"`{module}`" in doc_text(), f"docs/architecture.md does not name `{module}`"


@pytest.mark.parametrize("group", tree_groups())
def test_every_folder_and_tool_is_named(group):
    text = doc_text()
    named = f"`{group}" in text or f"{group}`" in text
    assert named, f"docs/architecture.md does not name `{group}`"


def test_the_data_flow_figure_exists_and_is_referenced():
    text = doc_text()
    match = re.search(r"!\[[^\]]*\]\((figures/[^)]+\.png)\)", text)
    assert match, "docs/architecture.md shows no figure"
    figure = DOC.parent / match.group(1)
    assert figure.is_file() and figure.stat().st_size > 10_000
