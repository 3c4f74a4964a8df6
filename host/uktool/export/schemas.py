"""The message schemas of an export, from schemas.json, as self-contained JSON Schemas."""

from __future__ import annotations

import copy
import functools
import json
from importlib import resources
from typing import Any

ENCODING = "jsonschema"  # MCAP's schema encoding for JSON messages


# Every schema of schemas.json by name, as written there ({"$type": NAME} references kept).
@functools.cache
def definitions() -> dict[str, dict[str, Any]]:
    text = resources.files("uktool.export").joinpath("schemas.json").read_text(encoding="utf-8")
    return {k: v for k, v in json.loads(text).items() if not k.startswith("_")}


# The schema NAME with every {"$type": OTHER} replaced by OTHER's schema (recursively).
def schema(name: str) -> dict[str, Any]:
    return _expand(copy.deepcopy(definitions()[name]))


# Replace references inside one schema node.
def _expand(node: Any) -> Any:
    if isinstance(node, dict):
        if set(node) == {"$type"}:
            return schema(node["$type"])
        return {k: _expand(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_expand(v) for v in node]
    return node


# The bytes MCAP stores for a schema.
def schema_bytes(name: str) -> bytes:
    return json.dumps(schema(name), separators=(",", ":")).encode("utf-8")
