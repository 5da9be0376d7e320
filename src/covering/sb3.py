"""Stable-Baselines3 on options, as an SMDP: `SMDPReplayBuffer` makes SB3's DQN (and the
other value learners over discrete actions that read `ReplayBufferSamples.discounts`)
bootstrap an option's k steps by gamma^k instead of gamma.

    from stable_baselines3 import DQN
    from covering.sb3 import SMDPReplayBuffer

    wrapped = covering.OptionsWrapper(env, options, gamma=0.98)
    model = DQN("MlpPolicy", wrapped, **smdp_kwargs(wrapped))
    # the same as gamma=0.98, replay_buffer_class=SMDPReplayBuffer,
    #             replay_buffer_kwargs={"gamma": 0.98}

`OptionsWrapper` returns an option's discounted sum of rewards as one reward and its discount
gamma^k in `info["discount"]`. SB3's DQN alone would bootstrap that transition by gamma,
as if the option were one step: an option of k steps then looks k - 1 steps of discounting
closer to what it leads to than it is. The buffer stores each transition's `info["discount"]`
and hands it to the learner (SB3's `ReplayBufferSamples.discounts`, which its n-step returns
use since 2.7), so the target is r + gamma^k max_a Q(s', a), the SMDP Q-learning target
(Sutton, Precup & Singh 1999). Give the wrapper and the learner the same gamma; with
`replay_buffer_kwargs={"gamma": ...}` the buffer checks that the wrapper's discounts are that
gamma to the power k, and refuses a mismatch.

Counted in decisions, as SB3 counts everything: `learning_starts`, `train_freq`,
`target_update_interval` and the exploration schedule (one option is one step to SB3). Vector
observations and images only (`Box`); `Dict` observations and HER are not supported.

Needs the `sb3` extra: `pip install 'covering-options[sb3]'`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

try:
    from stable_baselines3.common.buffers import ReplayBuffer
except ImportError as error:   # pragma: no cover - the message is the point
    raise ImportError("covering.sb3 needs Stable-Baselines3: pip install "
                      "'covering-options[sb3]'") from error


def smdp_kwargs(wrapped) -> dict:
    """The keyword arguments that make an SB3 DQN on `wrapped` (an `OptionsWrapper`, or a
    wrapper around one) an SMDP learner: the wrapper's gamma, and `SMDPReplayBuffer` checking
    it."""
    from covering.wrappers import OptionsWrapper

    options_wrapper = wrapped
    while not isinstance(options_wrapper, OptionsWrapper):
        if not hasattr(options_wrapper, "env"):
            raise TypeError(f"{wrapped!r} holds no covering.OptionsWrapper: wrap the "
                            "environment in one first")
        options_wrapper = options_wrapper.env
    gamma = options_wrapper.gamma
    return {"gamma": gamma, "replay_buffer_class": SMDPReplayBuffer,
            "replay_buffer_kwargs": {"gamma": gamma}}


class SMDPReplayBuffer(ReplayBuffer):
    """SB3's replay buffer, holding each transition's discount gamma^k from
    `OptionsWrapper`'s `info["discount"]` (module docstring). A transition without one is an
    error: the environment is not an `OptionsWrapper`. `gamma`, where given, is the learner's,
    and a discount other than gamma^k (k from `info["option_steps"]`) is an error."""

    def __init__(self, buffer_size: int, observation_space, action_space, *args,
                 gamma: float | None = None, **kwargs):
        from gymnasium import spaces

        if not isinstance(observation_space, spaces.Box):
            raise TypeError(f"SMDPReplayBuffer stores Box observations, not "
                            f"{type(observation_space).__name__}: flatten the observation "
                            "(gymnasium.wrappers.FlattenObservation) before OptionsWrapper")
        super().__init__(buffer_size, observation_space, action_space, *args, **kwargs)
        self.gamma = gamma
        self.discounts = np.zeros((self.buffer_size, self.n_envs), dtype=np.float32)

    def add(self, obs: np.ndarray, next_obs: np.ndarray, action: np.ndarray,
            reward: np.ndarray, done: np.ndarray, infos: list[dict[str, Any]]) -> None:
        if not all("discount" in info for info in infos):
            raise ValueError("SMDPReplayBuffer needs info['discount'] (gamma^k) from each "
                             "step: wrap the environment in covering.OptionsWrapper")
        discounts = [info["discount"] for info in infos]
        if self.gamma is not None:
            for info, discount in zip(infos, discounts, strict=True):
                expected = self.gamma ** info.get("option_steps", 1)
                if not np.isclose(discount, expected, rtol=1e-6):
                    raise ValueError(
                        f"the environment discounts {info.get('option_steps', 1)} steps by "
                        f"{discount:.6g}, the learner's gamma {self.gamma} by {expected:.6g}: "
                        f"give OptionsWrapper gamma={self.gamma}")
        self.discounts[self.pos] = discounts
        super().add(obs, next_obs, action, reward, done, infos)

    def _get_samples(self, batch_inds: np.ndarray, env=None):
        # SB3 draws which env each sample comes from inside _get_samples, from numpy's global
        # generator: replay that one draw to read the discounts of the same samples.
        state = np.random.get_state()  # noqa: NPY002 (SB3's own generator)
        samples = super()._get_samples(batch_inds, env=env)
        after = np.random.get_state()  # noqa: NPY002 (SB3's own generator)
        np.random.set_state(state)  # noqa: NPY002 (SB3's own generator)
        size = (len(batch_inds),)
        env_indices = np.random.randint(0, high=self.n_envs, size=size)  # noqa: NPY002
        np.random.set_state(after)  # noqa: NPY002 (SB3's own generator)
        discounts = self.discounts[batch_inds, env_indices].reshape(-1, 1)
        return samples._replace(discounts=self.to_torch(discounts))
