"""The pinball task end to end on a tiny budget: every method runs, a dco run saves its
options and Figure 4 data, the figures are drawn from those files, and one seed gives one
result."""

import json

import numpy as np
import pytest

from covering.cli import main
from covering.experiments import Sweep, load_results, run_sweep, write_report
from covering.experiments.experiment import agent_table
from covering.experiments.figures import figure4
from covering.experiments.report import first_dco_run
from covering.saved_options import load_discovered

TINY = {"episodes": 3, "max_steps": 200,
        "discovery": {"trajectories": 4, "trajectory_length": 150, "passes": 2},
        "eigen": {"train_steps": 30, "batch_size": 64, "hidden": [8]}, "q": {"order": 2}}
AGENTS = [{"label": "flat", "method": "flat", "options": 0},
          {"label": "base-pretrained", "method": "base-pretrained", "options": 1},
          {"label": "dco-2", "method": "dco", "options": 2}]


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("pinball") / "sweep"
    sweep = Sweep(name="pinball-tiny", task="pinball", seeds=(0,), base=TINY,
                  axes={"agent": AGENTS}, report={"compare": "agent:flat"})
    outcome = run_sweep(sweep, out, backend="serial", progress=False)
    assert outcome.failed == {}
    return out


def test_every_method_learns_for_the_episodes(sweep_dir):
    results = load_results(sweep_dir)
    assert len(results.runs) == 3
    for run in results.runs:
        rows = (run["dir"] / "metrics.csv").read_text().splitlines()
        assert rows[0] == "episode,episode_return,steps,goal,options" and len(rows) == 1 + 3
        metrics = run["metrics"]
        assert -0.2 - 1e-9 <= metrics["mean_return"] <= 10
    dco = next(r for r in results.runs if r["labels"]["agent"] == "dco-2")
    assert dco["metrics"]["option1_picked"] >= 0 and len(dco["metrics"]["thresholds"]) == 2
    assert 0 < dco["metrics"]["coverage_without_options"] <= 1
    assert "| dco-2 |" in agent_table(sweep_dir)


def test_dco_run_saves_loadable_options_and_figure4(sweep_dir, tmp_path):
    run_dir = first_dco_run(sweep_dir, "dco-2")
    found, meta = load_discovered(run_dir / "options", env="pinball_medium_gp1")
    assert len(found) == 2 and meta["basis"]["order"] == 2
    paths = figure4(run_dir, tmp_path)
    assert [p.name for p in paths] == ["figure4.png", "figure4_f.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_one_seed_one_result(sweep_dir, tmp_path):
    sweep = Sweep(name="again", task="pinball", seeds=(0,), base=TINY,
                  axes={"agent": AGENTS[2:]})
    run_sweep(sweep, tmp_path / "again", backend="serial", progress=False)
    (again,) = load_results(tmp_path / "again").runs
    first = next(r for r in load_results(sweep_dir).runs if r["run_id"] == again["run_id"])
    assert again["metrics"] == first["metrics"]
    assert (again["dir"] / "metrics.csv").read_text() == (first["dir"] / "metrics.csv").read_text()


def test_cli_discover_saves_options(tmp_path, capsys):
    out = tmp_path / "options"
    assert main(["discover", "--options", "1", "--trajectories", "3", "--trajectory-length",
                 "100", "--train-steps", "20", "--hidden", "8", "--order", "2", "--passes", "1",
                 "--out", str(out), "--no-progress"]) == 0
    meta = json.loads((out / "options.json").read_text())
    assert meta["env"] == "pinball_medium_gp1" and len(meta["options"]) == 1
    assert "1 options saved" in capsys.readouterr().out


def test_cli_discover_json_reports_whether_the_options_work(tmp_path, capsys):
    assert main(["discover", "--options", "2", "--k", "30", "--seed", "3", "--trajectories", "3",
                 "--trajectory-length", "100", "--train-steps", "20", "--hidden", "8",
                 "--order", "2", "--out", str(tmp_path / "o"), "--no-progress", "--json"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1   # the log goes to stderr, the JSON line alone to stdout
    result = json.loads(out[0])
    assert set(result) == {"reach_rate", "reach_steps_median", "near_goal_with",
                           "near_goal_without", "coverage_with", "coverage_without", "seconds"}
    assert len(result["reach_rate"]) == 2 and all(0 <= r <= 1 for r in result["reach_rate"])
    assert 0 < result["coverage_without"] <= 1 and result["seconds"] > 0


@pytest.mark.parametrize("argv, message", [
    (["discover", "--options", "0", "--out", "x"], "--options must be at least 1"),
    (["discover", "--max-option-steps", "-1", "--out", "x"], "max_option_steps must be >= 0"),
    (["discover", "--k", "120", "--out", "x"], "percentile k must be in [0, 100]"),
    (["discover", "--eta", "-1", "--out", "x"], "eta must be a positive number"),
])
def test_cli_discover_errors(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("covering: error:") and message in err


def test_experiment_writes_tables_figures_and_summary(tmp_path, monkeypatch, capsys):
    from covering.experiments import experiment

    spec = tmp_path / "tiny.py"
    spec.write_text("from covering.experiments import Sweep\n"
                    f"SWEEP = Sweep(name='tiny-offline', task='pinball', seeds=(0,), base={TINY!r},"
                    f" axes={{'agent': {AGENTS!r}}}, report={{'compare': 'agent:flat'}})\n")
    k_spec = tmp_path / "tiny_k.py"
    k_spec.write_text("from covering.experiments import Sweep\n"
                      f"SWEEP = Sweep(name='tiny-k', task='pinball', seeds=(0,), base={TINY!r} | "
                      "{'method': 'dco', 'options': 1}, axes={'discovery.k': [5.0, 30.0]})\n")
    monkeypatch.setitem(experiment.EXPERIMENTS, "pinball-offline",
                        experiment.Experiment(quick=(str(spec),), full=(str(spec), str(k_spec))))
    assert main(["experiment", "pinball-offline", "--full", "--out", str(tmp_path / "runs"),
                 "--backend", "serial", "--no-progress"]) == 0
    text = (tmp_path / "runs" / "pinball-offline.md").read_text()
    assert "| dco-2 |" in text and "| 30 |" in text and "3.22 ± 4.54" in text
    plots = tmp_path / "runs" / "tiny-offline" / "plots"
    assert {p.name for p in plots.iterdir()} == {"episode_return_vs_episode.png",
                                                 "figure4.png", "figure4_f.png"}
    assert "report written to" in capsys.readouterr().out


TINY_DIAYN = {"episodes": 4, "steps": 60, "parallel": 2, "learning_starts": 60,
              "discriminator_hidden": [16], "held_out_episodes": 1, "sac": {"hidden": [16]}}


def test_diayn_runs_share_one_pretraining_and_draw_their_skills(tmp_path):
    sweep = Sweep(name="pinball-diayn", task="pinball", seeds=(0,),
                  base=TINY | {"diayn": TINY_DIAYN},
                  axes={"agent": [{"label": "diayn-1", "method": "diayn", "options": 1},
                                  {"label": "diayn-3", "method": "diayn", "options": 3}]})
    out = tmp_path / "sweep"
    assert run_sweep(sweep, out, backend="serial", progress=False).failed == {}
    runs = {r["labels"]["agent"]: r for r in load_results(out).runs}
    one, three = runs["diayn-1"]["metrics"], runs["diayn-3"]["metrics"]
    assert one["diayn_accuracy"] == three["diayn_accuracy"]     # one pretraining, cached
    assert "option2_picked" not in one and three["option3_picked"] >= 0
    assert (tmp_path / "discovery-cache" / "skills").is_dir()
    walks = np.load(runs["diayn-3"]["dir"] / "skills" / "walks.npy")
    assert walks.shape == (3 * 5, 61, 4)   # 5 walks per skill
    write_report(out, plots_dir=tmp_path / "plots")
    assert (tmp_path / "plots" / "diayn_skills.png").stat().st_size > 10_000
