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
        get_task("covering.experiments.registry:TASKS")
    with pytest.raises(ValueError, match="cannot be imported"):
        get_task("no.such.module:task")


def test_cover_time_task_is_covering_cover_time_per_count(tmp_path):
    from covering.commands import run_cover_time

    sweep = Sweep(name="ct", task="cover-time", seeds=(0,),
                  base={"map": "fourroom", "walks": 20, "max_steps": 5000},
                  axes={"method": [{"label": "none", "method": "none", "options": []},
                                   {"label": "covering", "method": "covering",
                                    "options": [2, 4]}]})
    run_sweep(sweep, tmp_path / "ct", backend="serial", progress=False)
    runs = {r["labels"]["method"]: r for r in load_results(tmp_path / "ct").runs}
    grid = load_map("fourroom")
    for method, m in (("none", 0), ("covering", 2), ("covering", 4)):
        direct = run_cover_time(grid, method=method, n_options=m, walks=20, max_steps=5000)
        assert runs[method]["metrics"][f"cover_time_{m}"] == direct["cover_time_mean"]
    rows = (runs["covering"]["dir"] / "metrics.csv").read_text().splitlines()
    assert rows[0] == "options,cover_time_mean,ci_low,ci_high,censored,lambda2"
    assert [r.split(",")[0] for r in rows[1:]] == ["2", "4"]


def test_the_experiments_package_imports_in_no_circle():
    """Every import between covering.experiments modules, at the top or inside a function,
    points down: the registry at the bottom, domain tasks above it, the runner above those."""
    import ast
    from pathlib import Path

    import covering.experiments as package

    folder = Path(package.__file__).parent
    edges = {}
    for path in folder.glob("*.py"):
        tree = ast.parse(path.read_text())
        edges[path.stem] = {node.module.removeprefix("covering.experiments.")
                            for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
                            and (node.module or "").startswith("covering.experiments.")}
    edges.pop("__init__")
    assert edges["registry"] == set()
    order, visiting = [], set()

    def visit(name, path):
        assert name not in visiting, f"import circle: {' -> '.join([*path, name])}"
        if name in order:
            return
        visiting.add(name)
        for other in sorted(edges.get(name, ())):
            visit(other, [*path, name])
        visiting.discard(name)
        order.append(name)

    for name in sorted(edges):
        visit(name, [])
