"""Example missions for the tests: their paths, missions with fields replaced, cached plans."""

from __future__ import annotations

import copy
from functools import cache
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


# The raw YAML data of an example mission.
def example_data(name: str) -> dict:
    return yaml.safe_load((EXAMPLES / f"{name}.yaml").read_text())


# A mission from an example with some fields replaced (dotted keys; None deletes the field).
def mission_with(name: str, **changes):
    from uktool.mission.load import parse_mission

    data = copy.deepcopy(example_data(name))
    for dotted, value in changes.items():
        node = data
        *parents, leaf = dotted.split("__")
        for key in parents:
            node = node.setdefault(key, {})
        if value is None:
            node.pop(leaf, None)
        else:
            node[leaf] = value
    return parse_mission(data, f"{name}.yaml")


# The plan of an example mission (computed once per test process).
@cache
def planned(name: str):
    from uktool.mission.load import load_mission
    from uktool.planning.planner import plan

    return plan(load_mission(EXAMPLES / f"{name}.yaml"))
