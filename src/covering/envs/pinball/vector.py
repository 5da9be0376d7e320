"""A Gymnasium vector environment over the batched Pinball kernel (Konidaris & Barto 2009).

All sub-environments share one configuration and are stepped by one call of
`physics.step_batch_into`, which runs exactly the arithmetic of `PinballEnv` (specs/pinball.md),
so sampling many trajectories costs one Python call per time step instead of one per ball.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from covering.envs.pinball.config import PinballConfig, load_config
from covering.envs.pinball.env import (
    RewardScheme,
    check_noise,
    observation_space,
    reward_scheme,
    validate_state,
)
from covering.envs.pinball.physics import ACTION_NONE, N_ACTIONS, step_batch_into


class PinballVectorEnv(VectorEnv):
    """`num_envs` Pinball balls stepped together; each sub-environment is a `PinballEnv`.

    Autoreset follows Gymnasium's default, `AutoresetMode.NEXT_STEP` (also in
    `metadata["autoreset_mode"]`): the step on which sub-environment i terminates or is
    truncated returns its final observation; on the next call to `step` its action is ignored
    and it is reset instead, returning the reset observation with reward 0 and terminated and
    truncated False.

    Arguments are those of `PinballEnv` plus `num_envs` and `max_episode_steps` (truncation
    after that many steps, as the TimeLimit wrapper does for the single env; `make_vec` passes
    the registered 1000). Action noise draws from the vector env's one `np_random`, seeded by
    `reset(seed=...)`. `reset(options=...)` accepts `"state"`, one [x, y, xdot, ydot] for every
    ball or an (num_envs, 4) array, and `"reset_mask"`, (num_envs,) bool, to reset only some
    sub-environments. Rendering is not offered: render one `PinballEnv` instead.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, config: str | Path | PinballConfig = "pinball_medium_gp1",
                 reward: str | RewardScheme = "paper", action_noise: float = 0.0,
                 max_episode_steps: int | None = None, render_mode: str | None = None):
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError("PinballVectorEnv does not render: render a PinballEnv instead")
        if max_episode_steps is not None and int(max_episode_steps) < 1:
            raise ValueError(f"max_episode_steps must be at least 1, got {max_episode_steps!r}")
        self.num_envs = int(num_envs)
        self.config = load_config(config)
        self.rewards = reward_scheme(reward)
        self.action_noise = check_noise(action_noise)
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.render_mode = None
        self.single_observation_space = observation_space(self.config)
        self.single_action_space = spaces.Discrete(N_ACTIONS)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._geometry = self.config.geometry
        self._start = self.config.start_state
        self.states = np.tile(self._start, (self.num_envs, 1))
        self.elapsed = np.zeros(self.num_envs, dtype=np.int64)
        self._terminated = np.zeros(self.num_envs, dtype=np.bool_)
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        mask = options.get("reset_mask")
        if mask is None:
            mask = np.ones(self.num_envs, dtype=np.bool_)
        else:
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_:
                raise ValueError(f"reset_mask must be {self.num_envs} booleans, got shape "
                                 f"{mask.shape} dtype {mask.dtype}")
        self.states[mask] = self._start_states(options.get("state"))[mask]
        self.elapsed[mask] = 0
        self._autoreset[mask] = False
        return self.states.copy(), {}

    def step(self, actions):
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs,) or not np.issubdtype(actions.dtype, np.integer) \
                or actions.min() < 0 or actions.max() >= N_ACTIONS:
            raise ValueError(f"actions must be {self.num_envs} integers in 0..4, got "
                             f"{actions!r}")
        actions = actions.astype(np.int64)
        if self.action_noise:
            noisy = self.np_random.random(self.num_envs) < self.action_noise
            actions[noisy] = self.np_random.integers(N_ACTIONS, size=int(noisy.sum()))
        step_batch_into(self.states, actions, *self._geometry, self.states, self._terminated)
        terminated = self._terminated.copy()
        self.elapsed += 1
        rewards = np.where(actions == ACTION_NONE, self.rewards.none, self.rewards.thrust)
        rewards[terminated] = self.rewards.goal
        if self.max_episode_steps is None:
            truncated = np.zeros(self.num_envs, dtype=np.bool_)
        else:
            truncated = self.elapsed >= self.max_episode_steps

        # NEXT_STEP autoreset: what ended on the previous call is reset now, not stepped.
        resetting = self._autoreset
        if resetting.any():
            self.states[resetting] = self._start
            self.elapsed[resetting] = 0
            rewards[resetting] = 0.0
            terminated[resetting] = False
            truncated[resetting] = False
        self._autoreset = terminated | truncated
        return self.states.copy(), rewards, terminated, truncated, {}

    def _start_states(self, state) -> np.ndarray:
        if state is None:
            return np.tile(self._start, (self.num_envs, 1))
        arr = np.asarray(state, dtype=np.float64)
        if arr.shape == (4,):
            arr = np.tile(arr, (self.num_envs, 1))
        if arr.shape != (self.num_envs, 4):
            raise ValueError(f"state must be [x, y, xdot, ydot] or ({self.num_envs}, 4), got "
                             f"shape {arr.shape}")
        return np.stack([validate_state(row, self.config) for row in arr])
