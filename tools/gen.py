"""Regenerate every generated file of the source tree, or check that none is stale.

    python tools/gen.py [ROOT]           # write what differs (ROOT: default, this checkout)
    python tools/gen.py [ROOT] --check   # list the stale files, exit 1 if there are any
    python tools/gen.py [ROOT] --only codegen,dynamics

Generators: codegen (C header, Python wire module), specgen (protocol/spec.md tables),
wire_vectors, table_vectors (protocol/vectors), dynamics (planning/dynamics/generated, sympy).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

TOOLS = Path(__file__).resolve().parent
if str(TOOLS) not in sys.path:
    sys.path.insert(0, str(TOOLS))

from ukgen.run import expected, generators, stale, write  # noqa: E402


# Parse the command line.
def parse_args(argv: list[str]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "root",
        nargs="?",
        type=Path,
        default=TOOLS.parent,
        help="the source tree (default: the checkout holding this script)",
    )
    ap.add_argument("--check", action="store_true", help="list stale files, write nothing")
    ap.add_argument("--only", default="", help=f"comma-separated: {', '.join(generators())}")
    return ap.parse_args(argv)


# Write or check; the exit status is 1 when --check finds stale files.
def main(argv: list[str] | None = None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    only = [n for n in args.only.split(",") if n] or None
    unknown = set(only or ()) - set(generators())
    if unknown:
        print(f"unknown generator(s): {', '.join(sorted(unknown))}", file=sys.stderr)
        return 2
    files = expected(args.root.resolve(), only)
    paths = stale(files) if args.check else write(files)
    for p in paths:
        print(f"{'stale' if args.check else 'wrote'}: {p.relative_to(args.root.resolve())}")
    if not paths:
        print(f"{len(files)} generated files up to date")
    return 1 if args.check and paths else 0


if __name__ == "__main__":
    sys.exit(main())
