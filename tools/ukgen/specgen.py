"""Markdown tables for protocol/spec.md, rendered from the definition between GENERATED markers."""

from __future__ import annotations

import re
from pathlib import Path

from ukgen.definition import Definition, MessageDef, definition_path, load

KIND_TEXT = {
    "REQUEST": "host → device, request",
    "REPLY": "device → host, reply",
    "ASYNC": "device → host, async",
}


# Wire size of a frame carrying `payload_len` payload bytes.
def wire_len(payload_len: int) -> int:
    """Bytes on the wire: COBS(type, seq, payload, crc16) + delimiter."""
    body = 2 + payload_len + 2
    return body + 1 + body // 254 + 1


# One message as a heading line and a field table.
def _message(m: MessageDef) -> list[str]:
    lens = f"{m.min_len}" if m.min_len == m.max_len else f"{m.min_len}–{m.max_len}"
    wire = (
        f"{wire_len(m.min_len)}"
        if m.min_len == m.max_len
        else f"{wire_len(m.min_len)}–{wire_len(m.max_len)}"
    )
    reply = f"; reply {m.reply}" if m.reply else ""
    reply += "; read-only" if m.read_only else ""
    reply += "; served without a session" if m.sessionless else ""
    out = [
        f"### {m.name} (0x{m.id:02X})",
        "",
        f"{KIND_TEXT[m.kind]}{reply}; payload {lens} bytes, {wire} on the wire. {m.doc}",
        "",
    ]
    if not m.fields:
        return [*out, "No payload.", ""]
    out += ["| offset | field | type | unit | meaning |", "| --- | --- | --- | --- | --- |"]
    for f in m.fields:
        kind = f"bytes[{f.min_len}..{f.size}]" if f.type == "bytes" else f.type
        extra = f" ({f.enum})" if f.enum else f" (flags {f.flags})" if f.flags else ""
        out.append(f"| {f.offset} | `{f.name}` | {kind} | {f.unit or ''} | {f.doc}{extra} |")
    return [*out, ""]


# All messages, then the code tables.
def _messages(d: Definition) -> list[str]:
    out: list[str] = []
    for m in d.messages:
        out += _message(m)
    for e in d.enums:
        if e.name in ("msg_kind", "state"):
            continue
        out += [
            f"### `{e.name}` codes ({e.type})",
            "",
            "| value | name | meaning |",
            "| --- | --- | --- |",
        ]
        out += [f"| {v} | `{n}` | {doc} |" for n, v, doc in e.values]
        out.append("")
    for f in d.flags:
        out += [
            f"### `{f.name}` bits ({f.type})",
            "",
            "| bit | mask | name | meaning |",
            "| --- | --- | --- | --- |",
        ]
        out += [
            f"| {b} | 0x{1 << b:0{2 if f.type == 'u8' else 4}X} | `{n}` | {doc} |"
            for n, b, doc in f.values
        ]
        out.append("")
    return out


# The state list.
def _states(d: Definition) -> list[str]:
    out = ["| value | state | meaning |", "| --- | --- | --- |"]
    out += [f"| {v} | `{n}` | {doc} |" for n, v, doc in d.enum("state").values]
    return out


# The request x state legality table.
def _legality(d: Definition) -> list[str]:
    states = [n for n, _, _ in d.enum("state").values]
    out = ["| request | " + " | ".join(states) + " |", "| --- " * (len(states) + 1) + "|"]
    for name, row in d.legality.items():
        out.append(f"| {name} | " + " | ".join(row) + " |")
    return out


# The parameter table.
def _params(d: Definition) -> list[str]:
    out = [
        "| id | name | type | format | unit | min | max | default | meaning |",
        "| --- " * 9 + "|",
    ]
    for p in d.params:
        names = ", ".join(f"`{n}` = {v}" for n, v in p.values)
        doc = f"{p.doc} (values: {names})" if names else p.doc
        out.append(
            f"| {p.id} | `{p.name}` | {p.type} | {p.format or ''} | {p.unit} | {p.min} "
            f"| {p.max} | {p.default} | {doc} |"
        )
    return out


# Replace each GENERATED section of the spec text with freshly rendered tables.
def render_spec(d: Definition, text: str) -> str:
    """spec.md with its GENERATED sections rewritten (the prose around them is kept)."""
    sections = {"states": _states, "legality": _legality, "messages": _messages, "params": _params}

    def fill(match: re.Match[str]) -> str:
        name = match.group(1)
        body = "\n".join(sections[name](d)).rstrip("\n")
        return f"<!-- BEGIN GENERATED: {name} -->\n{body}\n<!-- END GENERATED -->"

    pattern = r"<!-- BEGIN GENERATED: (\w+) -->.*?<!-- END GENERATED -->"
    return re.sub(pattern, fill, text, flags=re.DOTALL)


# protocol/spec.md under `root`, whose GENERATED sections come from the definition.
def spec_path(root: Path) -> Path:
    """Path of the prose specification."""
    return root / "protocol" / "spec.md"


# spec.md's path and its text with fresh GENERATED sections (the prose is read from the tree).
def outputs(root: Path) -> dict[Path, str]:
    """protocol/spec.md: path -> text."""
    path = spec_path(root)
    return {path: render_spec(load(definition_path(root)), path.read_text(encoding="utf-8"))}
