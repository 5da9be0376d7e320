"""The registered tasks give what the commands they wrap give, one run per seed."""

import pytest

from covering.commands import run_coverage
from covering.config import DiscoveryConfig, EigenConfig
from covering.envs import load_map
from covering.experiments import Sweep, get_task, load_results, run_sweep

SMALL_DISCOVERY = {"trajectories": 2, "trajectory_length": 100}
SMALL_EIGEN = {"train_steps": 30, "hidden": [8], "batch_size": 64}


def test_coverage_task_is_one_seed_of_covering_coverage(tmp_path):
    sweep = Sweep(name="cov", task="coverage", seeds=(3,),
                  base={"map": "fourroom", "discovery": SMALL_DISCOVERY, "eigen": SMALL_EIGEN})
    run_sweep(sweep, tmp_path / "cov", backend="serial", progress=False)
    (run,) = load_results(tmp_path / "cov").runs
    direct = run_coverage(load_map("fourroom"), seeds=1, seed=3,
                          discovery=DiscoveryConfig(**SMALL_DISCOVERY),
                          eigen=EigenConfig(**{**SMALL_EIGEN, "hidden": (8,)}))
    assert run["metrics"]["coverage_without"] == direct["per_seed_without"][0]
    assert run["metrics"]["coverage_with"] == direct["per_seed_with"][0]
    assert 0 < run["metrics"]["coverage_without"] <= 1


def test_unknown_and_imported_tasks():
    with pytest.raises(ValueError, match="unknown task 'nope'"):
        get_task("nope")
    with pytest.raises(ValueError, match="is a dict, not a covering.experiments.Task"):
        get_task("covering.experiments.tasks:TASKS")
    with pytest.raises(ValueError, match="cannot be imported"):
        get_task("no.such.module:task")
