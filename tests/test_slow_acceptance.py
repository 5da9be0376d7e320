"""The issue's acceptance numbers, with default settings (slow: `pytest -m slow`)."""

import pytest

from covering.commands import run_cover_time, run_coverage, run_eigen
from covering.envs import load_map

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("name", ["GridRoom-16", "GridMaze-19"])
def test_default_objective_reaches_099_within_60_s(name):
    result = run_eigen(load_map(name), seed=0)
    assert result["cosine"] >= 0.99
    assert result["seconds"] < 60


def test_exact_covering_options_lower_fourroom_cover_time_by_15_percent():
    grid = load_map("fourroom")
    none = run_cover_time(grid, method="none", seed=0)
    covering = run_cover_time(grid, method="covering", n_options=8, seed=0)
    assert covering["cover_time_mean"] <= 0.85 * none["cover_time_mean"]


@pytest.mark.parametrize("name, steps", [("fourroom", 100), ("GridRoom-16", 300)])
def test_first_option_raises_coverage_by_005(name, steps):
    result = run_coverage(load_map(name), n_options=1, steps=steps, seeds=5)
    assert result["coverage_with"] >= result["coverage_without"] + 0.05


@pytest.mark.slow
def test_pinball_options_reach_their_termination_sets_at_a_reduced_budget(tmp_path):
    """One option from 30 trajectories: the agent's runs of it end in its termination set."""
    from covering.experiments import Sweep, load_results, run_sweep

    sweep = Sweep(name="slow-pinball", task="pinball", seeds=(0,),
                  base={"method": "dco", "options": 1, "episodes": 20,
                        "discovery": {"trajectories": 30}, "eigen": {"train_steps": 1500}})
    run_sweep(sweep, tmp_path / "out", backend="serial", progress=False)
    (run,) = load_results(tmp_path / "out").runs
    assert run["metrics"]["option1_picked"] > 10
    assert run["metrics"]["option1_reached_fraction"] > 0.8


@pytest.mark.slow
def test_first_pinball_option_reaches_its_set_from_the_start(tmp_path, capsys):
    """The paper's budget for one option (100 trajectories, f in 4000 steps), k = 10: fitted
    Q-iteration on the goal reward reaches the set in >= 90% of 20 noisy runs from the start."""
    import json

    from covering.cli import main

    assert main(["discover", "--options", "1", "--k", "10", "--seed", "2", "--out",
                 str(tmp_path / "options"), "--no-progress", "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["reach_rate"][0] >= 0.9
