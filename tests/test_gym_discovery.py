"""Discovery on any Gymnasium environment: the random behaviour's transitions."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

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


def test_restart_spends_the_steps_over_more_episodes():
    # CartPole's first coordinate is the cart's position: restart once it is right of 0.02
    right = lambda o: o[:, 0] > 0.02   # noqa: E731
    data = sample_env(gym.make("CartPole-v1"), 3, 40, np.random.default_rng(2), restart=right)
    ends = np.flatnonzero(~data.continues)
    assert data.size == 3 * 40 and ends[-1] == data.size - 1 and len(ends) > 3
    # an episode ends exactly where it arrives right of 0.02 (or falls, or hits 40 steps)
    arrived = right(data.next_obs)
    assert arrived.any() and not data.continues[arrived].any()
    assert (np.diff(np.r_[-1, ends]) <= 40).all()
    plain = sample_env(gym.make("CartPole-v1"), 3, 40, np.random.default_rng(2))
    assert (~plain.continues).sum() == 3


def test_the_random_behaviour_needs_a_finite_action_space():
    assert uniform_primitive(gym.spaces.Discrete(3, start=2))(np.random.default_rng(0)) in {2, 3, 4}
    with pytest.raises(ValueError, match="bounded Box"):
        uniform_primitive(gym.spaces.Box(-np.inf, np.inf, (2,)))
    with pytest.raises(ValueError, match="must be positive"):
        sample_env(gym.make("CartPole-v1"), 0, 10, np.random.default_rng(0))


TINY_EIGEN = {"hidden": (16,), "train_steps": 60, "batch_size": 64}


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped")
def test_discover_gives_options_the_wrapper_takes_on_any_env():
    """covering.discover on MountainCar (the generic path, tiny budget): options that start
    where the random walk starts and run in the wrapper, and that save and load back."""
    import covering
    from covering.config import DQNConfig, EigenConfig
    from covering.config.gym import GymDiscoveryConfig

    env = gym.make("MountainCar-v0")
    kwargs = {"config": GymDiscoveryConfig(episodes=2, steps=200),
              "eigen": EigenConfig(**TINY_EIGEN),
              "dqn": DQNConfig(hidden=(16,), batch_norm=False, train_steps=50)}
    options = covering.discover(env, 2, seed=0, **kwargs)
    again = covering.discover("MountainCar-v0", 2, seed=0, **kwargs)
    states = np.random.default_rng(0).uniform([-1.2, -0.07], [0.6, 0.07], (200, 2))
    for a, b in zip(options, again, strict=True):
        assert a.threshold == b.threshold
        np.testing.assert_array_equal(a.policy(states), b.policy(states))
    wrapped = covering.OptionsWrapper(env, options, unavailable="step")
    check_env(wrapped, skip_render_check=True)
    obs, _ = wrapped.reset(seed=0)
    assert wrapped.action_masks()[:3].all() and wrapped.step(3)[4]["option_steps"] >= 1


def test_discover_takes_the_grid_path_on_grids():
    import covering
    from covering.config import EigenConfig
    from covering.envs.grid import GridEnv

    env = GridEnv("fourroom")
    options = covering.discover(env, 1, eigen=EigenConfig(**TINY_EIGEN))
    obs, _ = env.reset(seed=0)
    assert len(options) == 1 and options[0].policy(obs[None]).shape == (1,)
    wrapped = covering.OptionsWrapper(env, options, unavailable="step")
    wrapped.reset(seed=0)
    assert wrapped.step(4)[4]["option"] == 0


def test_discover_refuses_what_it_cannot_take():
    import covering

    with pytest.raises(ValueError, match="not a registered Gymnasium environment"):
        covering.discover("NoSuchEnv-v9")
    with pytest.raises(ValueError, match="needs a Box observation"):
        covering.discover("FrozenLake-v1")
    with pytest.raises(ValueError, match="at least 1"):
        covering.discover("MountainCar-v0", 0)


def test_discover_command_saves_options_that_load_back(tmp_path, capsys):
    import json

    import covering
    from covering.cli import main
    from covering.io import CheckpointError

    out = tmp_path / "options"
    assert main(["discover", "--env", "MountainCar-v0", "--options", "2", "--episodes", "2",
                 "--steps", "200", "--hidden", "16", "--train-steps", "60", "--policy-hidden",
                 "16", "--no-policy-batch-norm", "--policy-train-steps", "50", "--out",
                 str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["options"] == 2 and result["seconds"] > 0
    assert all(0 <= r <= 1 for r in result["reach_rate"])
    env = gym.make("MountainCar-v0")
    options = covering.load_options(out, env=env)
    assert [o.threshold for o in options] == result["thresholds"]
    from dataclasses import replace

    from covering.config.gym import GYM_DQN, GYM_EIGEN, GymDiscoveryConfig

    fresh = covering.discover(env, 2, seed=0, config=GymDiscoveryConfig(episodes=2, steps=200),
                              eigen=replace(GYM_EIGEN, hidden=(16,), train_steps=60),
                              dqn=replace(GYM_DQN, hidden=(16,), batch_norm=False,
                                          train_steps=50))
    states = np.random.default_rng(1).uniform([-1.2, -0.07], [0.6, 0.07], (300, 2))
    for saved, made in zip(options, fresh, strict=True):     # the saved policies act alike
        np.testing.assert_array_equal(saved.policy(states), made.policy(states))
        np.testing.assert_array_equal(saved.termination(states), made.termination(states))
    with pytest.raises(CheckpointError, match="not 'CartPole-v1'"):
        covering.load_options(out, env="CartPole-v1")
