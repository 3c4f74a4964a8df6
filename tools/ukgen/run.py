"""Run every generator against a source tree: write the outputs, or list the stale ones."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

Outputs = dict[Path, str]


# The generators in the order they run: name -> outputs(root).
def generators() -> dict[str, Callable[[Path], Outputs]]:
    from ukgen import codegen, specgen, table_vectors, wire_vectors
    from ukgen.dynamics import derive

    return {
        "codegen": codegen.outputs,
        "specgen": specgen.outputs,
        "wire_vectors": wire_vectors.outputs,
        "table_vectors": table_vectors.outputs,
        "dynamics": derive.outputs,
    }


# Every generated file's path under `root` and the text it must have.
def expected(root: Path, only: list[str] | None = None) -> Outputs:
    out: Outputs = {}
    for name, outputs in generators().items():
        if only is None or name in only:
            out.update(outputs(root))
    return out


# The paths whose text on disk differs from `files` (missing files included).
def stale(files: Outputs) -> list[Path]:
    return [
        p for p, text in files.items() if not p.is_file() or p.read_text(encoding="utf-8") != text
    ]


# Write the files that differ; returns the paths written.
def write(files: Outputs) -> list[Path]:
    changed = stale(files)
    for path in changed:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(files[path], encoding="utf-8")
    return changed
