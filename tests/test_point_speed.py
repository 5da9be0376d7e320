"""Smoke test of benchmarks/point_speed.py: a tiny run prints the JSON object (steps/s and the
ratio to the raw mj_step loop per variant and task) and, with --out, the table and the file."""

import json

import pytest
from benchmark_scripts import BENCHMARKS, load_benchmark


def test_benchmark_json_and_table(capsys, tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCHMARKS))  # as when run as a script
    bench = load_benchmark("point_speed")
    tiny = ["--episodes", "1", "--steps", "50", "--repeats", "1"]
    assert bench.main(["--json", *tiny]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["results"]) == {"maze", "push", "fall"}
    for rows in out["results"].values():
        assert set(rows) == {"raw_mujoco", "env", "gym_make"}
        assert rows["raw_mujoco"]["ratio"] == 1.0
        assert all(r["steps_per_s"] > 0 and r["ratio"] > 0 for r in rows.values())
        # ratio is seconds per step over the raw loop's: the raw rate over the variant's
        raw, env = rows["raw_mujoco"]["steps_per_s"], rows["env"]["steps_per_s"]
        assert rows["env"]["ratio"] == raw / env
    assert {"platform", "cpu_count", "date", "command", "mujoco"} <= set(out["meta"])
    out_file = tmp_path / "speed.json"
    assert bench.main([*tiny, "--out", str(out_file)]) == 0
    table = capsys.readouterr().out
    assert "raw mj_step loop" in table and "PointEnv.step" in table
    saved = json.loads(out_file.read_text())
    assert saved["meta"]["steps"] == 50 and set(saved["results"]) == set(out["results"])


def test_bad_arguments_are_refused(capsys, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    bench = load_benchmark("point_speed")
    with pytest.raises(SystemExit) as exit_:
        bench.main(["--episodes", "0"])
    assert exit_.value.code == 2
    assert "must be positive" in capsys.readouterr().err
