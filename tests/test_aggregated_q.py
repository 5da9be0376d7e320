"""Aggregated Q-iteration: exact Q* of a chain, pessimism where the data is silent, cells, and
an option that walks a corridor."""

import numpy as np
import pytest
from mdps import GAMMA, chain_dataset, chain_q_star, corridor_data, walk_corridor

from covering.learners.aggregated_q import (
    AggregatedQPolicyLearner,
    GridCells,
    aggregated_q_iteration,
)
from covering.options import build_option


def chain_cells():
    phi, action, reward, next_phi, terminal = chain_dataset()
    return phi.argmax(axis=1), action, reward, next_phi.argmax(axis=1), terminal


def test_aggregated_q_iteration_returns_q_star_of_a_chain():
    cell, action, reward, next_cell, terminal = chain_cells()
    result = aggregated_q_iteration(cell, action, reward, next_cell, terminal, 6, 2,
                                    gamma=GAMMA, tol=1e-12)
    assert result.converged and result.iterations <= 10
    np.testing.assert_allclose(result.q[:5], chain_q_star(), atol=1e-12)
    assert (result.q[5] == 0).all() and (result.counts[5] == 0).all()   # the end is never left


def test_a_pair_the_data_never_tried_keeps_value_zero():
    """Drop 'right' from state 3: the data no longer crosses 3 -> 4, so states 0-3 learn
    nothing of the end (their only way there runs through the missing pair)."""
    cell, action, reward, next_cell, terminal = chain_cells()
    keep = ~((cell == 3) & (action == 1))
    result = aggregated_q_iteration(cell[keep], action[keep], reward[keep], next_cell[keep],
                                    terminal[keep], 6, 2, gamma=GAMMA, tol=1e-12)
    assert result.counts[3, 1] == 0
    assert (result.q[:4] == 0).all() and result.q[4, 1] == 1.0


def test_targets_are_averaged_over_a_cell_and_clipped():
    """Two transitions from cell 0 by action 0, rewards 1 and 3 (terminal): Q = mean = 2, or
    mean of the clipped targets (1, 1.5) = 1.25."""
    args = np.array([0, 0]), np.array([0, 0]), np.array([1.0, 3.0]), np.array([1, 1])
    done = np.array([True, True])
    assert aggregated_q_iteration(*args, done, 2, 1, gamma=0.5).q[0, 0] == 2.0
    assert aggregated_q_iteration(*args, done, 2, 1, gamma=0.5,
                                  bounds=(0.0, 1.5)).q[0, 0] == 1.25


def test_grid_cells_by_hand():
    cells = GridCells((0.0, 0.0), (1.0, 2.0), (2, 4))
    assert cells.n_cells == 8
    obs = np.array([[0.1, 0.1], [0.9, 1.9], [0.6, 0.6], [-5.0, 9.0]])
    # row-major: (0.6, 0.6) is x bin 1, y bin 1, cell 5; outside the box: the nearest cell
    assert cells(obs).tolist() == [0, 7, 5, 3]
    with pytest.raises(ValueError, match="2 values"):
        cells(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="low < high"):
        GridCells((0.0,), (0.0,), (2,))


def test_goal_reward_aggregated_option_walks_a_corridor_to_its_set():
    rng = np.random.default_rng(0)
    learner = AggregatedQPolicyLearner(GridCells((0.0,), (1.0,), (40,)), 2, gamma=0.99,
                                       bounds=(0.0, 1.0))
    option, _ = build_option(corridor_data(rng), lambda x: x[:, 0], 10, learner,
                             orient="none", reward="goal", rng=rng)
    assert option.policy.info["converged"]
    assert option.termination(walk_corridor(option, steps=25)).all()


def test_bad_input_gets_a_clear_error():
    cell, action, reward, next_cell, terminal = chain_cells()
    with pytest.raises(ValueError, match="one length"):
        aggregated_q_iteration(cell[:-1], action, reward, next_cell, terminal, 6, 2, gamma=0.9)
    with pytest.raises(ValueError, match="gamma"):
        aggregated_q_iteration(cell, action, reward, next_cell, terminal, 6, 2, gamma=1.0)
    with pytest.raises(ValueError, match="NaN"):
        aggregated_q_iteration(cell, action, reward * np.nan, next_cell, terminal, 6, 2,
                               gamma=0.9)
