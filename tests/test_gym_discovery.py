"""Discovery on any Gymnasium environment: the random behaviour's transitions."""

import gymnasium as gym
import numpy as np
import pytest

from covering.gym_discovery import sample_env, uniform_primitive
from covering.options import Option


def test_sample_env_chains_its_transitions_and_ends_episodes():
    env = gym.make("CartPole-v1")
    data = sample_env(env, 4, 30, np.random.default_rng(0))
    ends = np.flatnonzero(~data.continues)
    assert len(ends) == 4 and ends[-1] == data.size - 1
    inside = np.flatnonzero(data.continues)
    np.testing.assert_array_equal(data.next_obs[inside], data.obs[inside + 1])
    assert set(np.unique(data.action)) <= {0, 1} and data.obs.shape[1:] == (4,)
    again = sample_env(gym.make("CartPole-v1"), 4, 30, np.random.default_rng(0))
    for a, b in zip(data, again, strict=True):
        if a is not None:
            np.testing.assert_array_equal(a, b)


def test_sample_env_runs_the_options_it_picks():
    push_left = Option(initiation=lambda o: np.ones(len(o), bool),
                       termination=lambda o: np.zeros(len(o), bool),
                       policy=lambda o: np.zeros(len(o), int), max_steps=5)
    data = sample_env(gym.make("CartPole-v1"), 20, 40, np.random.default_rng(1),
                      options=(push_left,))
    # runs of five pushes left come from the option (a primitive picks each action anew)
    runs = np.diff(np.flatnonzero(np.diff(np.r_[1, data.action, 1]) != 0))
    assert runs.max() >= 5 and np.mean(data.action == 0) > 0.6


def test_the_random_behaviour_needs_a_finite_action_space():
    assert uniform_primitive(gym.spaces.Discrete(3, start=2))(np.random.default_rng(0)) in {2, 3, 4}
    with pytest.raises(ValueError, match="bounded Box"):
        uniform_primitive(gym.spaces.Box(-np.inf, np.inf, (2,)))
    with pytest.raises(ValueError, match="must be positive"):
        sample_env(gym.make("CartPole-v1"), 0, 10, np.random.default_rng(0))
