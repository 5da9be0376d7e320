"""covering.sb3: SB3's replay buffer carrying each option's gamma^k to the learner, checked
on samples whose discounts are known by construction, and on DQN over the corridor's option."""

import gymnasium as gym
import numpy as np
import pytest
import torch

pytest.importorskip("stable_baselines3")

from stable_baselines3 import DQN  # noqa: E402
from stable_baselines3.common.buffers import ReplayBuffer  # noqa: E402

from covering.sb3 import SMDPReplayBuffer, smdp_kwargs  # noqa: E402
from covering.wrappers import OptionsWrapper  # noqa: E402
from tests.test_wrappers import column, corridor, walk_right  # noqa: E402

SPACE = gym.spaces.Box(-10, 10, (1,), dtype=np.float32)


def filled(buffer_class, n_envs: int = 2, steps: int = 40, **kwargs):
    """Transitions whose reward r (per env) has discount r / 100 and observation r."""
    buffer = buffer_class(50, SPACE, gym.spaces.Discrete(3), device="cpu", n_envs=n_envs,
                          **kwargs)
    for t in range(steps):
        rewards = np.array([t + 0.5 * e for e in range(n_envs)], dtype=np.float32)
        infos = [{"discount": r / 100} for r in rewards]
        buffer.add(rewards[:, None], rewards[:, None], np.zeros((n_envs, 1)), rewards,
                   np.zeros(n_envs), infos)
    return buffer


# SB3's memory-saving layout (one array for obs and next obs) samples through another path;
# 70 steps into 50 slots wrap around
LAYOUTS = [{}, {"optimize_memory_usage": True, "handle_timeout_termination": False,
                "steps": 70}]


@pytest.mark.parametrize("layout", LAYOUTS)
def test_each_sample_carries_its_own_discount_and_numpy_draws_stay_as_sb3s(layout):
    buffer = filled(SMDPReplayBuffer, **layout)
    np.random.seed(3)  # noqa: NPY002 (SB3's own generator)
    samples = buffer.sample(64)
    after = np.random.get_state()[1].copy()  # noqa: NPY002 (SB3's own generator)
    rewards = samples.rewards.numpy().ravel()
    assert len(set(rewards)) > 10                        # both envs, many steps
    np.testing.assert_allclose(samples.discounts.numpy().ravel(), rewards / 100, rtol=1e-6)
    np.testing.assert_array_equal(samples.observations.numpy().ravel(), rewards)
    np.random.seed(3)  # noqa: NPY002 (SB3's own generator)
    plain = filled(ReplayBuffer, **layout).sample(64)
    assert plain.discounts is None
    np.testing.assert_array_equal(plain.rewards.numpy(), samples.rewards.numpy())
    np.testing.assert_array_equal(np.random.get_state()[1], after)  # noqa: NPY002 (SB3's own generator)


def test_bad_steps_and_spaces_are_refused():
    buffer = SMDPReplayBuffer(10, SPACE, gym.spaces.Discrete(3), device="cpu", gamma=0.9)
    step = (np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), np.zeros(1), np.zeros(1))
    with pytest.raises(ValueError, match="covering.OptionsWrapper"):
        buffer.add(*step, [{}])
    with pytest.raises(ValueError, match="give OptionsWrapper gamma=0.9"):
        buffer.add(*step, [{"discount": 0.99**3, "option_steps": 3}])
    buffer.add(*step, [{"discount": 0.9**3, "option_steps": 3}])
    assert buffer.discounts[0, 0] == pytest.approx(0.729)
    with pytest.raises(TypeError, match="holds no covering.OptionsWrapper"):
        smdp_kwargs(corridor())
    with pytest.raises(TypeError, match="FlattenObservation"):
        SMDPReplayBuffer(10, gym.spaces.Dict({"x": SPACE}), gym.spaces.Discrete(3))


def test_dqn_over_an_option_stores_gamma_to_the_k():
    torch.set_num_threads(1)
    env = OptionsWrapper(corridor(), [walk_right(until=4)], gamma=0.9, unavailable="step")
    kwargs = smdp_kwargs(gym.wrappers.RecordEpisodeStatistics(env))
    assert kwargs == {"gamma": 0.9, "replay_buffer_class": SMDPReplayBuffer,
                      "replay_buffer_kwargs": {"gamma": 0.9}}
    model = DQN("MlpPolicy", env, learning_starts=50, train_freq=4, seed=0, device="cpu",
                **kwargs)
    model.learn(200)
    buffer = model.replay_buffer
    stored = slice(0, buffer.pos)
    discounts = buffer.discounts[stored, 0]
    picked_option = buffer.actions[stored, 0, 0] == 4
    # the option walks from its column to column 4 (or one step where it cannot start)
    steps = np.maximum(4 - column(buffer.observations[stored, 0]), 1)
    np.testing.assert_allclose(discounts[picked_option], 0.9 ** steps[picked_option], rtol=1e-6)
    np.testing.assert_allclose(discounts[~picked_option], 0.9, rtol=1e-6)
    assert picked_option.any() and (steps[picked_option] > 1).any()
    # and what DQN's update reads: the discount of each sampled transition's own k
    samples = buffer.sample(256)
    sampled_steps = np.maximum(4 - column(samples.observations.numpy()), 1)
    sampled_option = samples.actions.numpy()[:, 0] == 4
    expected = np.where(sampled_option, 0.9 ** sampled_steps, 0.9)
    np.testing.assert_allclose(samples.discounts.numpy()[:, 0], expected, rtol=1e-6)
