"""Smoke test of benchmarks/pinball_speed.py: a tiny run prints the table and the JSON object."""

import json

from benchmark_scripts import BENCHMARKS, load_benchmark


def test_benchmark_json_and_table(capsys, tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCHMARKS))  # as when run as a script
    bench = load_benchmark("pinball_speed")
    assert bench.main(["--json", "--episodes", "1", "--repeats", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["results"]) == {"pinball_medium_gp1", "pinball_hard_single"}
    for rows in out["results"].values():
        assert set(rows) == {"python", "python_flat", "env", "single", "batch64", "batch1024"}
        assert rows["python"]["ratio"] == 1.0
        assert all(r["steps_per_s"] > 0 for r in rows.values())
    assert {"platform", "cpu_count", "date", "command"} <= set(out["meta"])
    out_file = tmp_path / "speed.json"
    assert bench.main(["--episodes", "1", "--repeats", "1", "--out", str(out_file)]) == 0
    table = capsys.readouterr().out
    assert "baseline" in table and "1024 balls" in table
    saved = json.loads(out_file.read_text())
    assert saved["meta"]["episodes"] == 1 and saved["table"] in table
    assert set(saved["results"]) == set(out["results"]) and "machine" in saved
