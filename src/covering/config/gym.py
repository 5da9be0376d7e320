"""Deep covering options on any Gymnasium environment (`covering.gym_discovery`)."""

from __future__ import annotations

from dataclasses import dataclass

from covering.config.fields import (
    OPTION_REWARDS,
    ORIENTATIONS,
    arg,
    require,
    require_choice,
    require_percentile,
)
from covering.config.learners import DDPGConfig, DQNConfig, EigenConfig


@dataclass(frozen=True)
class GymDiscoveryConfig:
    """Per option: episodes of the uniform random behaviour over the primitives and the options
    so far, f, the termination set below f's k-th percentile, and the option policy learned
    off-policy (double DQN over discrete actions, DDPG over continuous ones)."""

    episodes: int = arg(20, "episodes sampled before each option")
    steps: int = arg(1000, "cap on an episode, in steps (the environment's own time limit "
                           "may end it sooner)")
    k: float = arg(10.0, "percentile of f below which an option terminates (0-100)")
    orient: str = arg("away", "sign of f: away (termination set away from the start), toward, "
                              "none, farthest or distant (covering.options)",
                      choices=ORIENTATIONS)
    option_reward: str = arg("goal", "reward of the option policies: goal (+1 on entering the "
                                     "termination set, targets clipped to [0, 1]) or pseudo "
                                     "(the paper's f(s) - f(s'))", choices=OPTION_REWARDS)
    max_option_steps: int = arg(200, "cap on one option run, in primitive steps (0: no cap)")

    def __post_init__(self):
        require(self.episodes > 0 and self.steps > 0,
                f"episodes and steps must be positive, got {self.episodes} and {self.steps}")
        require_percentile(self.k)
        require_choice("orient", self.orient, ORIENTATIONS)
        require_choice("option_reward", self.option_reward, OPTION_REWARDS)
        require(self.max_option_steps >= 0,
                f"max_option_steps must be >= 0 (0: no cap), got {self.max_option_steps}")


# f and the option policies of a small environment: two layers of 64, a few thousand steps
GYM_EIGEN = EigenConfig(hidden=(64, 64), eta=1.0, train_steps=2000)
GYM_DQN = DQNConfig(hidden=(64, 64), batch_norm=False, lr=1e-3, tau=0.01, train_steps=5000)
GYM_DDPG = DDPGConfig(actor_hidden=(64, 64), critic_hidden=(64, 64), train_steps=5000)
