"""The point task end to end on a tiny budget: flat, base-pretrained and dco run on a point
task, record every episode and their options' reach, and one seed gives one result."""

import numpy as np
import pytest

from covering.config import ConfigError, PointRunConfig
from covering.experiments import Sweep, load_results, run_sweep

TINY = {"episodes": 2, "max_steps": 100, "replay": 200,
        "discovery": {"episodes": 2, "steps": 150, "max_option_steps": 30},
        "eigen": {"train_steps": 30, "batch_size": 64, "hidden": [8]},
        "dqn": {"hidden": [16], "batch_norm": False, "batch_size": 16},
        "ddpg": {"actor_hidden": [16], "critic_hidden": [16, 16], "batch_size": 16,
                 "train_steps": 20}}
AGENTS = [{"label": "flat", "method": "flat", "options": 0},
          {"label": "base-pretrained", "method": "base-pretrained", "options": 1},
          {"label": "dco-2", "method": "dco", "options": 2}]
CAPPED = {"label": "dco-2-cap5", "method": "dco", "options": 2, "option_steps": 5}


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("point") / "sweep"
    sweep = Sweep(name="point-tiny", task="point", seeds=(0,), base=TINY | {"task": "fall"},
                  axes={"agent": [*AGENTS, CAPPED]})
    outcome = run_sweep(sweep, out, backend="serial", progress=False)
    assert outcome.failed == {}
    return out


def test_every_method_learns_for_the_episodes(sweep_dir):
    results = load_results(sweep_dir)
    assert len(results.runs) == 4
    for run in results.runs:
        rows = (run["dir"] / "metrics.csv").read_text().splitlines()
        assert rows[0] == "episode,episode_return,steps,goal,options" and len(rows) == 1 + 2
        # a step pays at least -1 (the distance over the largest distance), the goal 8000
        assert run["metrics"]["mean_return"] >= -100 - 1e-9
    dco = next(r for r in results.runs if r["labels"]["agent"] == "dco-2")
    metrics = dco["metrics"]
    assert len(metrics["thresholds"]) == 2
    assert 0 <= metrics["option1_reach_rate"] <= 1 and metrics["option2_picked"] >= 0


def test_option_steps_cuts_the_agents_option_runs_not_discovery(sweep_dir):
    runs = {r["labels"]["agent"]: r for r in load_results(sweep_dir).runs}
    capped, uncapped = runs["dco-2-cap5"]["metrics"], runs["dco-2"]["metrics"]
    assert capped["thresholds"] == uncapped["thresholds"]   # the same options, from the cache
    assert capped["option1_reach_rate"] == uncapped["option1_reach_rate"]   # tries: own cap
    durations = [capped[f"option{i}_mean_duration"] for i in (1, 2)
                 if capped[f"option{i}_picked"]]
    assert durations and all(1 <= d <= 5 for d in durations)


def test_one_seed_gives_one_result(sweep_dir, tmp_path):
    """Every method, base-pretrained's pretraining episodes included: they once began from an
    unseeded env, whose random heading came from the OS, so no two runs agreed."""
    again = tmp_path / "again"
    sweep = Sweep(name="point-tiny", task="point", seeds=(0,), base=TINY | {"task": "fall"},
                  axes={"agent": AGENTS})
    assert run_sweep(sweep, again, backend="serial", progress=False, cache=None).failed == {}
    first = {r["labels"]["agent"]: r for r in load_results(sweep_dir).runs}
    for second in load_results(again).runs:
        agent = second["labels"]["agent"]
        assert (first[agent]["dir"] / "metrics.csv").read_bytes() == \
            (second["dir"] / "metrics.csv").read_bytes(), agent
        assert first[agent]["metrics"].get("pretraining_return") == \
            second["metrics"].get("pretraining_return"), agent
    assert "pretraining_return" in first["base-pretrained"]["metrics"]


@pytest.mark.parametrize("fields, match", [
    ({"task": "ant"}, "task must be one of maze, push, fall"),
    ({"method": "dco", "options": 0}, "needs options >= 1"),
    ({"replay": 10}, "replay must hold at least a minibatch"),
    ({"option_steps": -1}, "option_steps must be >= 0"),
])
def test_bad_point_configs_are_refused(fields, match):
    with pytest.raises(ConfigError, match=match):
        PointRunConfig(**fields)


def test_a_maze_dco_run_saves_options_and_draws_figure_4e_g(tmp_path):
    """A PointMaze dco run saves its options and walks; the report draws Figure 4e-g from
    them, and the experiment's option table gives the corridor distances."""
    from covering.experiments.experiment import option_table
    from covering.experiments.report import write_report
    from covering.saved_options import load_discovered

    out = tmp_path / "maze"
    sweep = Sweep(name="point-maze-tiny", task="point", seeds=(0,),
                  base=TINY | {"task": "maze"}, axes={"agent": AGENTS[2:]})
    assert run_sweep(sweep, out, backend="serial", progress=False).failed == {}
    run = load_results(out).runs[0]
    found, meta = load_discovered(run["dir"] / "options", env="PointMaze")
    options = tuple(d.option for d in found)
    assert len(options) == 2 and meta["policy"]["learner"] == "ddpg"
    walks = np.load(run["dir"] / "figure4" / "walks_with_first_option.npy")
    assert walks.shape == (10, TINY["discovery"]["steps"] + 1, 2)
    metrics = run["metrics"]
    assert 0 <= metrics["corridor_without_5"] <= 20 and 0 <= metrics["corridor_with_5"] <= 20
    write_report(out)
    assert (out / "plots" / "figure4_point.png").stat().st_size > 10_000
    assert "path distance along the corridor" in option_table(out)


def test_dco_online_builds_its_options_from_the_agents_own_steps(tmp_path):
    online = {"label": "dco-online-2", "method": "dco-online", "options": 2,
              "online": {"option_interval": 60}, "option_steps": 20}
    sweep = Sweep(name="point-online-tiny", task="point", seeds=(0,),
                  base=TINY | {"task": "maze", "episodes": 3}, axes={"agent": [online]})
    assert run_sweep(sweep, tmp_path / "out", backend="serial", progress=False).failed == {}
    run = load_results(tmp_path / "out").runs[0]
    metrics = run["metrics"]
    first, second = metrics["option_steps"]
    assert first == 60 and 120 <= second < 120 + 20      # a primitive or a capped option late
    assert metrics["option_data_sizes"] == [first, second]
    held = [int(line.split(",")[-1]) for line in
            (run["dir"] / "metrics.csv").read_text().splitlines()[1:]]
    assert held == [1, 2, 2]                             # 100-step episodes
    durations = [metrics[f"option{i}_mean_duration"] for i in (1, 2)
                 if metrics[f"option{i}_picked"]]
    assert all(1 <= d <= 20 for d in durations)
    assert (run["dir"] / "options" / "options.json").is_file()


def test_a_diayn_run_gives_its_skills_to_the_high_level(tmp_path):
    diayn = {"episodes": 2, "steps": 40, "parallel": 2, "learning_starts": 40,
             "discriminator_hidden": [16], "held_out_episodes": 1, "sac": {"hidden": [16]}}
    sweep = Sweep(name="point-diayn", task="point", seeds=(0,),
                  base=TINY | {"task": "maze", "diayn": diayn},
                  axes={"agent": [{"label": "diayn-2", "method": "diayn", "options": 2}]})
    out = tmp_path / "sweep"
    assert run_sweep(sweep, out, backend="serial", progress=False).failed == {}
    (run,) = load_results(out).runs
    assert 0 <= run["metrics"]["diayn_accuracy"] <= 1
    assert run["metrics"]["option2_picked"] >= 0 and "option3_picked" not in run["metrics"]
    assert np.load(run["dir"] / "skills" / "walks.npy").shape[1:] == (41, 7)


def test_picks_csv_logs_each_option_run_the_agent_made(sweep_dir):
    """picks.csv: one row per option run, agreeing with options.csv's counts, with where the
    robot and the block were at both ends and whether the robot had fallen."""
    import csv

    for run in load_results(sweep_dir).runs:
        if run["labels"]["agent"] not in ("dco-2", "dco-2-cap5"):
            continue
        with open(run["dir"] / "options.csv") as f:
            counts = list(csv.DictReader(f))
        with open(run["dir"] / "picks.csv") as f:
            picks = list(csv.DictReader(f))
        assert sum(int(r["picked"]) for r in counts) == len(picks) > 0
        for option in (1, 2):
            mine = [p for p in picks if int(p["option"]) == option]
            assert sum(int(p["reached"]) for p in mine) == sum(
                int(r["reached"]) for r in counts if int(r["option"]) == option)
        assert list(picks[0]) == [
            "episode", "option", "at_step", "steps", "reached", "cut",
            "start_x", "start_y", "start_block_x", "start_block_y", "start_block_z",
            "start_fell", "end_x", "end_y", "end_block_x", "end_block_y", "end_block_z",
            "end_fell"]
        assert all(int(p["steps"]) >= 1 and p["start_fell"] in "01" for p in picks)


def test_the_point_offline_experiment_is_quick_by_default_and_writes_its_report(
        tmp_path, monkeypatch, capsys):
    """`covering experiment point-offline` runs the quick sweep unless --full (the bundled
    names, both loadable), and writes Figures 3f-h and 4e-g and the option table; here its
    quick sweep is swapped for a tiny PointMaze one."""
    from covering.cli import main
    from covering.experiments import experiment
    from covering.experiments.spec import load_sweep

    bundled = experiment.EXPERIMENTS["point-offline"]
    assert bundled == experiment.Experiment(quick=("point-offline-quick",), full=("point-offline",))
    quick, full = load_sweep("point-offline-quick"), load_sweep("point-offline")
    assert quick.task == full.task == "point" and full.seeds == (0, 1, 2, 3, 4)
    labels = {agent["label"] for agent in full.axes["agent"]}
    assert {"flat", "base-pretrained", "dco-1", "dco-2", "dco-3"} <= labels
    assert set(full.axes["task"]) == set(quick.axes["task"]) == {"maze", "push", "fall"}

    spec = tmp_path / "tiny.py"
    spec.write_text("from covering.experiments import Sweep\n"
                    f"SWEEP = Sweep(name='tiny-point', task='point', seeds=(0,), "
                    f"base={TINY | {'task': 'maze'}!r}, axes={{'agent': {AGENTS[::2]!r}}})\n")
    monkeypatch.setitem(experiment.EXPERIMENTS, "point-offline",
                        experiment.Experiment(quick=(str(spec),), full=("no-such-sweep",)))
    assert main(["experiment", "point-offline", "--out", str(tmp_path / "runs"),
                 "--backend", "serial", "--no-progress"]) == 0
    text = (tmp_path / "runs" / "point-offline-quick.md").read_text()
    assert text.startswith("# point-offline (reduced budget)")
    assert "| dco-2 |" in text and "| flat |" in text
    assert "path distance along the corridor" in text
    plots = {p.name for p in (tmp_path / "runs" / "tiny-point" / "plots").iterdir()}
    assert {"episode_return_vs_episode.png", "figure4_point.png"} <= plots
    assert "report written to" in capsys.readouterr().out
