"""Reading a mission's YAML sources, and showing their values in error messages.

A YAML document can be small on disk and huge once its aliases are expanded (`&a [*b, *b, …]`
nested a few levels deep: an "alias bomb"). Loading refuses a file over MAX_FILE_BYTES and a
document that expands, counting every alias as a full copy of what it names, to more than
MAX_EXPANDED_NODES nodes or MAX_EXPANDED_CHARS characters of scalars, or that refers to itself;
the count runs on the composed node graph (each distinct node once), before any value is built.
Messages show values through `show`, which writes at most SHOW_LIMIT characters, whatever the
value's size.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from uktool.errors import InputError

MAX_FILE_BYTES = 1_000_000  # a 10,000-waypoint mission is about 250 kB
MAX_EXPANDED_NODES = 100_000  # collections and scalars, aliases expanded
MAX_EXPANDED_CHARS = MAX_FILE_BYTES  # no more text than a file may hold without aliases
SHOW_LIMIT = 200  # longest excerpt of a value in a message
_ELLIPSIS = "…"


# A value as it appears in messages: Python's str() for small values, cut to at most `limit`
# characters (ending in "…") for large ones, without ever building the whole text.
def show(value: Any, limit: int = SHOW_LIMIT) -> str:
    if value is None:
        return "nothing"
    out: list[str] = []
    room = _write(value, out, limit + 1, set())
    text = "".join(out)
    return cut(text, limit) if room > 0 else text[: limit - len(_ELLIPSIS)] + _ELLIPSIS


# Plain text cut to at most `limit` characters (ending in "…" when cut).
def cut(text: str, limit: int = SHOW_LIMIT) -> str:
    return text if len(text) <= limit else text[: limit - len(_ELLIPSIS)] + _ELLIPSIS


# Append the text of `value` to `out` while `room` (characters) lasts; returns the room left.
def _write(value: Any, out: list[str], room: int, seen: set[int]) -> int:
    if room <= 0:
        return room
    if isinstance(value, str):
        text = repr(value[:room])
    elif isinstance(value, bool | float) or value is None:
        text = str(value)
    elif isinstance(value, int):  # str() refuses integers of more than 4,300 digits
        text = str(value) if value.bit_length() <= 13_000 else f"<{value.bit_length()}-bit integer>"
    elif isinstance(value, list | tuple | dict):
        return _write_collection(value, out, room, seen)
    else:
        text = str(value)[:room]
    out.append(text[:room])
    return room - len(text)


# The [..], (..) or {..} text of a collection, item by item while room lasts.
def _write_collection(value: Any, out: list[str], room: int, seen: set[int]) -> int:
    if id(value) in seen:  # a document that contains itself
        out.append("[...]")
        return room - 5
    seen = seen | {id(value)}
    opening, closing = (
        "{}" if isinstance(value, dict) else "()" if isinstance(value, tuple) else "[]"
    )
    out.append(opening)
    room -= 1
    items = value.items() if isinstance(value, dict) else value
    for i, item in enumerate(items):
        if room <= 0:
            return room
        if i:
            out.append(", ")
            room -= 2
        if isinstance(value, dict):
            room = _write(item[0], out, room, seen)
            out.append(": ")
            room = _write(item[1], out, room - 2, seen)
        else:
            room = _write(item, out, room, seen)
    if isinstance(value, tuple) and len(value) == 1:
        out.append(",")
        room -= 1
    out.append(closing)
    return room - 1


# The bytes of a file (at most MAX_FILE_BYTES); errors name the file.
def read_bytes(path: Path, source: str) -> bytes:
    try:
        with path.open("rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise InputError(source, "", f"cannot read the file ({exc.strerror})") from None
    if len(raw) > MAX_FILE_BYTES:
        raise InputError(
            source, "", f"the file is larger than {MAX_FILE_BYTES} bytes, the most a mission may be"
        )
    return raw


# Read a YAML file; errors name the file (and the line of a syntax error).
def read_yaml(path: Path, source: str) -> Any:
    return parse_yaml(read_bytes(path, source), source)


# Parse the bytes of a YAML document (UTF-8): composed, its expansion bounded, then built.
def parse_yaml(raw: bytes, source: str) -> Any:
    import yaml

    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(source, "", f"not UTF-8 text (byte {exc.start})") from None
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        check_expansion(node, source)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark else ""
        problem = getattr(exc, "problem", None) or "invalid YAML"
        raise InputError(source, "", f"{where}{cut(str(problem))}") from None
    except ValueError as exc:  # e.g. an integer of more than 4,300 digits
        raise InputError(source, "", f"a value YAML cannot read: {cut(str(exc))}") from None
    finally:
        loader.dispose()


# Refuse a composed document that expands (aliases as copies) past the bounds, or into itself;
# the error names the field (path of keys and indices) whose value first goes over. Each node's
# expanded size is computed once (post-order, no recursion), so the check is linear in the size
# of the file however many times its aliases multiply it.
def check_expansion(root: Any, source: str) -> None:
    import yaml

    size: dict[int, tuple[int, int]] = {}  # id(node) -> (nodes, scalar characters)
    on_path: set[int] = set()
    stack: list[tuple[Any, bool, str]] = [(root, False, "")]
    while stack:
        node, children_done, field = stack.pop()
        key = id(node)
        if children_done:
            on_path.discard(key)
            nodes, chars = 1, 0
            for child, _ in _children(node, field):
                n, c = size[id(child)]
                nodes, chars = nodes + n, chars + c
            size[key] = (nodes, chars)
            over = (
                f"{nodes} values, over the {MAX_EXPANDED_NODES}"
                if nodes > MAX_EXPANDED_NODES
                else f"{chars} characters, over the {MAX_EXPANDED_CHARS}"
                if chars > MAX_EXPANDED_CHARS
                else ""
            )
            if over:
                raise InputError(
                    source,
                    field or "(top level)",
                    f"line {_line(node)}: expands (each alias counted as a copy) to {over} "
                    "a mission may hold",
                )
            continue
        if key in size:
            continue
        if isinstance(node, yaml.ScalarNode):
            size[key] = (1, len(node.value))
            continue
        if key in on_path:
            raise InputError(
                source, field or "(top level)", f"line {_line(node)}: an alias refers to itself"
            )
        on_path.add(key)
        stack.append((node, True, field))
        todo = [(c, False, f) for c, f in _children(node, field) if id(c) not in size]
        stack.extend(reversed(todo))  # in document order: fields are named where they stand


# The child nodes of a composed YAML node (keys and values of a mapping), each with its field.
def _children(node: Any, field: str) -> list[tuple[Any, str]]:
    import yaml

    if isinstance(node, yaml.MappingNode):
        out = []
        for k, v in node.value:
            name = cut(k.value, 40) if isinstance(k, yaml.ScalarNode) else "(key)"
            out += [(k, field), (v, f"{field}.{name}" if field else name)]
        return out
    if isinstance(node, yaml.SequenceNode):
        return [(v, f"{field}[{i}]") for i, v in enumerate(node.value)]
    return []


# The 1-based line where a composed node starts.
def _line(node: Any) -> int:
    return node.start_mark.line + 1 if node.start_mark else 0
