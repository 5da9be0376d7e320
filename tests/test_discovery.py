"""Offline discovery pieces: a Fourier option policy trained off-policy reaches its
termination set; Pinball sampling with options; coverage; options saved and loaded."""

import json

import numpy as np
import pytest
from test_options import ColumnEigenfunction  # f = the column of an xy observation

from covering.config import EigenConfig, PinballDiscoveryConfig, QConfig
from covering.discovery import (
    DiscoveredOption,
    coverage_cells,
    option_learner,
    pinball_basis,
    policy_record,
    sample_pinball,
    visited_fraction,
)
from covering.eigenfunction import train_eigenfunction
from covering.envs import load_map
from covering.envs.grid import cell_observations
from covering.envs.pinball.config import load_config
from covering.features import FourierBasis
from covering.io import CheckpointError
from covering.learners.qlearning import FourierPolicyLearner
from covering.options import build_option
from covering.sampling import sample_grid_transitions
from covering.saved_options import load_discovered, load_options, save_options


def test_fourier_option_policy_reaches_its_termination_set_on_a_grid():
    grid = load_map("9x9grid")
    rng = np.random.default_rng(0)
    data = sample_grid_transitions(grid, 20_000, 50, rng, obs_kind="xy", start="uniform")
    learner = FourierPolicyLearner(FourierBasis([0.0, 0.0], [1.0, 1.0], order=3), 4,
                                   QConfig(gamma=0.9), passes=20)
    option, _ = build_option(data, ColumnEigenfunction(), 20, learner, orient="none", rng=rng)
    cells = cell_observations(grid, "xy")
    starts = np.flatnonzero(option.initiation(cells))
    assert starts.size > grid.n_states // 2
    for cell in starts:
        for _ in range(3 * grid.width):
            if option.termination(cells[cell][None])[0]:
                break
            cell = int(grid.next_cell[cell, int(option.policy(cells[cell][None])[0])])
        assert option.termination(cells[cell][None])[0], f"stuck in cell {grid.cells[cell]}"


@pytest.fixture(scope="module")
def pinball():
    return load_config("pinball_medium_gp1")


def test_sample_pinball_segments_and_positions(pinball):
    data, positions = sample_pinball(pinball, (), 3, 50, np.random.default_rng(0))
    assert positions.shape == (3, 51, 2)
    np.testing.assert_allclose(positions[:, 0], np.tile(pinball.start_state[:2], (3, 1)))
    ends = np.flatnonzero(~data.continues)
    assert ends.size == 3 and ends[-1] == data.size - 1
    inner = np.flatnonzero(data.continues)
    np.testing.assert_array_equal(data.next_obs[inner], data.obs[inner + 1])
    again, _ = sample_pinball(pinball, (), 3, 50, np.random.default_rng(0))
    np.testing.assert_array_equal(again.obs, data.obs)


def test_visited_fraction(pinball):
    free = coverage_cells(pinball, 20)
    assert 0 < free.sum() < 400
    one_cell = np.array([[[0.21, 0.91], [0.22, 0.92]]])   # the start's cell only
    assert visited_fraction(pinball, one_cell, 20) == pytest.approx(1 / free.sum())
    everywhere = np.stack(np.meshgrid((np.arange(20) + 0.5) / 20, (np.arange(20) + 0.5) / 20,
                                      indexing="ij"), axis=-1).reshape(1, -1, 2)
    assert visited_fraction(pinball, everywhere, 20) == 1.0


@pytest.fixture(scope="module")
def tiny_options(pinball):
    """Two options from a quick f: enough to check saving, loading and sampling with them."""
    rng = np.random.default_rng(0)
    basis = pinball_basis(pinball, 2)
    learner = FourierPolicyLearner(basis, 5, QConfig(order=2), passes=2)
    found = []
    for i in range(2):
        data, _ = sample_pinball(pinball, tuple(d.option for d in found), 5, 200, rng)
        f, _ = train_eigenfunction(data, EigenConfig(train_steps=30, batch_size=64, hidden=(8,),
                                                     eta=1.0), seed=i)
        option, f = build_option(data, f, 30, learner, start_obs=pinball.start_state[None],
                                 rng=rng, max_steps=50)
        found.append(DiscoveredOption(option, f, data.size, 0.0))
    return found, basis


def test_sampling_with_options_records_primitive_actions(pinball, tiny_options):
    found, _ = tiny_options
    data, _ = sample_pinball(pinball, tuple(d.option for d in found), 4, 100,
                             np.random.default_rng(1))
    assert data.action.min() >= 0 and data.action.max() <= 4


def test_saved_options_round_trip_and_refusals(tmp_path, pinball, tiny_options):
    found, basis = tiny_options
    policy = {"learner": "sgd", "reward": "pseudo", "gamma": 0.9, "order": 2}
    save_options(tmp_path / "opts", found, env=pinball.name, basis=basis, policy=policy)
    loaded, meta = load_discovered(tmp_path / "opts", env=pinball.name)
    options = tuple(d.option for d in loaded)
    assert meta["policy"] == policy   # the options' own discount, not the agent's
    assert [o.max_steps for o in options] == [50, 50]
    states = np.random.default_rng(2).uniform([0, 0, -1, -1], [1, 1, 1, 1], size=(200, 4))
    for loaded, original in zip(options, (d.option for d in found), strict=True):
        np.testing.assert_array_equal(loaded.termination(states), original.termination(states))
        np.testing.assert_array_equal(loaded.policy(states), original.policy(states))
        assert loaded.threshold == original.threshold
    with pytest.raises(CheckpointError, match="options for 'pinball_medium_gp1', not 'other'"):
        load_options(tmp_path / "opts", env="other")
    meta_path = tmp_path / "opts" / "options.json"
    edited = json.loads(meta_path.read_text()) | {"version": "0.0.1"}
    meta_path.write_text(json.dumps(edited))
    with pytest.raises(CheckpointError, match="written by covering 0.0.1"):
        load_options(tmp_path / "opts", env=pinball.name)
    meta_path.write_text("{not json")
    with pytest.raises(CheckpointError, match="not valid JSON"):
        load_options(tmp_path / "opts", env=pinball.name)
    with pytest.raises(CheckpointError, match="missing"):
        load_options(tmp_path / "nothing", env=pinball.name)


def test_cells_option_learner_saves_and_loads(tmp_path, pinball):
    """The "cells" learner's options (a Q table over a grid of cells) round-trip through the
    saved-options files like the linear ones."""
    rng = np.random.default_rng(0)
    data, _ = sample_pinball(pinball, (), 5, 200, rng)
    f, _ = train_eigenfunction(data, EigenConfig(train_steps=5, batch_size=32, hidden=(4,)))
    discovery = PinballDiscoveryConfig(option_learner="cells")
    basis = pinball_basis(pinball, 3)
    option, f = build_option(data, f, 30, option_learner(basis, discovery, QConfig()),
                             orient="none", reward="goal", rng=rng, max_steps=50)
    assert option.policy.info["converged"]
    policy = policy_record(discovery, QConfig())
    assert policy["bins"] == [20, 20, 3, 3]
    save_options(tmp_path / "cells", [DiscoveredOption(option, f, data.size, 0.0)],
                 env=pinball.name, basis=basis, policy=policy)
    (loaded,) = load_options(tmp_path / "cells", env=pinball.name)
    states = np.random.default_rng(2).uniform([0, 0, -1, -1], [1, 1, 1, 1], size=(200, 4))
    np.testing.assert_array_equal(loaded.policy(states), option.policy(states))
    np.testing.assert_array_equal(loaded.termination(states), option.termination(states))
