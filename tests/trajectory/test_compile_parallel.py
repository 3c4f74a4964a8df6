"""The compiler's fits in worker processes give the table the fits in one process give."""

from __future__ import annotations

from tests.examples import planned
from uktool.trajectory import compiler
from uktool.trajectory.compiler import CompileOptions, compile_profile


def test_fits_in_workers_give_the_same_table(monkeypatch):
    prof = planned("figure-eight")
    monkeypatch.setattr(compiler, "PARALLEL_MIN_TICKS", 10**12)
    here = compile_profile(prof, CompileOptions())
    monkeypatch.setattr(compiler, "PARALLEL_MIN_TICKS", 0)
    pools = []

    class Counted(compiler.ProcessPoolExecutor):
        def __init__(self, *args, **kwargs):
            pools.append(kwargs["max_workers"])
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(compiler, "ProcessPoolExecutor", Counted)
    workers = compile_profile(prof, CompileOptions())
    if compiler._parallel_workers() >= 2:
        # the fits (once, or again with the writer's orders: REFITS), then the two beams,
        # in 2 workers each
        assert pools in ([2] * n for n in range(2, 3 + compiler.REFITS))
    assert workers.data == here.data
    assert workers.travel_error_counts == here.travel_error_counts


def test_a_capacity_refusal_is_the_same_from_workers(monkeypatch):
    prof = planned("figure-eight")
    messages = []
    for ticks in (10**12, 0):
        monkeypatch.setattr(compiler, "PARALLEL_MIN_TICKS", ticks)
        try:
            compile_profile(prof, CompileOptions(capacity_bytes=60, source="f8.yaml"))
        except Exception as exc:  # the same InputError, with the same hint, either way
            messages.append((type(exc), str(exc)))
    assert len(messages) == 2 and messages[0] == messages[1]
    assert "over the capacity of 60 bytes" in messages[0][1]


def test_a_long_run_chooses_its_scales_on_its_first_part(monkeypatch):
    prof = planned("figure-eight")  # 6,000 ticks: "long" once the thresholds are lowered
    full = compile_profile(prof, CompileOptions())
    monkeypatch.setattr(compiler, "PROBE_MIN_TICKS", 3_000)
    monkeypatch.setattr(compiler, "PROBE_TICKS", 1_500)
    tables = []
    for ticks in (10**12, 0):  # the wheels' fits here, then in workers: the same bytes
        monkeypatch.setattr(compiler, "PARALLEL_MIN_TICKS", ticks)
        tables.append(compile_profile(prof, CompileOptions()))
    assert tables[0].data == tables[1].data
    probed = tables[0]
    # self-checked like any table (compile_profile refuses one that fails), within 1 count
    assert max(probed.travel_error_counts.values()) <= 1.0
    assert max(probed.final_travel_error_counts.values()) <= 1.0
    # the scales chosen on the first quarter cost at most 5 % over the search of the whole run
    # (which also runs the beam search; a probed long run has segments too many for it, though
    # its scales may happen to suit the run better)
    assert probed.size_bytes <= 1.05 * full.size_bytes + 8
