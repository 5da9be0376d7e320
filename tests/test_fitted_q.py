"""Fitted Q-iteration: the exact Q* of small MDPs, and the option learner it backs."""

import numpy as np
import pytest
from mdps import GAMMA, chain_dataset, chain_q_star, corridor_data, walk_corridor

from covering.features import FourierBasis
from covering.learners.fitted_q import (
    FittedQPolicyLearner,
    bellman_targets,
    fitted_q_iteration,
)
from covering.options import build_option


def test_bellman_targets_by_hand():
    np.testing.assert_allclose(bellman_targets(np.array([0.5, 1.0]), np.array([3.0, 2.0]),
                                               np.array([False, True]), 0.9),
                               [0.5 + 0.9 * 3.0, 1.0])


def reference_fqi(phi, action, reward, next_phi, terminal, n_actions, gamma, ridge,
                  iterations, bounds=(-np.inf, np.inf)):
    """The textbook iteration, one dense least squares per action and iteration."""
    weights = np.zeros((n_actions, phi.shape[1]))
    for _ in range(iterations):
        targets = bellman_targets(reward, (next_phi @ weights.T).max(axis=1), terminal, gamma)
        targets = np.clip(targets, *bounds)
        for a in range(n_actions):
            x, y = phi[action == a], targets[action == a]
            weights[a] = np.linalg.solve(x.T @ x + ridge * len(x) * np.eye(phi.shape[1]), x.T @ y)
    return weights


def test_fitted_q_iteration_matches_the_textbook_iteration_on_trajectories():
    """Random walks on a ring of 12 states with noisy one-hot-like features; consecutive rows
    continue one another, as the sampler writes them, so the one-pass kernel takes its next
    states from the row below, except at the segment ends."""
    rng = np.random.default_rng(0)
    features = rng.normal(size=(12, 6))
    states = [0]
    actions = rng.integers(0, 2, size=299)
    for a in actions:
        states.append((states[-1] + (1 if a else -1)) % 12)
    states = np.array(states)
    obs, next_obs = states[:-1], states[1:]
    phi, next_phi = features[obs], features[next_obs].copy()
    next_phi[[99, 199]] = features[(next_obs[[99, 199]] + 5) % 12]   # two segment ends
    terminal = next_obs == 6
    reward = terminal.astype(float)
    for bounds in (None, (0.0, 1.0)):
        result = fitted_q_iteration(phi, actions, reward, next_phi, terminal, 2, gamma=0.9,
                                    ridge=1e-3, bounds=bounds, max_iterations=40, tol=1e-12)
        expected = reference_fqi(phi, actions, reward, next_phi, terminal, 2, 0.9, 1e-3, 40,
                                 *([bounds] if bounds else []))
        np.testing.assert_allclose(result.weights, expected, atol=1e-5)


def test_fitted_q_iteration_returns_q_star_of_a_chain():
    phi, action, reward, next_phi, terminal = chain_dataset()
    result = fitted_q_iteration(phi, action, reward, next_phi, terminal, 2, gamma=GAMMA,
                                ridge=1e-12, tol=1e-10)
    assert result.converged
    q = result.weights.T[:5]          # one-hot features: weight = Q(s, a)
    np.testing.assert_allclose(q, chain_q_star(), atol=1e-6)
    # value iteration on a 5-step chain needs about 5 backups, plus one to see nothing move
    assert result.iterations <= 10


def test_clipping_bounds_the_targets_and_iteration_can_stop_unconverged():
    phi, action, reward, next_phi, terminal = chain_dataset()
    capped = fitted_q_iteration(phi, action, 10 * reward, next_phi, terminal, 2, gamma=GAMMA,
                                ridge=1e-12, bounds=(0.0, 1.0), tol=1e-10)
    assert capped.weights.max() <= 1.0 + 1e-9
    short = fitted_q_iteration(phi, action, reward, next_phi, terminal, 2, gamma=GAMMA,
                               max_iterations=2)
    assert not short.converged and short.iterations == 2


def test_fitted_q_iteration_refuses_bad_input():
    phi, action, reward, next_phi, terminal = chain_dataset()
    with pytest.raises(ValueError, match="gamma"):
        fitted_q_iteration(phi, action, reward, next_phi, terminal, 2, gamma=1.0)
    with pytest.raises(ValueError, match="length n"):
        fitted_q_iteration(phi, action[:-1], reward, next_phi, terminal, 2, gamma=GAMMA)
    with pytest.raises(ValueError, match="NaN"):
        fitted_q_iteration(phi, action, reward * np.nan, next_phi, terminal, 2, gamma=GAMMA)


def test_goal_reward_option_walks_a_corridor_to_its_set():
    """A 1-d corridor x in [0, 1], actions -0.05 / +0.05; f = x, so the termination set is
    the low end. Fitted Q on the goal reward must lead every start there."""
    rng = np.random.default_rng(0)
    data = corridor_data(rng)
    learner = FittedQPolicyLearner(FourierBasis([0.0], [1.0], order=5), 2, gamma=0.99,
                                   bounds=(0.0, 1.0))
    option, _ = build_option(data, lambda x: x[:, 0], 10, learner, orient="none",
                             reward="goal", rng=rng)
    assert option.policy.info["converged"]
    assert option.termination(walk_corridor(option, steps=25)).all()   # 18 steps at most
