"""Sweep specs: expansion, stable run ids, Python and TOML specs, and clear errors."""

import pytest

from covering.config import ConfigError, EigenRunConfig, from_dict, to_dict, with_values
from covering.experiments import SpecError, Sweep, expand, load_sweep
from covering.experiments.spec import bundled_specs

TOML = """
name = "demo"
task = "eigen"
seeds = [0, 1]
[base]
sample = { transitions = 2000 }
eigen = { train_steps = 50, eta = 1 }
[axes]
map = ["GridMaze-19", "fourroom"]
"eigen.objective" = ["gdo", "allo"]
"""

PY = """
from covering.experiments import Sweep
SWEEP = Sweep(name="demo", task="eigen", seeds=range(2),
              base={"sample": {"transitions": 2000}, "eigen": {"train_steps": 50, "eta": 1.0}},
              axes={"map": ["GridMaze-19", "fourroom"], "eigen.objective": ["gdo", "allo"]})
"""


def test_expand_is_the_product_of_axes_and_seeds(tmp_path):
    (tmp_path / "demo.toml").write_text(TOML)
    runs = expand(load_sweep(tmp_path / "demo.toml"))
    assert len(runs) == 2 * 2 * 2
    assert {(r.labels["map"], r.labels["eigen.objective"], r.seed) for r in runs} == {
        (m, o, s) for m in ("GridMaze-19", "fourroom") for o in ("gdo", "allo") for s in (0, 1)}
    first = runs[0]
    assert first.config.sample.transitions == 2000 and first.config.eigen.train_steps == 50
    assert first.config.eigen.eta == 1.0 and isinstance(first.config.eigen.eta, float)
    assert first.config.sample.walk_length == 50  # untouched fields keep their defaults


def test_same_spec_gives_same_ids_in_toml_and_python(tmp_path):
    (tmp_path / "a.toml").write_text(TOML)
    (tmp_path / "b.py").write_text(PY)
    ids_toml = [r.run_id for r in expand(load_sweep(tmp_path / "a.toml"))]
    again = [r.run_id for r in expand(load_sweep(tmp_path / "a.toml"))]
    ids_py = [r.run_id for r in expand(load_sweep(tmp_path / "b.py"))]
    assert ids_toml == again == ids_py
    assert len(set(ids_toml)) == len(ids_toml)
    assert ids_toml[0].startswith("GridMaze-19_gdo_s0_")


def test_run_id_changes_with_config_and_seed_only():
    a = Sweep(name="a", task="eigen", seeds=(0,), axes={"eigen.lr": [1e-3]})
    b = Sweep(name="b", task="eigen", seeds=(0,), base={"eigen": {"lr": 1e-3}},
              axes={"eigen.lr": [1e-3]})
    c = Sweep(name="a", task="eigen", seeds=(0,), axes={"eigen.lr": [2e-3]})
    d = Sweep(name="a", task="eigen", seeds=(1,), axes={"eigen.lr": [1e-3]})
    ids = [expand(s)[0].run_id for s in (a, b, c, d)]
    assert ids[0] == ids[1]          # the sweep's name is not part of a run's identity
    assert len(set(ids[1:])) == 3


def test_nested_config_round_trip():
    config = with_values(EigenRunConfig(), {"eigen.objective": "allo", "eigen.hidden": [64],
                                            "map": "fourroom"})
    assert config.eigen.hidden == (64,) and config.map == "fourroom"
    assert from_dict(EigenRunConfig, to_dict(config)) == config


@pytest.mark.parametrize("sweep, message", [
    (dict(name="x", task="nope"), "unknown task 'nope'"),
    (dict(name="x", task="eigen", axes={"eigen.nope": [1]}), "'eigen.nope' is not a field"),
    (dict(name="x", task="eigen", axes={"eigen.eta": [-1.0]}), "eta must be a positive"),
    (dict(name="x", task="eigen", base={"nope": 1}), "base field 'nope'"),
    (dict(name="x", task="eigen", axes={"map": []}), "must list at least one value"),
    (dict(name="x", task="eigen", axes={"map": ["a", "a"]}), "repeats a value"),
    (dict(name="x", task="eigen", axes={"map": ["a"]}, exclude=({"map": "b"},)),
     "matches no point"),
    (dict(name="x", task="eigen", axes={"eigen.train_steps": [2.5]}), "must be an integer"),
])
def test_bad_specs_fail_clearly(sweep, message):
    with pytest.raises((SpecError, ValueError), match=message):
        expand(Sweep(**sweep))


def test_a_nested_table_keeps_the_base_fields_it_does_not_name():
    sweep = Sweep(name="x", task="pinball", base={"discovery": {"trajectories": 30}},
                  axes={"agent": [{"label": "a", "discovery": {"k": 5.0}}]})
    (run,) = expand(sweep)
    assert run.config.discovery.trajectories == 30 and run.config.discovery.k == 5.0
    assert run.config.eigen.eta == 1.0   # PinballRunConfig's own default, not EigenConfig's


@pytest.mark.parametrize("seeds", [(), (0, 0), (-1,), (1.5,)])
def test_bad_seeds(seeds):
    with pytest.raises(SpecError, match="seeds must be distinct non-negative integers"):
        Sweep(name="x", task="eigen", seeds=seeds)


def test_bad_files(tmp_path):
    (tmp_path / "bad.toml").write_text("name = [")
    with pytest.raises(SpecError, match="not valid TOML"):
        load_sweep(tmp_path / "bad.toml")
    (tmp_path / "extra.toml").write_text('name = "x"\ntask = "eigen"\nseed = 1\n')
    with pytest.raises(SpecError, match="unknown keys seed"):
        load_sweep(tmp_path / "extra.toml")
    (tmp_path / "empty.py").write_text("x = 1\n")
    with pytest.raises(SpecError, match="must define SWEEP"):
        load_sweep(tmp_path / "empty.py")
    with pytest.raises(SpecError, match="not found"):
        load_sweep(tmp_path / "missing.toml")


def test_bundled_specs_expand():
    assert "eigen-benchmark" in bundled_specs()
    runs = expand(load_sweep("eigen-benchmark"))
    assert len(runs) == 6 * 3 * 5
    with pytest.raises(ConfigError):
        with_values(EigenRunConfig(), {"obs": "pixels"})


def test_a_results_folder_named_like_a_bundled_spec_does_not_hide_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "eigen-benchmark").mkdir()  # the usual --out folder of that sweep
    assert load_sweep("eigen-benchmark").name == "eigen-benchmark"


def test_an_axis_of_tables_varies_fields_together():
    sweep = Sweep(name="agents", task="pinball", seeds=(0,), axes={"agent": [
        {"label": "flat", "method": "flat", "options": 0},
        {"label": "dco-2-toward", "method": "dco", "options": 2, "discovery.orient": "toward"}]})
    flat, dco = expand(sweep)
    assert flat.labels == {"agent": "flat"} and flat.config.method == "flat"
    assert dco.config.options == 2 and dco.config.discovery.orient == "toward"
    assert dco.run_id.startswith("dco-2-toward_s0_")
    with pytest.raises(SpecError, match="table without a label"):
        expand(Sweep(name="x", task="pinball", axes={"agent": [{"method": "flat"}]}))


def test_bundled_pinball_specs():
    offline_runs = expand(load_sweep("pinball-offline"))
    assert len(offline_runs) == 9 * 20
    diayn = [r for r in offline_runs if r.config.method == "diayn"]
    assert sorted({r.labels["agent"] for r in diayn}) == ["diayn-1", "diayn-2", "diayn-3"]
    assert {(r.config.options, r.config.diayn.skills) for r in diayn} == {(1, 3), (2, 3), (3, 3)}
    # the runs that existed before DIAYN keep their ids (the diayn table is left out of them)
    assert "flat_s0_6a40f4028f" in {r.run_id for r in offline_runs}
    k_runs = expand(load_sweep("pinball-k"))
    assert len(k_runs) == 4 * 20
    assert sorted({r.config.discovery.k for r in k_runs}) == [5.0, 10.0, 30.0, 50.0]
    assert all(r.config.options == 3 and r.config.method == "dco" for r in k_runs)
    # the k = 30 point is pinball-offline's dco-3: one configuration, one run id
    offline = {r.run_id.split("_", 1)[1] for r in expand(load_sweep("pinball-offline"))
               if r.labels["agent"] == "dco-3"}
    assert {r.run_id.split("_", 1)[1] for r in k_runs if r.config.discovery.k == 30} == offline
    cells = expand(load_sweep("pinball-cells-k"))
    assert {r.config.discovery.option_learner for r in cells} == {"cells"} and len(cells) == 10
    gamma = expand(load_sweep("pinball-gamma-0.95"))
    assert {(r.config.discovery.option_gamma, r.config.discovery.option_learner)
            for r in gamma} == {(0.95, "fitted-q")}
    orient = {r.config.discovery.orient for r in expand(load_sweep("pinball-orientation"))}
    assert orient == {"away", "farthest", "farthest-primitive"}


def test_every_bundled_spec_expands():
    for name in bundled_specs():
        assert expand(load_sweep(name)), name


def test_exclude_skips_points_of_the_axes():
    sweep = Sweep(name="x", task="eigen", seeds=(0, 1),
                  axes={"map": ["fourroom", "GridRoom-16"], "eigen.objective": ["gdo", "allo"]},
                  exclude=({"map": "GridRoom-16", "eigen.objective": "allo"},))
    points = {(r.labels["map"], r.labels["eigen.objective"]) for r in expand(sweep)}
    assert points == {("fourroom", "gdo"), ("fourroom", "allo"), ("GridRoom-16", "gdo")}
    with pytest.raises(SpecError, match="exclude entries"):
        Sweep(name="x", task="eigen", axes={"map": ["a"]}, exclude=({"nope": 1},))
    assert len(expand(load_sweep("eigen-ablation"))) == (3 * 4 - 2) * 3
