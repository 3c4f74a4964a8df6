"""YAML sources under attack (issue 13, item 6): alias bombs, self-reference, oversized files and
values, and messages that stay short whatever the value."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from uktool.errors import InputError
from uktool.mission.load import load_mission
from uktool.mission.source import (
    MAX_EXPANDED_NODES,
    MAX_FILE_BYTES,
    SHOW_LIMIT,
    parse_yaml,
    read_yaml,
    show,
)

CORPUS = Path(__file__).resolve().parents[1] / "corpus" / "missions"
TIME_BOUND_S = 5.0  # generous: the bench (bench/yaml_bomb_bench.py) measures well under 1 s


# A document whose key `bomb` expands to 9**levels strings through nested aliases.
def alias_bomb(levels: int, prefix: str = "") -> bytes:
    lines = [prefix + "a0: &a0 [" + ", ".join(["lol"] * 9) + "]"]
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return ("\n".join(lines) + f"\nbomb: *a{levels - 1}\n").encode()


def test_show_is_str_for_small_values():
    for value in ([1, 2.5, "a", None, {"x": [True]}], {"k": "v"}, 1.2, -3, "text", ()):
        assert show(value) == (repr(value) if isinstance(value, str) else str(value))
    assert show(None) == "nothing"


def test_show_cuts_any_value_to_its_limit_without_expanding_it():
    value: list = ["lol"] * 9
    for _ in range(12):  # 9**13 strings if expanded
        value = [value] * 9
    start = time.perf_counter()
    text = show({"notes": value})
    assert time.perf_counter() - start < 0.1
    assert len(text) == SHOW_LIMIT and text.endswith("…")
    loop: list = [1]
    loop.append(loop)
    assert show(loop) == "[1, [...]]"
    assert len(show("x" * 10**6)) == SHOW_LIMIT
    assert show(10**6000) == "<19932-bit integer>"  # str() itself refuses it


def test_an_alias_bomb_is_refused_before_anything_is_built():
    start = time.perf_counter()
    with pytest.raises(InputError, match=r"a5: line 6: expands .* to 597871 values"):
        parse_yaml(alias_bomb(9), "bomb.yaml")
    assert time.perf_counter() - start < TIME_BOUND_S


def test_a_merge_key_bomb_is_refused():
    lines = ["a0: &a0 {x: 1, y: 2}"]
    for i in range(1, 12):
        lines.append(f"a{i}: &a{i} {{<<: [" + ", ".join([f"*a{i - 1}"] * 9) + "]}")
    with pytest.raises(InputError, match="expands"):
        parse_yaml("\n".join(lines).encode(), "merge.yaml")


def test_the_bound_is_on_the_expanded_document():
    data = parse_yaml(alias_bomb(4), "ok.yaml")  # 2 x (9**4 strings + 820 lists) + the rest
    assert len(data["bomb"]) == 9
    with pytest.raises(
        InputError, match=r"\(top level\): line 1: expands .* to 141169 values, over the 100000"
    ):
        parse_yaml(alias_bomb(5), "over.yaml")  # the whole document: a0..a4 and bomb (a4 again)
    assert MAX_EXPANDED_NODES == 100_000


def test_self_reference_and_oversized_files_are_refused(tmp_path):
    with pytest.raises(InputError, match="a\\[1\\]: line 1: an alias refers to itself"):
        parse_yaml(b"a: &x [1, *x]\n", "loop.yaml")
    big = tmp_path / "big.yaml"
    big.write_bytes(b"# " + b"x" * MAX_FILE_BYTES + b"\n")
    with pytest.raises(InputError, match=f"larger than {MAX_FILE_BYTES} bytes"):
        read_yaml(big, "big.yaml")
    with pytest.raises(InputError, match="not UTF-8 text"):
        parse_yaml(b"a: \xff\n", "bin.yaml")
    with pytest.raises(InputError, match="a value YAML cannot read"):
        parse_yaml(b"a: 1" + b"0" * 5000 + b"\n", "digits.yaml")


def test_long_keys_names_and_values_give_a_short_line(tmp_path):
    base = (CORPUS.parents[2] / "examples" / "diff-circle.yaml").read_text(encoding="utf-8")
    for extra in (
        "x" * 100_000 + ": 1\n",  # an unknown key of 100,000 characters
        "notes: '" + "y" * 500_000 + "'\n",  # an unknown field with a 500 kB value
        "name: [" + ", ".join(["n"] * 20_000) + "]\n",  # a name that is not text
    ):
        path = tmp_path / "m.yaml"
        path.write_text(base.replace("name: diff-circle\n", "") + extra, encoding="utf-8")
        with pytest.raises(InputError) as err:
            load_mission(path)
        assert len(str(err.value)) < 2 * SHOW_LIMIT + 100, str(err.value)[:300]


@pytest.mark.parametrize("name", ["alias_bomb.yaml", "unknown_field_long_value.yaml"])
def test_plan_of_a_bomb_ends_quickly_with_one_short_line(name, capsys):
    from uktool.cli import main

    start = time.perf_counter()
    with pytest.raises(SystemExit) as exc:
        main(["plan", str(CORPUS / name)])
    seconds = time.perf_counter() - start
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.count("\n") == 1 and len(err) < 600, err[:300]
    assert seconds < TIME_BOUND_S
