"""Atari: options discovered from pixels (the paper's Section 4.3 and Appendix A.3)."""

from __future__ import annotations

from dataclasses import dataclass

from covering.config.fields import OPTION_REWARDS, arg, require, require_choice, require_percentile
from covering.config.learners import DQNConfig, EigenConfig

ATARI_GAMES = ("montezuma", "mspacman", "amidar")   # covering.envs.atari.GAMES


@dataclass(frozen=True)
class AtariDiscoveryConfig:
    """Per option: random play over the primitives and the options so far, f from single
    84 x 84 greyscale frames, the termination set below f's k-th percentile (the paper: 4),
    and a double-DQN option policy over f's convolutional trunk. The paper samples 200
    trajectories of 2000 steps; the defaults are sized to a 2-core CPU (docs/results/atari.md)."""

    frames: int = arg(12000, "agent steps of random play sampled before each option (4 "
                             "emulator frames each), in episodes of at most `steps`")
    steps: int = arg(1000, "cap on an episode of random play, in agent steps")
    k: float = arg(4.0, "percentile of f below which an option terminates (0-100; the paper: 4)")
    option_reward: str = arg("pseudo", "reward of the option policies: pseudo (the paper's "
                                       "f(s) - f(s')) or goal (+1 on entering the set, targets "
                                       "clipped to [0, 1])", choices=OPTION_REWARDS)
    max_option_steps: int = arg(300, "cap on one option run, in agent steps")
    trajectories: int = arg(50, "runs of each option from the start whose ends are plotted "
                                "(the paper: 50)")
    epsilon: float = arg(0.05, "random actions while an option runs (the paper: 0.05)")
    life_loss_ends: bool = arg(True, "a life lost ends an episode of random play and an "
                                     "option's run (the lives left only ever count down, and "
                                     "f otherwise follows them: docs/results/atari.md)")
    field_only: bool = arg(True, "f and the option policy see the playing field alone, the "
                                 "score and the lives left cut off (clocks random play only "
                                 "moves one way; DQN cut its frames to the playing area)")

    def __post_init__(self):
        require(self.frames > 0 and self.steps > 0,
                f"frames and steps must be positive, got {self.frames} and {self.steps}")
        require_percentile(self.k)
        require_choice("option_reward", self.option_reward, OPTION_REWARDS)
        require(self.max_option_steps >= 1,
                f"max_option_steps must be at least 1, got {self.max_option_steps}")
        require(self.trajectories >= 1, f"trajectories must be at least 1, got {self.trajectories}")
        require(0 <= self.epsilon <= 1, f"epsilon must be in [0, 1], got {self.epsilon}")


# f: the paper's torso (32 8x8/4, 64 4x4/2) and 400 units, eta 1 fixed (Appendix A.3)
ATARI_EIGEN = EigenConfig(hidden=(400,), eta=1.0, eta_scale="fixed", lr=1e-3, batch_size=64,
                          train_steps=1500)
# the option policy's head over f's trunk: 400 units, Adam 1e-4, batch 64, tau 0.001
ATARI_DQN = DQNConfig(hidden=(400,), batch_norm=False, train_steps=4000)


@dataclass(frozen=True)
class AtariRunConfig:
    """One game and seed: `options` options discovered one after another, each from random
    play that includes the ones before it, then each run from the start `trajectories` times
    to see where it terminates, beside random play of the same lengths."""

    game: str = arg("montezuma", "montezuma, mspacman or amidar", choices=ATARI_GAMES)
    options: int = arg(3, "options to discover (the paper: up to 3)")
    discovery: AtariDiscoveryConfig = arg(AtariDiscoveryConfig(), "discovery from random play")
    eigen: EigenConfig = arg(ATARI_EIGEN, "how f is learned from frames")
    dqn: DQNConfig = arg(ATARI_DQN, "the option policies' double DQN over f's trunk")

    def __post_init__(self):
        require_choice("game", self.game, ATARI_GAMES)
        require(self.options >= 1, f"options must be at least 1, got {self.options}")
