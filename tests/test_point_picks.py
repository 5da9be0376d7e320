"""benchmarks/point_picks.py: the pick log's groups and the arrivals that dropped the block,
on rows written by hand."""

import pytest
from benchmark_scripts import BENCHMARKS, load_benchmark


@pytest.fixture
def picks(monkeypatch):
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    return load_benchmark("point_picks")


def row(**fields):
    base = {"option": "1", "at_step": "40", "steps": "90", "reached": "1", "cut": "0",
            "start_fell": "0", "end_fell": "0", "start_block_x": "4.0", "start_block_y": "4.0",
            "start_block_z": "3.0", "end_block_z": "3.0"}
    return base | {k: str(v) for k, v in fields.items()}


def test_dropped_it_counts_arrivals_that_built_the_bridge(picks):
    assert picks.dropped_it(row(end_block_z=0.9))
    assert not picks.dropped_it(row(end_block_z=0.9, end_fell=1))     # fell in with it
    assert not picks.dropped_it(row(end_block_z=0.9, reached=0))      # never arrived
    assert not picks.dropped_it(row(start_block_z=0.9, end_block_z=0.9))   # already built
    assert not picks.dropped_it(row())                                # block still up


def test_tally_by_where_the_run_started(picks):
    rows = [row(at_step=0, end_block_z=0.9), row(start_fell=1, end_fell=1, reached=0),
            row(start_block_y=6.0, reached=0, cut=1, steps=500), row(start_block_z=0.9)]
    tally = picks.tally(rows)["1"]
    assert set(tally) == {"at the start", "fallen", "block moved", "bridge built"}
    assert tally["at the start"]["dropped_it"] == 1 and tally["at the start"]["reached"] == 1
    assert tally["block moved"]["cut"] == 1 and tally["block moved"]["reached"] == 0
    assert tally["block moved"]["share_of_steps"] == 500 / (90 + 90 + 500 + 90)


def test_of_agents_keeps_the_named_agents_runs_in_order(picks, tmp_path):
    import json

    runs = []
    for agent, seed in (("b", 1), ("a", 2), ("c", 0), ("a", 0)):
        run = tmp_path / f"{agent}{seed}"
        run.mkdir()
        (run / "summary.json").write_text(json.dumps({"labels": {"agent": agent}, "seed": seed}))
        runs.append(str(run))
    kept = picks.of_agents(runs, ["b", "a"])
    assert [r.rsplit("/", 1)[1] for r in kept] == ["b1", "a0", "a2"]
