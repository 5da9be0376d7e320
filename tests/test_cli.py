"""Tests for covering.cli, run in-process: every command on tiny settings, the files `eigen`
writes, one-line errors with exit status 2, determinism and the generated --help."""

import csv
import dataclasses
import json
import math
import re

import numpy as np
import pytest

from covering.cli import main
from covering.config import DiscoveryConfig, EigenConfig, GridSampleConfig, OptionConfig
from covering.eigenfunction import Eigenfunction
from covering.envs import load_map
from covering.envs.grid import cell_observations

TINY_EIGEN = ["--train-steps", "50", "--hidden", "16", "16", "--batch-size", "64"]
TINY = TINY_EIGEN + ["--transitions", "2000"]
TINY_DISCOVERY = ["--trajectories", "2", "--trajectory-length", "100"]
USER_MAP = "-----\n-X-X-\n--a--\n"


def run(capsys, *argv):
    rc = main(list(argv))
    captured = capsys.readouterr()
    return rc, captured.out, captured.err


def run_json(capsys, *argv):
    rc, out, err = run(capsys, *argv, "--json")
    assert rc == 0, err
    lines = out.strip().splitlines()
    assert len(lines) == 1, out
    return json.loads(lines[0])


@pytest.fixture
def user_map(tmp_path):
    path = tmp_path / "mymap.txt"
    path.write_text(USER_MAP)
    return path


def _free_cells(text):
    """(row, col) of every non-wall character, by 0-based line and character position."""
    return {(r, c) for r, line in enumerate(text.splitlines()) for c, ch in enumerate(line)
            if ch != "X"}


# --- eigen -------------------------------------------------------------------------------------

def test_eigen_json(capsys):
    result = run_json(capsys, "eigen", "--env", "grid:tworoom", *TINY)
    for key in ("cosine", "seconds", "objective", "seed", "states"):
        assert key in result
    assert result["states"] == 34
    assert result["objective"] == "gdo"
    assert result["seed"] == 0
    assert result["steps"] == 50
    assert result["transitions"] == 2000
    assert 0.0 <= result["cosine"] <= 1.0
    assert result["seconds"] > 0
    assert result["lambda2"] == pytest.approx(0.00973, abs=1e-5)


def test_eigen_table_output(capsys):
    rc, out, err = run(capsys, "eigen", "--env", "grid:tworoom", *TINY)
    assert rc == 0 and err == ""
    rows = dict(line.split(None, 1) for line in out.strip().splitlines())
    assert rows["states"].strip() == "34"
    assert rows["map"].strip() == "tworoom"


def test_eigen_output_files(capsys, tmp_path, user_map):
    out_dir = tmp_path / "result"
    result = run_json(capsys, "eigen", "--env", f"grid:{user_map}", "--output", str(out_dir),
                      "--seed", "3", *TINY)

    with open(out_dir / "eigenfunction.csv", newline="") as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == ["row", "col", "f"]
    body = rows[1:]
    cells = [(int(r), int(c)) for r, c, _ in body]
    assert len(cells) == len(set(cells)) == 13
    assert set(cells) == _free_cells(USER_MAP)
    values = np.array([float(v) for _, _, v in body])
    assert np.isfinite(values).all() and values.std() > 0

    config = json.loads((out_dir / "config.json").read_text())
    assert config["command"] == "eigen"
    assert config["seed"] == 3
    assert config["eigen"]["train_steps"] == 50
    assert config["eigen"]["hidden"] == [16, 16]
    assert config["sample"]["transitions"] == 2000
    assert config["result"] == result

    # The saved weights reproduce the csv, cell by cell.
    f = Eigenfunction.load(out_dir)
    grid = load_map(user_map)
    lookup = {tuple(cell): i for i, cell in enumerate(grid.cells.tolist())}
    obs = cell_observations(grid, "xy")[[lookup[cell] for cell in cells]]
    np.testing.assert_allclose(f(obs), values, rtol=0, atol=1e-6)


def test_eigen_on_a_user_map_file(capsys, user_map):
    result = run_json(capsys, "eigen", "--env", f"grid:{user_map}", *TINY)
    assert result["states"] == 13
    assert result["map"] == "mymap"


def test_eigen_is_deterministic_given_the_seed(capsys):
    argv = ("eigen", "--env", "grid:tworoom", "--seed", "5", *TINY)
    first = run_json(capsys, *argv)
    second = run_json(capsys, *argv)
    assert first.pop("seconds") > 0 and second.pop("seconds") > 0
    assert first == second
    other = run_json(capsys, "eigen", "--env", "grid:tworoom", "--seed", "6", *TINY)
    assert other["cosine"] != first["cosine"]


# --- cover-time --------------------------------------------------------------------------------

COVER = ("cover-time", "--env", "grid:fourroom", "--walks", "100", "--seed", "1")


def test_cover_time_with_covering_options(capsys):
    result = run_json(capsys, *COVER, "--method", "covering", "--options", "8")
    assert result["method"] == "covering"
    assert result["options"] == 8
    low, high = result["cover_time_ci95"]
    assert low <= result["cover_time_mean"] <= high
    assert isinstance(result["lambda2"], float)
    # lambda_2 of D - A on fourroom after 4 covering edges (specs/algorithm.md)
    assert round(result["lambda2"], 4) == 0.0646
    assert result["censored"] == 0 and result["walks"] == 100


def test_cover_time_without_options_is_longer(capsys):
    plain = run_json(capsys, *COVER, "--method", "none")
    assert plain["options"] == 0
    assert round(plain["lambda2"], 4) == 0.0229
    low, high = plain["cover_time_ci95"]
    assert low <= plain["cover_time_mean"] <= high
    covering = run_json(capsys, *COVER, "--method", "covering", "--options", "8")
    assert plain["cover_time_mean"] > covering["cover_time_mean"]


def test_cover_time_with_deep_covering_options(capsys):
    result = run_json(capsys, "cover-time", "--env", "grid:fourroom", "--method", "dco",
                      "--options", "1", "--walks", "5", "--max-steps", "50",
                      *TINY_DISCOVERY, *TINY_EIGEN)
    assert result["method"] == "dco"
    assert result["options"] == 1
    assert result["lambda2"] is None      # not point options: no graph edge to add
    assert result["k"] == 30.0
    # 104 cells cannot be covered in 50 steps: every walk is censored at the cap
    assert result["censored"] == 5
    assert result["cover_time_mean"] == 50.0


# --- coverage ----------------------------------------------------------------------------------

def test_coverage_json(capsys):
    result = run_json(capsys, "coverage", "--env", "grid:tworoom", "--options", "1", "--steps",
                      "50", "--seeds", "2", *TINY_DISCOVERY, *TINY_EIGEN)
    assert result["options"] == 1
    assert result["steps"] == 50
    assert result["seeds"] == [0, 1]
    for key in ("without", "with"):
        per_seed = result[f"per_seed_{key}"]
        assert len(per_seed) == 2 and all(0.0 <= v <= 1.0 for v in per_seed)
        assert result[f"coverage_{key}"] == pytest.approx(np.mean(per_seed))


# --- bad input ---------------------------------------------------------------------------------

def _assert_one_line_error(rc, out, err):
    assert rc == 2
    assert out == ""
    assert err.startswith("covering: error: ")
    assert err.count("\n") == 1 and err.endswith("\n")
    assert "Traceback" not in err


@pytest.mark.parametrize(("argv", "says"), [
    (["eigen", "--env", "grid:tworoom", "--eta", "0", *TINY], "eta"),
    (["eigen", "--env", "grid:tworoom", "--eta", "-1", *TINY], "eta"),
    (["eigen", "--env", "grid:tworoom", "--eta", "nan", *TINY], "eta"),
    (["coverage", "--env", "grid:tworoom", "--k", "150"], "percentile"),
    (["coverage", "--env", "grid:tworoom", "--k", "-5"], "percentile"),
    (["cover-time", "--env", "grid:tworoom", "--method", "dco", "--k", "150"], "percentile"),
    (["eigen", "--env", "grid:nope", *TINY], "nope"),
    (["eigen", "--env", "nomap", *TINY], "KIND:NAME"),
    (["eigen", "--env", "maze:fourroom", *TINY], "maze"),
    (["eigen", "--env", "grid:missing/map.txt", *TINY], "does not exist"),
    (["cover-time", "--env", "grid:fourroom", "--method", "covering", "--options", "3"],
     "even"),
    (["eigen", "--env", "grid:tworoom", "--train-steps", "0"], "train_steps"),
    (["eigen", "--env", "grid:tworoom", "--transitions", "0"], "transitions"),
    (["coverage", "--env", "grid:tworoom", "--options", "0"], "options"),
    (["coverage", "--env", "grid:tworoom", "--walks", "1"], "walks"),
    (["cover-time", "--env", "grid:fourroom", "--walks", "0"], "n_walks"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, says):
    rc, out, err = run(capsys, *argv)
    _assert_one_line_error(rc, out, err)
    assert says in err


def test_map_file_with_an_unknown_character(capsys, tmp_path):
    path = tmp_path / "bad.txt"
    path.write_text("----\n--Q-\n")
    rc, out, err = run(capsys, "eigen", "--env", f"grid:{path}", *TINY)
    _assert_one_line_error(rc, out, err)
    assert "'Q'" in err and "line 2, column 3" in err


def test_ragged_map_file(capsys, tmp_path):
    path = tmp_path / "ragged.txt"
    path.write_text("----\n---\n")
    rc, out, err = run(capsys, "eigen", "--env", f"grid:{path}", *TINY)
    _assert_one_line_error(rc, out, err)
    assert "ragged" in err


@pytest.mark.parametrize("argv", [
    ["eigen", "--objective", "foo"],
    ["cover-time", "--method", "bogus"],
    ["eigen", "--train-steps", "many"],
    ["nosuchcommand"],
    [],
])
def test_argparse_errors_exit_2(capsys, argv):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "error:" in err and "Traceback" not in err


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_coverage_refuses_zero_seeds(capsys):
    rc, out, err = run(capsys, "coverage", "--env", "grid:tworoom", "--seeds", "0", "--json")
    _assert_one_line_error(rc, out, err)


def test_cover_time_dco_refuses_negative_options(capsys):
    rc, out, err = run(capsys, "cover-time", "--env", "grid:fourroom", "--method", "dco",
                       "--options", "-1", "--walks", "2")
    _assert_one_line_error(rc, out, err)


def test_covering_negative_options_suggests_a_valid_count(capsys):
    rc, out, err = run(capsys, "cover-time", "--env", "grid:fourroom", "--method", "covering",
                       "--options", "-2")
    _assert_one_line_error(rc, out, err)
    assert not re.search(r"ask for -\d", err)


# --- --help ------------------------------------------------------------------------------------

def _help(capsys, command):
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    # argparse wraps to the terminal width: compare with whitespace collapsed
    return " ".join(out.split("options:", 1)[1].split())


def _shown(default):
    return "inf" if isinstance(default, float) and math.isinf(default) else str(default)


@pytest.mark.parametrize(("command", "classes", "overrides"), [
    ("eigen", (GridSampleConfig, EigenConfig), {}),
    ("coverage", (DiscoveryConfig, EigenConfig, OptionConfig), {}),
    ("cover-time", (DiscoveryConfig, EigenConfig, OptionConfig), {"start": "uniform"}),
])
def test_help_lists_every_config_field_with_its_default(capsys, command, classes, overrides):
    text = _help(capsys, command)
    for cls in classes:
        for field in dataclasses.fields(cls):
            option = "--" + field.name.replace("_", "-")
            match = re.search(rf" {re.escape(option)}[ ,]", text)
            assert match, f"{option} missing from `{command} --help`"
            default = overrides.get(field.name, field.default)
            # the first default shown after the option is its own, after its help text
            after = text[match.end():]
            start = after.index("(default: ")
            assert after[start:].startswith(f"(default: {_shown(default)})"), \
                f"{option}: expected default {_shown(default)!r}, got {after[start:start + 30]!r}"
            assert field.metadata["help"].split()[0] in after[:start]


def test_help_mentions_the_main_options(capsys):
    eigen = _help(capsys, "eigen")
    assert "--eta FLOAT" in eigen and "(default: 2.0)" in eigen
    assert "--train-steps INT gradient steps of training (default: 4000)" in eigen
    coverage = _help(capsys, "coverage")
    assert "--k FLOAT" in coverage and "(default: 30.0)" in coverage
    assert "--orient {away,toward,none,farthest,distant,latest}" in coverage
    cover = _help(capsys, "cover-time")
    assert "--method {none,covering,dco}" in cover


def test_none_refuses_options_and_directory_is_not_a_map(capsys, tmp_path):
    rc, out, err = run(capsys, "cover-time", "--env", "grid:fourroom", "--options", "4")
    _assert_one_line_error(rc, out, err)
    assert "takes no options" in err
    rc, out, err = run(capsys, "eigen", "--env", f"grid:{tmp_path}")
    _assert_one_line_error(rc, out, err)
    assert "is a directory" in err


def test_an_interrupt_says_how_to_go_on_for_the_command_interrupted():
    import argparse

    from covering.cli import interrupted_hint

    sweep = interrupted_hint(argparse.Namespace(command="sweep", out="runs/x"))
    experiment = interrupted_hint(argparse.Namespace(command="experiment", out="runs"))
    assert "kept in runs/x" in sweep and "--resume" in sweep
    assert "kept in runs" in experiment and "--resume" not in experiment
    assert interrupted_hint(argparse.Namespace(command="eigen")) == ""
