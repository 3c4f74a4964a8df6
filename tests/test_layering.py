"""The package layering: every uktool module imports only what its package may import.

Data flows mission -> planning -> trajectory -> wire/device -> run log -> report. Each rule below
names, for the modules under a prefix, the uktool modules (prefixes) they may import; a module
may always import inside its own package. Imports are read with `ast`, at module level and inside
functions alike. The same rules are written in each package's __init__ docstring.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

import uktool

PACKAGE_DIR = Path(uktool.__file__).resolve().parent

ANY = "*"
# source prefix -> uktool prefixes it may import (besides its own package); most specific wins
ALLOWED: dict[str, tuple[str, ...]] = {
    "uktool": (),  # __init__: the version only
    "uktool.errors": (),
    "uktool.source_tree": ("uktool.errors",),
    "uktool.examples": ("uktool.errors", "uktool.source_tree"),
    "uktool.progress": (),
    "uktool.holders": (),
    "uktool.wire": ("uktool.errors",),
    "uktool.mission": ("uktool.errors", "uktool.wire.params"),
    "uktool.planning": ("uktool.errors", "uktool.progress", "uktool.mission"),
    "uktool.planning.dynamics": ("uktool.errors",),
    "uktool.trajectory": ("uktool.errors", "uktool.progress", "uktool.planning.motion"),
    "uktool.device": (
        "uktool",
        "uktool.errors",
        "uktool.progress",
        "uktool.holders",
        "uktool.source_tree",
        "uktool.wire",
        "uktool.mission",
        "uktool.planning",
        "uktool.trajectory",
    ),
    "uktool.sim": (
        "uktool",
        "uktool.errors",
        "uktool.progress",
        "uktool.holders",
        "uktool.source_tree",
        "uktool.wire",
        "uktool.trajectory",
        "uktool.world",
    ),
    "uktool.world": ("uktool.errors", "uktool.mission"),
    "uktool.track": (
        "uktool",
        "uktool.errors",
        "uktool.progress",
        "uktool.mission.source",
        "uktool.world.truth",
    ),
    "uktool.report": (
        "uktool.errors",
        "uktool.wire",
        "uktool.planning",
        "uktool.device.runlog",
        "uktool.world.truth",
    ),
    "uktool.export": (
        "uktool.errors",
        "uktool.wire",
        "uktool.planning",
        "uktool.device.runlog",
        "uktool.report",
        "uktool.world.truth",
    ),
    "uktool.calibrate": (
        "uktool.errors",
        "uktool.wire",
        "uktool.mission",
        "uktool.trajectory",
        "uktool.device",
        "uktool.world.truth",
    ),
    "uktool.trial": (
        "uktool",
        "uktool.errors",
        "uktool.source_tree",
        "uktool.wire",
        "uktool.mission",
        "uktool.planning",
        "uktool.trajectory",
        "uktool.device",
        "uktool.sim",
        "uktool.world",
        "uktool.report",
        "uktool.calibrate",
        "uktool.track",
    ),
    "uktool.teleop": ("uktool.errors", "uktool.wire", "uktool.mission", "uktool.device"),
    "uktool.live": (
        "uktool.errors",
        "uktool.wire",
        "uktool.device",
        "uktool.trajectory",
        "uktool.report.analysis",
    ),
    "uktool.commands": (ANY,),  # the top of the graph
    "uktool.cli": ("uktool", "uktool.errors", "uktool.progress", "uktool.commands"),
    "uktool.__main__": ("uktool.cli",),
}
# third-party package -> the only uktool prefixes that may import it (() = none)
EXTERNAL: dict[str, tuple[str, ...]] = {
    "click": ("uktool.commands", "uktool.cli"),
    "sympy": (),  # derivation lives in tools/ukgen; plans run from the generated modules
    "serial": ("uktool.device", "uktool.sim"),
    "matplotlib": ("uktool.report", "uktool.track.sheets"),
    "cv2": ("uktool.track", "uktool.commands"),  # the tracker's (commands: is it installed?)
    "mujoco": ("uktool.world.physics",),  # the truth world's physics, imported on demand
    "mcap": ("uktool.export.mcap_file",),  # `uktool export --mcap`, imported on demand
}


@dataclass(frozen=True)
class Import:
    """One import statement's target, where it is."""

    module: str  # the importing module, e.g. uktool.device.session
    target: str  # what it imports, e.g. uktool.wire.link or serial
    line: int


# The dotted name of a module file under the package directory.
def module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE_DIR.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


# Whether a dotted uktool name is a module or package of the source tree.
def is_module(name: str) -> bool:
    base = PACKAGE_DIR.parent.joinpath(*name.split("."))
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


# The absolute module an ImportFrom names (relative imports resolved against `module`).
def _from_base(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    if not node.level:
        return node.module or ""
    parts = module.split(".")
    keep = len(parts) - node.level + (1 if is_package else 0)
    return ".".join(parts[:keep] + ([node.module] if node.module else []))


# Every import in `source` (module level and inside functions), targets fully qualified.
def imports_of(source: str, module: str, is_package: bool = False) -> list[Import]:
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [Import(module, a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _from_base(node, module, is_package)
            for a in node.names:
                sub = f"{base}.{a.name}"
                target = sub if base.startswith("uktool") and is_module(sub) else base
                found.append(Import(module, target, node.lineno))
    return found


# Every import of every uktool module.
def all_imports() -> list[Import]:
    out = []
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        name = module_name(path)
        out += imports_of(path.read_text(encoding="utf-8"), name, path.name == "__init__.py")
    return out


# True when `name` is `prefix` or inside it.
def under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


# The rule (source prefix) that governs `module`: the most specific one.
def rule_for(module: str) -> str:
    return max((p for p in ALLOWED if under(module, p)), key=len)


# Whether `target` is one of the `allowed` prefixes ("uktool" alone: the root package only).
def permitted(target: str, allowed: tuple[str, ...]) -> bool:
    return any(a == ANY or target == a or (a != "uktool" and under(target, a)) for a in allowed)


# Why `imp` breaks a rule, or None when it is allowed.
def violation(imp: Import) -> str | None:
    top = imp.target.split(".")[0]
    if top == "uktool":
        rule = rule_for(imp.module)
        own = () if rule == "uktool" else (rule,)
        if permitted(imp.target, (*own, *ALLOWED[rule])):
            return None
        return f"{rule} may import only {', '.join(ALLOWED[rule]) or 'nothing of uktool'}"
    if top in EXTERNAL and not any(under(imp.module, p) for p in EXTERNAL[top]):
        return f"{top} may be imported only by {', '.join(EXTERNAL[top]) or 'no uktool module'}"
    return None


# "module:line imports target (reason)" for every import that breaks a rule.
def violations(imports: list[Import]) -> list[str]:
    return [
        f"{i.module}:{i.line} imports {i.target} ({why})"
        for i in imports
        if (why := violation(i)) is not None
    ]


def test_every_package_keeps_its_layer():
    assert violations(all_imports()) == []


def test_every_package_is_covered_by_a_rule_and_documents_it():
    packages = {module_name(p) for p in PACKAGE_DIR.rglob("__init__.py")}
    for pkg in packages:
        assert rule_for(pkg) in ALLOWED
        doc = ast.get_docstring(
            ast.parse(
                (PACKAGE_DIR.parent.joinpath(*pkg.split(".")) / "__init__.py").read_text(
                    encoding="utf-8"
                )
            )
        )
        assert doc, f"{pkg}/__init__.py has no docstring"
        if pkg.count(".") == 1 and pkg != "uktool.commands":
            assert "May import" in doc, f"{pkg}: the docstring states no import rule"


@pytest.mark.parametrize(
    ("module", "source", "broken"),
    [
        ("uktool.sim.emulator", "from uktool.device.session import Device", True),
        ("uktool.sim.emulator", "def f():\n    from uktool.device import session", True),
        ("uktool.wire.codec", "from uktool.mission.load import load_mission", True),
        ("uktool.mission.load", "from uktool.wire.link import Link", True),
        ("uktool.mission.load", "from ..device import ports", True),
        ("uktool.planning.planner", "import uktool.sim.avr", True),
        ("uktool.planning.dynamics.cases", "from uktool.mission.model import Mission", True),
        ("uktool.report.html", "from uktool.device.session import Device", True),
        ("uktool.trajectory.compiler", "from uktool.planning.planner import plan", True),
        ("uktool.device.session", "from uktool.sim.urlhandler import register", True),
        ("uktool.device.session", "import click", True),
        ("uktool.planning.planner", "import sympy as sp", True),
        ("uktool.planning.planner", "from uktool.mission.model import Mission", False),
        ("uktool.device.upload", "from uktool.planning.planner import plan", False),
        ("uktool.report.html", "from uktool.device.runlog import RunLog", False),
        ("uktool.report.truth", "from uktool.world.truth import read_truth", False),
        ("uktool.report.truth", "from uktool.world.model import World", True),
        ("uktool.world.truth", "from uktool.report.truth import TruthReport", True),
        ("uktool.mission.load", "from uktool.wire.params import controller_to_raw", False),
        ("uktool.commands.run", "import click\nfrom uktool.sim import avr", False),
        ("uktool.teleop.loop", "from uktool.sim.emulator import SimDevice", True),
        ("uktool.teleop.loop", "import click", True),
        ("uktool.teleop.loop", "from uktool.device.session import Device", False),
        ("uktool.live.model", "from uktool.report.analysis import odometry", False),
        ("uktool.live.model", "from uktool.report.html import field_json", True),
        ("uktool.live.server", "import click", True),
    ],
)
def test_a_broken_rule_is_caught(module, source, broken):
    assert bool(violations(imports_of(source, module))) is broken
