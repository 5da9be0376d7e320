"""Report statistics against hand-computed values, and Markdown from a results store."""

import math

import numpy as np
import pytest

from covering.experiments.report import bootstrap_ci, describe, welch


def test_describe_hand_computed():
    d = describe([1.0, 2.0, 3.0, 4.0])
    assert d["mean"] == 2.5 and d["n"] == 4
    assert d["std"] == pytest.approx(math.sqrt(5 / 3))  # sum of squares 5, ddof 1
    assert d["ci_low"] < 2.5 < d["ci_high"]
    assert 1.0 <= d["ci_low"] and d["ci_high"] <= 4.0


def test_bootstrap_ci_edge_cases_and_determinism():
    assert bootstrap_ci([3.0, 3.0, 3.0]) == (3.0, 3.0)
    assert all(math.isnan(v) for v in bootstrap_ci([1.0]))
    values = np.random.default_rng(0).normal(size=20)
    assert bootstrap_ci(values) == bootstrap_ci(values)
    low, high = bootstrap_ci(values)
    # the percentile bootstrap of the mean is close to the normal interval for n = 20
    half = 1.96 * values.std(ddof=0) / math.sqrt(values.size)
    assert low == pytest.approx(values.mean() - half, abs=0.1)
    assert high == pytest.approx(values.mean() + half, abs=0.1)


def test_welch_hand_computed():
    # a: mean 2, var 1; b: mean 19/6, var 19/12; t = (2 - 19/6) / sqrt(1/3 + 19/36)
    t, p = welch([1.0, 2.0, 3.0], [2.0, 3.0, 4.5])
    assert t == pytest.approx((2 - 19 / 6) / math.sqrt(1 / 3 + 19 / 36))
    assert 0.2 < p < 0.35
    assert all(math.isnan(v) for v in welch([1.0], [2.0, 3.0]))
    assert all(math.isnan(v) for v in welch([1.0, 1.0], [2.0, 2.0]))


def test_compare_is_checked_against_the_axis_values(tmp_path):
    from covering.experiments import Sweep, run_sweep
    from covering.experiments.report import load_results, parse_compare

    sweep = Sweep(name="c", task="coverage", seeds=(0,), axes={"walks": [2, 3]},
                  base={"discovery": {"trajectories": 1, "trajectory_length": 20},
                        "eigen": {"train_steps": 5, "hidden": [4], "batch_size": 16}})
    run_sweep(sweep, tmp_path / "c", backend="serial", progress=False)
    results = load_results(tmp_path / "c")
    assert parse_compare("walks:3.0", results) == ("walks", "3")   # numbers match numerically
    with pytest.raises(ValueError, match="baseline '4' is not a value of walks"):
        parse_compare("walks:4", results)
    with pytest.raises(ValueError, match="must be AXIS:BASELINE"):
        parse_compare("steps:3", results)
