"""CI-sized runs of bench/soak_upload.py on both targets: no silent corruption, and after every
failed upload the device holds the old table (or the new one when only the commit's ACK was
lost), never anything else."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from uktool.sim.faulty import faulty_url

BENCH = Path(__file__).resolve().parents[2] / "bench" / "soak_upload.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("soak_upload", BENCH)
    module = importlib.util.module_from_spec(spec)
    sys.modules["soak_upload"] = module  # its dataclasses look themselves up there
    spec.loader.exec_module(module)
    return module


def test_soak_50_uploads_through_the_default_faults(bench, rig_factory, target):
    with rig_factory(eeprom_ms=0.0) as robot:  # EEPROM as fast as simavr's: short timeouts
        url = faulty_url(robot.url, seed=3, **bench.DEFAULT_FAULTS)
        res = bench.soak(target, url, 50, seed=3, max_seconds=120)
    assert res.attempted == 50
    assert res.silent_corruptions == 0 and res.broken == 0
    assert res.succeeded + res.failed == 50 and res.succeeded >= 45
    assert res.kept_old + res.committed_new == res.failed
    assert res.retransmits > 0  # the faults were there


def test_failed_uploads_keep_the_old_table(bench, rig_factory, target):
    # no retransmission and a harsh line: many uploads fail, each must leave a valid table
    with rig_factory(eeprom_ms=0.0) as robot:
        url = faulty_url(robot.url, seed=5, corrupt=3e-3, drop_frame=0.08, dup=1e-3)
        res = bench.soak(target, url, 12, seed=5, max_seconds=120, retries=0)
    print(
        f"figure: {target}: {res.failed} of {res.attempted} uploads failed; old table kept "
        f"{res.kept_old}, new committed {res.committed_new}, neither {res.broken}"
    )
    assert res.failed >= 3, res
    assert res.silent_corruptions == 0 and res.broken == 0
    assert res.kept_old + res.committed_new == res.failed
