"""DIAYN (Eysenbach et al. 2019), the paper's skill-discovery baseline: its SAC skill learner
and its pretraining (../shared/specs/learners.md, DIAYN)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from covering.config.fields import arg, require


def require_widths(name: str, widths: tuple[int, ...]) -> None:
    require(len(widths) >= 1 and all(w > 0 for w in widths),
            f"{name} must list positive layer widths, got {widths}")


@dataclass(frozen=True)
class SACConfig:
    """Soft actor-critic (Haarnoja et al. 2018), the skill learner: twin Q networks, a policy,
    and the entropy weight alpha. Defaults are the reference DIAYN's (`haarnoja/sac`,
    `examples/mujoco_all_diayn.py`): 300-300 networks, Adam 3e-4, batch 128, tau 0.01; alpha
    fixed at its entropy scale 0.1 for continuous actions. Discrete actions (Pinball) learn
    alpha towards a target entropy of `target_entropy` x log |A|: `Discrete-DIAYN-PyTorch`
    uses 0.98, and DIAYN's pretraining takes 0.5 (`DIAYNConfig.sac`)."""

    hidden: tuple[int, ...] = arg((300, 300), "hidden layer widths of the policy and both Qs")
    lr: float = arg(3e-4, "Adam learning rate of the policy, the Qs and alpha")
    batch_size: int = arg(128, "transitions per update")
    gamma: float = arg(0.99, "discount")
    tau: float = arg(0.01, "target Q networks' update rate per update")
    alpha: float = arg(0.1, "entropy weight, fixed (continuous actions; the reference's scale)")
    target_entropy: float = arg(0.98, "discrete actions: alpha is learned so that the policy's "
                                      "entropy tends to this fraction of log |A| (0: alpha "
                                      "fixed there too)")

    def __post_init__(self):
        require_widths("sac.hidden", self.hidden)
        require(self.lr > 0, f"sac.lr must be positive, got {self.lr}")
        require(self.batch_size > 1, f"sac.batch_size must be at least 2, got {self.batch_size}")
        require(0 <= self.gamma < 1, f"sac.gamma must be in [0, 1), got {self.gamma}")
        require(0 < self.tau <= 1, f"sac.tau must be in (0, 1], got {self.tau}")
        require(self.alpha > 0 and math.isfinite(self.alpha),
                 f"sac.alpha must be a positive number, got {self.alpha}")
        require(0 <= self.target_entropy < 1,
                 f"sac.target_entropy must be in [0, 1), got {self.target_entropy}")


@dataclass(frozen=True)
class DIAYNConfig:
    """Pretraining skills without reward (DIAYN) and using them as options. A skill z is drawn
    uniformly once per episode and given to the policy one-hot; a discriminator q(z | s) over
    the observation learns by cross-entropy, and the skill's reward is log q(z | s') - log p(z).
    The paper pretrains as long as dco samples (300 episodes of 1000 steps) and gives up to 3
    skills to the high level, each initiating everywhere and ending with probability 0.1 per
    step."""

    skills: int = arg(3, "skills to learn")
    episodes: int = arg(300, "pretraining episodes (the paper: as long as dco's sampling)")
    steps: int = arg(1000, "steps per pretraining episode")
    parallel: int = arg(10, "episodes run side by side (one batched policy call per step)")
    updates_per_step: int = arg(1, "SAC and discriminator updates per step of the `parallel` "
                                   "episodes: 1 is one update per `parallel` transitions")
    learning_starts: int = arg(2000, "transitions gathered before the first update")
    discriminator_hidden: tuple[int, ...] = arg((300, 300), "hidden widths of q(z | s)")
    discriminator_lr: float = arg(3e-4, "Adam learning rate of the discriminator")
    termination: float = arg(0.1, "probability per step that a skill run as an option ends "
                                  "(the paper tried 0, 0.01, 0.1 and 0.5 and chose 0.1)")
    held_out_episodes: int = arg(5, "episodes per skill, after training, over whose states the "
                                    "discriminator's held-out accuracy is measured")
    sac: SACConfig = arg(SACConfig(target_entropy=0.5),
                         "the skill learner. Its discrete target entropy is 0.5 log |A|: at "
                         "0.98 log |A| (Discrete-DIAYN-PyTorch's) alpha grows to about 20 and "
                         "holds every skill near uniform, and 3 skills in the empty Pinball box "
                         "were told apart in 0.76 of held-out states (seed 0), against 1.00 at "
                         "0.5 (seeds 0-2; docs/results/diayn.md)")

    def __post_init__(self):
        require(self.skills >= 1, f"skills must be at least 1, got {self.skills}")
        require(self.episodes > 0, f"episodes must be positive, got {self.episodes}")
        require(self.steps > 0, f"steps must be positive, got {self.steps}")
        require(self.parallel > 0, f"parallel must be positive, got {self.parallel}")
        require(self.updates_per_step >= 1,
                 f"updates_per_step must be at least 1, got {self.updates_per_step}")
        require(self.learning_starts >= 0,
                 f"learning_starts must be >= 0, got {self.learning_starts}")
        require_widths("discriminator_hidden", self.discriminator_hidden)
        require(self.discriminator_lr > 0,
                 f"discriminator_lr must be positive, got {self.discriminator_lr}")
        require(0 <= self.termination <= 1,
                 f"termination must be a probability in [0, 1], got {self.termination}")
        require(self.held_out_episodes >= 1,
                 f"held_out_episodes must be at least 1, got {self.held_out_episodes}")


POINT_DIAYN = DIAYNConfig(
    discriminator_hidden=(256, 256), discriminator_lr=1e-3,
    sac=SACConfig(hidden=(256, 256, 256), lr=5e-3))
"""The paper's point-task settings: actor and critic of 3 x 256, Adam 0.005; discriminator
2 x 256, Adam 0.001."""
