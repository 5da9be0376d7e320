"""Gymnasium environment for Pinball (Konidaris & Barto 2009), as deep covering options uses it.

The physics is rlpy's (specs/pinball.md), run by the numba kernel in `physics.py`; rewards are
the paper's scheme by default (Jinnai et al., ICLR 2020: -0.001 a step, +10 at the goal) or the
classic one. Registered as `covering/Pinball-v0` (the paper's `pinball_medium_gp1`) and one id
per bundled configuration; `vector.PinballVectorEnv` steps many balls per kernel call.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from covering.envs.pinball.config import PinballConfig, load_config
from covering.envs.pinball.physics import ACTION_NONE, N_ACTIONS, step_ball
from covering.envs.pinball.render import PinballRenderer

# Components of v are clipped to [-2, 2] once per step; reflections keep |v| <= 2 sqrt(2)
# (about 2.83) and drag only shrinks it, so 3 bounds every velocity the physics produces.
VELOCITY_BOUND = 3.0


@dataclass(frozen=True)
class RewardScheme:
    """Reward per step: `none` for the no-op, `thrust` for the other actions, `goal` at the goal
    (the goal step gets `goal` alone, as in rlpy)."""

    none: float
    """Reward of a non-goal step taken with action 4 (no thrust)."""
    thrust: float
    """Reward of a non-goal step taken with a thrust (actions 0-3)."""
    goal: float
    """Reward of the step that reaches the goal."""


REWARD_SCHEMES = {
    # Jinnai et al. (2020): the classic rewards scaled by 1/1000, thrust and no-op alike.
    "paper": RewardScheme(none=-0.001, thrust=-0.001, goal=10.0),
    # Konidaris & Barto (2009), rlpy.
    "classic": RewardScheme(none=-1.0, thrust=-5.0, goal=10000.0),
}


def reward_scheme(reward: str | RewardScheme) -> RewardScheme:
    if isinstance(reward, RewardScheme):
        return reward
    if reward not in REWARD_SCHEMES:
        raise ValueError(f"unknown reward scheme {reward!r}: choose one of "
                         f"{', '.join(REWARD_SCHEMES)} or pass a RewardScheme")
    return REWARD_SCHEMES[reward]


def check_noise(action_noise: float) -> float:
    noise = float(action_noise)
    if not 0.0 <= noise <= 1.0:
        raise ValueError(f"action_noise is a probability in [0, 1], got {action_noise!r}")
    return noise


def observation_space(config: PinballConfig) -> spaces.Box:
    """Box over (x, y, xdot, ydot), float64.

    Positions are in [0, 1] after the bounds fallback; the goal state is taken before it, so
    the box widens to the target circle where that pokes out of the unit square.
    """
    tx, ty, tr = config.target
    low = np.array([min(0.0, tx - tr), min(0.0, ty - tr), -VELOCITY_BOUND, -VELOCITY_BOUND])
    high = np.array([max(1.0, tx + tr), max(1.0, ty + tr), VELOCITY_BOUND, VELOCITY_BOUND])
    return spaces.Box(low, high, (4,), np.float64)


def validate_state(state, config: PinballConfig) -> np.ndarray:
    """A reset state as (4,) float64, or ValueError saying what is wrong with it."""
    arr = np.asarray(state, dtype=np.float64)
    if arr.shape != (4,):
        raise ValueError(f"state must be [x, y, xdot, ydot] (4 numbers), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"state {arr.tolist()} has a NaN or infinite component")
    x, y, vx, vy = arr
    if not (0.0 <= x <= 1.0 and 0.0 <= y <= 1.0):
        raise ValueError(f"state position ({x}, {y}) is outside the arena [0, 1] x [0, 1]")
    if max(abs(vx), abs(vy)) > VELOCITY_BOUND:
        raise ValueError(f"state velocity ({vx}, {vy}) is outside [-{VELOCITY_BOUND}, "
                         f"{VELOCITY_BOUND}] (the physics clips it to [-2, 2] anyway)")
    if config.inside_obstacle(arr[None, :2])[0]:
        raise ValueError(f"state position ({x}, {y}) is inside an obstacle of "
                         f"{config.name!r}: choose a free position")
    return arr


class PinballEnv(gym.Env):
    """Pinball: steer a ball around polygonal obstacles to a goal, by thrusts.

    ## Description
    The domain of Konidaris & Barto (2009), with rlpy's physics (specs/pinball.md), and the
    main domain of deep covering options (Jinnai et al., ICLR 2020), which ran it on
    `pinball_medium_gp1` without action noise. A ball of radius r moves in the unit square;
    each action adds an impulse to its velocity, then 20 substeps move it and bounce it off
    the obstacles (mirror reflection off an edge, reversal at a vertex or when two obstacles
    are hit at once), then drag slows it by 0.5%.

    ## Action Space
    `Discrete(5)`: 0 thrust +x, 1 thrust +y, 2 thrust -x, 3 thrust -y, 4 no thrust. A thrust
    adds 0.2 to one velocity component (components are then clipped to [-2, 2]).

    ## Observation Space
    `Box((0, 0, -3, -3), (1, 1, 3, 3), (4,), float64)`: (x, y, xdot, ydot), the whole state.
    Velocity components reach about 2.83 after reflections of a clipped velocity, hence 3.
    The position box widens to the target circle if that pokes out of the unit square.

    ## Rewards
    `reward="paper"` (default): -0.001 per step, +10 on the step that reaches the goal.
    `reward="classic"`: -1 per no-thrust step, -5 per thrust step, +10000 at the goal.
    A `RewardScheme` sets other values.

    ## Starting State
    The configuration's first start, at rest: (0.2, 0.9, 0, 0) on `pinball_medium_gp1`.
    `reset(options={"state": [x, y, xdot, ydot]})` starts anywhere free in the arena (validated:
    four finite numbers, position in [0, 1]^2 outside every obstacle, |velocity| <= 3).

    ## Episode End
    Terminated when the ball's centre enters the target circle (the state returned is the one
    at that substep). Truncation comes from `max_episode_steps` at registration: 1000, the
    paper's offline trajectory length; its online experiments use 500 episodes
    (`gymnasium.make(..., max_episode_steps=500)`).

    ## Arguments
    `config` (bundled name such as "pinball_hard_single", a path to any .cfg file, or a
    `PinballConfig`; default "pinball_medium_gp1"), `reward` ("paper", "classic" or a
    `RewardScheme`), `action_noise` (probability that the action is replaced by a uniformly
    random one, drawn from the env's `np_random`; default 0, rlpy's default was 0.1),
    `render_mode` (None, "rgb_array", "human"; "human" without a display warns and draws
    nothing), `render_size` (pixels, default 400).

    ## Version History
    - v0: initial version, rlpy's physics with mirror reflections (equal to rlpy's
      trigonometric formula within 1e-14).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 20}

    def __init__(self, config: str | Path | PinballConfig = "pinball_medium_gp1",
                 reward: str | RewardScheme = "paper", action_noise: float = 0.0,
                 render_mode: str | None = None, render_size: int = 400):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}: use 'rgb_array' or 'human'")
        self.config = load_config(config)
        self.rewards = reward_scheme(reward)
        self.action_noise = check_noise(action_noise)
        self.render_mode = render_mode
        self.render_size = int(render_size)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.observation_space = observation_space(self.config)
        self._geometry = self.config.geometry
        self._start = tuple(self.config.start_state.tolist())
        self._state = self._start
        self._renderer = None
        if render_mode == "human":
            # Built now so that a missing display is reported at construction.
            self._renderer = PinballRenderer(self.config, self.render_size, "human",
                                             self.metadata["render_fps"])

    @property
    def state(self) -> np.ndarray:
        """(x, y, xdot, ydot) as a fresh float64 array."""
        return np.array(self._state, dtype=np.float64)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        if options.get("state") is not None:
            self._state = tuple(validate_state(options["state"], self.config).tolist())
        else:
            self._state = self._start
        if self.render_mode == "human":
            self.render()
        return self.state, {}

    def step(self, action):
        # Python ints take the fast path; anything else is checked the slow way.
        if type(action) is not int or not 0 <= action < N_ACTIONS:
            action = self._checked_action(action)
        if self.action_noise and self.np_random.random() < self.action_noise:
            action = int(self.np_random.integers(N_ACTIONS))
        x, y, vx, vy, terminated = step_ball(*self._state, action, *self._geometry)
        self._state = (x, y, vx, vy)
        if terminated:
            reward = self.rewards.goal
        elif action == ACTION_NONE:
            reward = self.rewards.none
        else:
            reward = self.rewards.thrust
        if self.render_mode == "human":
            self.render()
        return np.array(self._state, dtype=np.float64), reward, bool(terminated), False, {}

    @property
    def options_name(self) -> str:
        """The environment name options saved for this configuration carry
        (`covering.saved_options`)."""
        return self.config.name

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None: pass render_mode="
                            "'rgb_array' or 'human' to gymnasium.make")
            return None
        if self._renderer is None:
            self._renderer = PinballRenderer(self.config, self.render_size, self.render_mode,
                                             self.metadata["render_fps"])
        if self.render_mode == "rgb_array":
            return self._renderer.frame(self._state)
        self._renderer.show(self._state)
        return None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self):
        # A human window cannot be pickled; the renderer is rebuilt on the next render().
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    def _checked_action(self, action) -> int:
        if isinstance(action, np.ndarray) and action.shape == ():
            action = action.item()
        if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)) \
                or not 0 <= action < N_ACTIONS:
            raise ValueError(f"action {action!r} is not in Discrete(5): use 0 +x, 1 +y, 2 -x, "
                             "3 -y, 4 none")
        return int(action)
