"""Load and check protocol/uktool-protocol.yaml: the one definition of the wire contract.

Used by the generators in this folder (and by the test that proves the generated files are
fresh); the codec itself runs from the generated module (uktool.wire.generated) and never reads
YAML.
"""

from __future__ import annotations

import json
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uktool.errors import InputError

SCALAR_SIZES = {"u8": 1, "i8": 1, "u16": 2, "i16": 2, "u32": 4, "i32": 4}
SCALAR_RANGES = {
    "u8": (0, 0xFF),
    "i8": (-0x80, 0x7F),
    "u16": (0, 0xFFFF),
    "i16": (-0x8000, 0x7FFF),
    "u32": (0, 0xFFFFFFFF),
    "i32": (-0x80000000, 0x7FFFFFFF),
}
KINDS = ("REQUEST", "REPLY", "ASYNC")


# Path of the definition in the source tree rooted at `root`.
def definition_path(root: Path) -> Path:
    """protocol/uktool-protocol.yaml under `root`."""
    return root / "protocol" / "uktool-protocol.yaml"


@dataclass(frozen=True)
class FieldDef:
    """One payload field: scalar with a fixed offset, or trailing variable `bytes`."""

    name: str
    type: str
    offset: int
    size: int  # bytes for scalars; the maximum length for `bytes`
    min_len: int = 0  # `bytes` only: fewest bytes allowed
    enum: str | None = None
    flags: str | None = None
    unit: str | None = None
    doc: str = ""


@dataclass(frozen=True)
class MessageDef:
    """One message: id, direction kind, the reply it expects and its payload layout."""

    name: str
    id: int
    kind: str
    reply: str | None
    fields: tuple[FieldDef, ...]
    min_len: int  # smallest legal payload length
    max_len: int  # largest legal payload length
    doc: str = ""
    read_only: bool = False  # changes nothing; executed again when duplicated
    sessionless: bool = False  # served before a matching HELLO


@dataclass(frozen=True)
class EnumDef:
    """A named set of integer codes with a storage type."""

    name: str
    type: str
    values: tuple[tuple[str, int, str], ...]  # (name, value, doc)
    doc: str = ""


@dataclass(frozen=True)
class ParamDef:
    """A device parameter: id, storage type, unit, range, default."""

    id: int
    name: str
    type: str
    unit: str
    min: int
    max: int
    default: int
    format: str | None = None
    doc: str = ""
    values: tuple[tuple[str, int], ...] = ()  # symbolic names of raw values, e.g. ("l298n", 0)


@dataclass(frozen=True)
class Definition:
    """The whole checked definition plus its schema hash."""

    protocol: dict[str, Any]
    link: dict[str, Any]
    constants: tuple[tuple[str, int, str], ...]
    enums: tuple[EnumDef, ...]
    flags: tuple[EnumDef, ...]  # values are bit numbers
    messages: tuple[MessageDef, ...]
    params: tuple[ParamDef, ...]
    legality: dict[str, tuple[str, ...]]  # message name -> one entry per state
    schema_hash: int

    def message(self, name: str) -> MessageDef:
        """The message with this name."""
        return next(m for m in self.messages if m.name == name)

    def enum(self, name: str) -> EnumDef:
        """The enum with this name."""
        return next(e for e in self.enums if e.name == name)


# Strip every `doc` key, recursively, for the canonical form.
def _strip_docs(node: Any) -> Any:
    if isinstance(node, dict):
        return {k: _strip_docs(v) for k, v in node.items() if k != "doc"}
    if isinstance(node, list):
        return [_strip_docs(v) for v in node]
    return node


# CRC-32 of the canonical JSON of the parsed document without docs.
def schema_hash_of(doc: dict[str, Any]) -> int:
    """The schema hash: CRC-32 of the doc-less definition as compact sorted ASCII JSON."""
    canon = json.dumps(_strip_docs(doc), sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return zlib.crc32(canon.encode("ascii")) & 0xFFFFFFFF


# Lay out one message's fields and check them.
def _message(src: str, i: int, raw: dict[str, Any], max_payload: int) -> MessageDef:
    where = f"messages[{i}]"
    try:
        name, mid, kind = str(raw["name"]), int(raw["id"]), str(raw["kind"])
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(src, where, f"needs name, id and kind ({exc})") from None
    if kind not in KINDS:
        raise InputError(src, f"{where}.kind", f"must be one of {KINDS}, got {kind!r}")
    fields: list[FieldDef] = []
    offset = 0
    raw_fields = raw.get("fields") or []
    for j, f in enumerate(raw_fields):
        fw = f"{where}.fields[{j}]"
        ftype = str(f.get("type"))
        common = dict(
            name=str(f["name"]),
            type=ftype,
            offset=offset,
            enum=f.get("enum"),
            flags=f.get("flags"),
            unit=f.get("unit"),
            doc=str(f.get("doc", "")),
        )
        if ftype == "bytes":
            if j != len(raw_fields) - 1:
                raise InputError(src, fw, "a bytes field must be the last field")
            size = int(f["max"])
            fields.append(FieldDef(size=size, min_len=int(f.get("min", 0)), **common))
        elif ftype in SCALAR_SIZES:
            size = SCALAR_SIZES[ftype]
            fields.append(FieldDef(size=size, **common))
        else:
            raise InputError(src, f"{fw}.type", f"unknown type {ftype!r}")
        offset += size
    if offset > max_payload:
        raise InputError(src, where, f"payload of {name} is {offset} bytes, over {max_payload}")
    variable = bool(fields) and fields[-1].type == "bytes"
    min_len = offset - fields[-1].size + fields[-1].min_len if variable else offset
    return MessageDef(
        name,
        mid,
        kind,
        raw.get("reply"),
        tuple(fields),
        min_len,
        offset,
        str(raw.get("doc", "")),
        bool(raw.get("read_only", False)),
        bool(raw.get("sessionless", False)),
    )


# Read a named enum or flag set.
def _enum(name: str, raw: dict[str, Any], key: str) -> EnumDef:
    vals = tuple((str(v["name"]), int(v[key]), str(v.get("doc", ""))) for v in raw[key + "s"])
    return EnumDef(name, str(raw["type"]), vals, str(raw.get("doc", "")))


# Check that ids and names are unique and references resolve.
def _check(src: str, d: Definition) -> None:
    for label, items in (
        ("messages", [(m.name, m.id) for m in d.messages]),
        ("params", [(p.name, p.id) for p in d.params]),
    ):
        names = [n for n, _ in items]
        ids = [i for _, i in items]
        for n in names:
            if names.count(n) > 1:
                raise InputError(src, label, f"duplicate name {n!r}")
        for i in ids:
            if ids.count(i) > 1:
                raise InputError(src, label, f"duplicate id {i}")
    known = {m.name for m in d.messages}
    for m in d.messages:
        if m.reply is not None and m.reply not in known:
            raise InputError(src, f"messages.{m.name}.reply", f"unknown message {m.reply!r}")
    errors = {v[0] for v in d.enum("error").values}
    states = d.enum("state").values
    for m in d.messages:
        if m.kind == "REQUEST" and m.name not in d.legality:
            raise InputError(src, "legality", f"no row for request {m.name}")
    for name, row in d.legality.items():
        if name not in known:
            raise InputError(src, f"legality.{name}", "not a message")
        if len(row) != len(states):
            raise InputError(
                src, f"legality.{name}", f"needs {len(states)} entries, got {len(row)}"
            )
        for cell in row:
            if cell not in ("ok", "noop") and cell not in errors:
                raise InputError(src, f"legality.{name}", f"unknown outcome {cell!r}")
    for p in d.params:
        lo, hi = SCALAR_RANGES[p.type]
        wire_lo, wire_hi = SCALAR_RANGES["i32"]  # every value travels as i32
        if not (max(lo, wire_lo) <= p.min <= p.default <= p.max <= min(hi, wire_hi)):
            raise InputError(src, f"params.{p.name}", "needs type range <= min <= default <= max")
        for vname, v in p.values:
            if not p.min <= v <= p.max:
                raise InputError(src, f"params.{p.name}.values.{vname}", f"{v} is out of range")


# Parse and check a definition document already loaded from YAML.
def build(doc: dict[str, Any], src: str = "uktool-protocol.yaml") -> Definition:
    """Turn the parsed YAML document into a checked Definition."""
    proto = doc["protocol"]
    messages = tuple(
        _message(src, i, m, int(proto["max_payload_bytes"])) for i, m in enumerate(doc["messages"])
    )
    params = tuple(
        ParamDef(
            int(p["id"]),
            str(p["name"]),
            str(p["type"]),
            str(p.get("unit", "")),
            int(p["min"]),
            int(p["max"]),
            int(p["default"]),
            p.get("format"),
            str(p.get("doc", "")),
            tuple((str(k), int(v)) for k, v in (p.get("values") or {}).items()),
        )
        for p in doc["params"]
    )
    d = Definition(
        protocol=dict(proto),
        link=dict(doc["link"]),
        constants=tuple(
            (str(c["name"]), int(c["value"]), str(c.get("doc", "")))
            for c in doc.get("constants", [])
        ),
        enums=tuple(_enum(n, e, "value") for n, e in doc["enums"].items()),
        flags=tuple(_enum(n, f, "bit") for n, f in doc["flags"].items()),
        messages=messages,
        params=params,
        legality={str(k): tuple(str(c) for c in v) for k, v in doc["legality"].items()},
        schema_hash=schema_hash_of(doc),
    )
    _check(src, d)
    return d


# Load the definition from a YAML file.
def load(path: Path) -> Definition:
    """Read and check the definition file."""
    import yaml

    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise InputError(str(path), "", f"cannot read definition: {exc}") from None
    try:
        return build(doc, str(path))
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(str(path), "", f"malformed definition: {exc!r}") from None
