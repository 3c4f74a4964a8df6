"""Generate firmware/include/uk_protocol.h and host/uktool/wire/generated.py.

Both come from protocol/uktool-protocol.yaml; `python tools/gen.py ROOT` writes them (with
--check, lists them when stale).
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from pprint import pformat

from ukgen.definition import Definition, EnumDef, definition_path, load

CPP_TYPES = {
    "u8": "uint8_t",
    "i8": "int8_t",
    "u16": "uint16_t",
    "i16": "int16_t",
    "u32": "uint32_t",
    "i32": "int32_t",
}
PARAM_TYPE_CODES = {"u8": 0, "i8": 1, "u16": 2, "i16": 3, "u32": 4, "i32": 5}
PY_ENUM_NAMES = {
    "error": "ErrorCode",
    "event": "EventCode",
    "fault": "Fault",
    "telemetry": "TelemetryFlag",
}
OUTCOME_NOOP = 0xFE
BANNER = "GENERATED from protocol/uktool-protocol.yaml by tools/ukgen/codegen.py; do not edit."


# Paths of the generated files in the source tree rooted at `root`.
def output_paths(root: Path) -> tuple[Path, Path]:
    """(C++ header, Python module) paths under `root`."""
    return (
        root / "firmware" / "include" / "uk_protocol.h",
        root / "host" / "uktool" / "wire" / "generated.py",
    )


# CamelCase name of an enum for the C++ side.
def _camel(name: str) -> str:
    return "".join(part.capitalize() for part in name.split("_"))


# Smallest unsigned C++ type that holds n.
def _uint_for(n: int) -> str:
    return "uint8_t" if n <= 0xFF else "uint16_t" if n <= 0xFFFF else "uint32_t"


# C++ literal for an int32 value (INT32_MIN cannot be written directly).
def _i32(v: int) -> str:
    return "(-2147483647 - 1)" if v == -0x80000000 else str(v)


# The C++ enum class for one definition enum.
def _cpp_enum(e: EnumDef) -> list[str]:
    out = [f"// {e.doc}", f"enum class {_camel(e.name)} : {CPP_TYPES[e.type]} {{"]
    out += [f"    {n} = {v},  // {doc}" for n, v, doc in e.values]
    out += ["};", f"constexpr uint8_t {e.name.upper()}_COUNT = {len(e.values)};", ""]
    return out


# Bit masks of one flag set, in their own namespace.
def _cpp_flags(f: EnumDef) -> list[str]:
    t = CPP_TYPES[f.type]
    out = [f"// {f.doc}", f"namespace {f.name}_bit {{"]
    out += [f"constexpr {t} {n} = {t}(1u << {b});  // {doc}" for n, b, doc in f.values]
    return [*out, "}", ""]


# Offsets and lengths of every message, one namespace per message.
def _cpp_layouts(d: Definition) -> list[str]:
    out = ["// Message layouts: offsets are from the first payload byte (after type and seq)."]
    out.append("namespace msg {")
    for m in d.messages:
        out.append(f"// {m.name} ({m.kind.lower()}): {m.doc}")
        out.append(f"namespace {m.name.lower()} {{")
        out.append(f"constexpr uint8_t ID = 0x{m.id:02X};")
        out.append(f"constexpr uint8_t LEN_MIN = {m.min_len};")
        out.append(f"constexpr uint8_t LEN_MAX = {m.max_len};")
        if m.kind == "REQUEST":
            out.append(f"constexpr bool READ_ONLY = {str(m.read_only).lower()};")
            out.append(f"constexpr bool SESSIONLESS = {str(m.sessionless).lower()};")
        for f in m.fields:
            out.append(
                f"constexpr uint8_t OFF_{f.name.upper()} = {f.offset};  // {f.type}"
                + (f" [{f.min_len}..{f.size}]" if f.type == "bytes" else "")
                + (f" {f.unit}" if f.unit else "")
            )
        out.append("}")
    return [*out, "}  // namespace msg", ""]


# Parameter ids and the min/max/default table as plain const arrays.
def _cpp_params(d: Definition) -> list[str]:
    n = len(d.params)
    out = [
        "// Parameters: ids, and plain arrays indexed 0..PARAM_COUNT-1 in id order.",
        f"constexpr uint8_t PARAM_COUNT = {n};",
        "namespace param {",
    ]
    out += [f"constexpr uint8_t {p.name.upper()} = {p.id};  // {p.type} {p.unit}" for p in d.params]
    out += ["}", "// Storage type codes used in PARAM_TYPE."]
    out += [
        "enum class ParamType : uint8_t { "
        + ", ".join(f"{k.upper()} = {v}" for k, v in PARAM_TYPE_CODES.items())
        + " };"
    ]
    arrays = (
        ("uint8_t", "PARAM_ID", [str(p.id) for p in d.params]),
        ("uint8_t", "PARAM_TYPE", [str(PARAM_TYPE_CODES[p.type]) for p in d.params]),
        ("int32_t", "PARAM_MIN", [_i32(p.min) for p in d.params]),
        ("int32_t", "PARAM_MAX", [_i32(p.max) for p in d.params]),
        ("int32_t", "PARAM_DEFAULT", [_i32(p.default) for p in d.params]),
    )
    for t, name, vals in arrays:
        out.append(f"const {t} {name}[PARAM_COUNT] UK_PROGMEM = {{{', '.join(vals)}}};")
    for p in d.params:
        if p.values:
            out.append(f"// Symbolic values of parameter {p.name}.")
            out.append(f"namespace {p.name}_value {{")
            out += [f"constexpr uint8_t {n.upper()} = {v};" for n, v in p.values]
            out.append("}")
    return [*out, ""]


# The request x state table and its lookup function.
def _cpp_legality(d: Definition) -> list[str]:
    states = [v[0] for v in d.enum("state").values]
    errors = {n: v for n, v, _ in d.enum("error").values}
    reqs = [m for m in d.messages if m.kind == "REQUEST"]
    out = [
        f"// Request legality: OUTCOME_OK executes, OUTCOME_NOOP acks without effect, other "
        f"values are the Error to NAK with. Columns: {', '.join(states)}.",
        "constexpr uint8_t OUTCOME_OK = 0;",
        f"constexpr uint8_t OUTCOME_NOOP = 0x{OUTCOME_NOOP:02X};",
        f"constexpr uint8_t REQUEST_COUNT = {len(reqs)};",
        "const uint8_t REQUEST_TYPES[REQUEST_COUNT] UK_PROGMEM = {"
        + ", ".join(f"0x{m.id:02X}" for m in reqs)
        + "};",
        "// Payload length limits of each request, in REQUEST_TYPES order.",
        "const uint8_t REQUEST_LEN_MIN[REQUEST_COUNT] UK_PROGMEM = {"
        + ", ".join(str(m.min_len) for m in reqs)
        + "};",
        "const uint8_t REQUEST_LEN_MAX[REQUEST_COUNT] UK_PROGMEM = {"
        + ", ".join(str(m.max_len) for m in reqs)
        + "};",
        "const uint8_t LEGALITY[REQUEST_COUNT][STATE_COUNT] UK_PROGMEM = {",
    ]
    for m in reqs:
        cells = [
            0 if c == "ok" else OUTCOME_NOOP if c == "noop" else errors[c]
            for c in d.legality[m.name]
        ]
        out.append("    {" + ", ".join(f"{c}" for c in cells) + f"}},  // {m.name}")
    out += [
        "};",
        "",
        "// Define UK_READ_U8 as pgm_read_byte before including this header when UK_PROGMEM is",
        "// PROGMEM.",
        "#ifndef UK_READ_U8",
        "#define UK_READ_U8(p) (*(p))",
        "#endif",
        "",
        "// Row of a request type in the request tables above (REQUEST_COUNT if none): a search of",
        "// REQUEST_TYPES, which costs no RAM where a switch would become a lookup array.",
        "inline uint8_t request_index(uint8_t type) {",
        "    uint8_t i = 0;",
        "    while (i < REQUEST_COUNT && UK_READ_U8(&REQUEST_TYPES[i]) != type) ++i;",
        "    return i;",
        "}",
        "",
    ]
    for flag, label in (
        ("read_only", "changes nothing (executed again when duplicated)"),
        ("sessionless", "is served before a matching HELLO"),
    ):
        names = [m for m in reqs if getattr(m, flag)]
        out += [
            f"// True if the request type {label}.",
            f"inline bool is_{flag}(uint8_t type) {{",
            "    return " + " || ".join(f"type == 0x{m.id:02X}" for m in names) + ";",
            "}",
            "",
        ]
    return out


# Little-endian helpers the firmware can use on payload bytes.
def _cpp_helpers() -> list[str]:
    return [
        "// Little-endian field access on payload bytes (no alignment or packing assumed).",
        "inline uint16_t get_u16(const uint8_t* p) {",
        "    return uint16_t(p[0] | (uint16_t(p[1]) << 8));",
        "}",
        "inline uint32_t get_u32(const uint8_t* p) {",
        "    return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) |",
        "           (uint32_t(p[3]) << 24);",
        "}",
        "inline int16_t get_i16(const uint8_t* p) { return int16_t(get_u16(p)); }",
        "inline int32_t get_i32(const uint8_t* p) { return int32_t(get_u32(p)); }",
        "inline void put_u16(uint8_t* p, uint16_t v) {",
        "    p[0] = uint8_t(v);",
        "    p[1] = uint8_t(v >> 8);",
        "}",
        "inline void put_u32(uint8_t* p, uint32_t v) {",
        "    p[0] = uint8_t(v);",
        "    p[1] = uint8_t(v >> 8);",
        "    p[2] = uint8_t(v >> 16);",
        "    p[3] = uint8_t(v >> 24);",
        "}",
        "inline void put_i16(uint8_t* p, int16_t v) { put_u16(p, uint16_t(v)); }",
        "inline void put_i32(uint8_t* p, int32_t v) { put_u32(p, uint32_t(v)); }",
        "",
    ]


# Render the whole C++ header.
def render_cpp(d: Definition) -> str:
    """The text of firmware/include/uk_protocol.h."""
    p, lk = d.protocol, d.link
    out = [
        f"// {BANNER}",
        f"// Schema hash 0x{d.schema_hash:08X}. See protocol/spec.md.",
        "#ifndef UK_PROTOCOL_H",
        "#define UK_PROTOCOL_H",
        "",
        "#include <stdint.h>",
        "",
        "// Define UK_PROGMEM as PROGMEM before including this header to keep tables in flash.",
        "#ifndef UK_PROGMEM",
        "#define UK_PROGMEM",
        "#endif",
        "",
        "namespace uk {",
        "namespace proto {",
        "",
        f"constexpr uint8_t PROTOCOL_VERSION = {p['version']};",
        f"constexpr uint32_t SCHEMA_HASH = 0x{d.schema_hash:08X}u;",
        f"constexpr uint32_t BAUD = {p['baud']}u;",
        "// Largest frame on the wire (delimiter included) and body (type, seq, payload, CRC).",
        f"constexpr uint8_t MAX_FRAME_BYTES = {p['max_frame_bytes']};",
        f"constexpr uint8_t MAX_BODY_BYTES = {p['max_body_bytes']};",
        f"constexpr uint8_t HEADER_BYTES = {p['header_bytes']};",
        f"constexpr uint8_t CRC_BYTES = {p['crc_bytes']};",
        f"constexpr uint8_t MAX_PAYLOAD_BYTES = {p['max_payload_bytes']};",
        f"constexpr uint8_t DELIMITER = {p['delimiter']};",
        "constexpr uint8_t OFF_TYPE = 0;  // body byte offsets",
        "constexpr uint8_t OFF_SEQ = 1;",
        "constexpr uint8_t OFF_PAYLOAD = 2;",
        "// CRC-16/MCRF4XX (avr-libc _crc_ccitt_update) and CRC-32/ISO-HDLC (zlib).",
        f"constexpr uint16_t CRC16_INIT = 0x{p['crc16']['init']:04X};",
        f"constexpr uint16_t CRC16_POLY_REFLECTED = 0x{p['crc16']['poly_reflected']:04X};",
        f"constexpr uint16_t CRC16_CHECK = 0x{p['crc16']['check']:04X};",
        f"constexpr uint32_t CRC32_POLY_REFLECTED = 0x{p['crc32']['poly_reflected']:08X}u;",
        f"constexpr uint32_t CRC32_CHECK = 0x{p['crc32']['check']:08X}u;",
        "",
    ]
    for key in ("max_window_frames", "rto_min_ms", "rto_max_ms", "retries", "boot_wait_ms"):
        out.append(f"constexpr {_uint_for(int(lk[key]))} LINK_{key.upper()} = {lk[key]};")
    out.append("")
    for name, value, doc in d.constants:
        out.append(f"constexpr int32_t {name} = {value};  // {doc}")
    out.append("")
    for e in d.enums:
        if e.name == "msg_kind":
            continue
        out += _cpp_enum(e)
    out.append("// Message type ids (body byte 0).")
    out.append("enum class MsgType : uint8_t {")
    out += [f"    {m.name} = 0x{m.id:02X},  // {m.kind.lower()}" for m in d.messages]
    out += ["};", ""]
    for f in d.flags:
        out += _cpp_flags(f)
    out += _cpp_layouts(d) + _cpp_params(d) + _cpp_legality(d) + _cpp_helpers()
    out += ["}  // namespace proto", "}  // namespace uk", "", "#endif  // UK_PROTOCOL_H", ""]
    return "\n".join(out)


# Python source for one IntEnum / IntFlag class.
def _py_enum(e: EnumDef, flag: bool) -> list[str]:
    cls = PY_ENUM_NAMES.get(e.name, _camel(e.name))
    base = "IntFlag" if flag else "IntEnum"
    doc = textwrap.fill(f"{e.doc}.", width=92, subsequent_indent="    ")
    out = ["", "", f"class {cls}({base}):", f'    """{doc}"""', ""]
    for n, v, _doc in e.values:
        out.append(f"    {n} = {1 << v if flag else v}")
    return out


# A frozen dataclass per message, and the type id -> class map.
def _py_classes(d: Definition) -> list[str]:
    out: list[str] = []
    for m in d.messages:
        doc = textwrap.fill(f"{m.name}: {m.doc}", width=92, subsequent_indent="    ")
        out += [
            "",
            "",
            "@dataclass(frozen=True)",
            f"class {_camel(m.name.lower())}:",
            f'    """{doc}"""',
            "",
            f"    TYPE: ClassVar[int] = 0x{m.id:02X}",
            f"    NAME: ClassVar[str] = {m.name!r}",
            f"    KIND: ClassVar[str] = {m.kind!r}",
        ]
        for f in m.fields:
            out.append(f"    {f.name}: {'bytes' if f.type == 'bytes' else 'int'}")
    out += ["", "", "MESSAGE_CLASSES: dict[int, type] = {"]
    out += [f"    0x{m.id:02X}: {_camel(m.name.lower())}," for m in d.messages]
    return [*out, "}"]


# Render the whole Python module.
def render_py(d: Definition) -> str:
    """The text of host/uktool/wire/generated.py."""
    out = [
        f'"""{BANNER}"""',
        "",
        "from __future__ import annotations",
        "",
        "from dataclasses import dataclass",
        "from enum import IntEnum, IntFlag",
        "from typing import Any, ClassVar",
        "",
        f"PROTOCOL_VERSION = {d.protocol['version']}",
        f"SCHEMA_HASH = 0x{d.schema_hash:08X}",
        f"PROTOCOL: dict[str, Any] = {pformat(d.protocol, width=90, sort_dicts=False)}",
        f"LINK: dict[str, int] = {pformat(d.link, width=90, sort_dicts=False)}",
    ]
    out += [f"{name} = {value}" for name, value, _ in d.constants]
    for e in d.enums:
        out += _py_enum(e, flag=False)
    out += ["", "", "class MsgType(IntEnum):", '    """Message type ids (body byte 0)."""', ""]
    out += [f"    {m.name} = 0x{m.id:02X}" for m in d.messages]
    for f in d.flags:
        out += _py_enum(f, flag=True)
    out += [
        "",
        "",
        "# name -> (id, kind, reply, min_len, max_len, fields, read_only,",
        "#         sessionless); field = (name, type, offset, size, min_len, enum, flags)",
        "MESSAGES = {",
    ]
    for m in d.messages:
        fields = tuple(
            (f.name, f.type, f.offset, f.size, f.min_len, f.enum, f.flags) for f in m.fields
        )
        out.append(
            f"    {m.name!r}: (0x{m.id:02X}, {m.kind!r}, {m.reply!r}, {m.min_len}, {m.max_len}, ("
        )
        out += [f"        {fd!r}," for fd in fields]
        out.append(f"    ), {m.read_only!r}, {m.sessionless!r}),")
    out += ["}"]
    out += _py_classes(d)
    out += ["", "# (id, name, type, unit, min, max, default, format)", "PARAMS = ("]
    out += [
        f"    {(p.id, p.name, p.type, p.unit, p.min, p.max, p.default, p.format)!r},"
        for p in d.params
    ]
    out += [")", "", "# parameter name -> {symbolic name: raw value}, where values have names"]
    out += ["PARAM_VALUES: dict[str, dict[str, int]] = {"]
    out += [f"    {p.name!r}: {dict(p.values)!r}," for p in d.params if p.values]
    out += [
        "}",
        "",
        "# request name -> outcome per State value: 'ok', 'noop' or an ErrorCode name",
        "LEGALITY = {",
    ]
    for k, v in d.legality.items():
        out.append(f"    {k!r}: (")
        cells = textwrap.wrap(" ".join(f"{c!r}," for c in v), width=88, break_on_hyphens=False)
        out += [f"        {line}" for line in cells]
        out.append("    ),")
    out += ["}", ""]
    return "\n".join(out)


# The generated files' paths and texts, from the definition under `root`.
def outputs(root: Path) -> dict[Path, str]:
    """C++ header and Python module: path -> text."""
    d = load(definition_path(root))
    header, module = output_paths(root)
    return {header: render_cpp(d), module: render_py(d)}
