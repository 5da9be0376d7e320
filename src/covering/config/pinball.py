"""Pinball: offline discovery and one run of the pinball task."""

from __future__ import annotations

import math
from dataclasses import dataclass

from covering.config.diayn import DIAYNConfig
from covering.config.fields import (
    OPTION_REWARDS,
    PINBALL_METHODS,
    WALK_ORIENTATIONS,
    arg,
    require,
    require_agent_fields,
    require_choice,
    require_percentile,
)
from covering.config.learners import EigenConfig, QConfig
from covering.config.online import OnlineConfig

OPTION_LEARNERS = ("fitted-q", "sgd", "cells")
F_INPUTS = {"state": None, "position": (0, 1)}   # -> the observation columns f reads


@dataclass(frozen=True)
class PinballDiscoveryConfig:
    """Offline discovery in Pinball (the paper's Section 4.1 and Appendix A.1)."""

    trajectories: int = arg(100, "trajectories sampled before each option")
    trajectory_length: int = arg(1000, "steps per trajectory")
    k: float = arg(30.0, "percentile of f below which an option terminates (0-100)")
    orient: str = arg("away", "sign of f: away (termination set away from the start), toward, "
                              "none, farthest (the set the behaviour's trajectories enter "
                              "later: away from the start and from earlier options' sets), "
                              "farthest-primitive (the set that walks over primitives alone "
                              "enter later), or distant (the end of f farther in f from the "
                              "start)",
                      choices=WALK_ORIENTATIONS)
    option_learner: str = arg("fitted-q", "how option policies are learned off-policy: "
                                          "fitted-q (fitted Q-iteration, exact ridge least "
                                          "squares over the Fourier basis), sgd (one-step "
                                          "Q-learning, `passes` sweeps) or cells (Q-iteration "
                                          "over a 20 x 20 x 3 x 3 grid of cells)",
                              choices=OPTION_LEARNERS)
    option_reward: str = arg("goal", "reward of the option policies: goal (+1 on entering the "
                                     "termination set, terminal there) or pseudo (the paper's "
                                     "Algorithm 1 line 6, f(s) - f(s')); see "
                                     "docs/results/option_learner.md", choices=OPTION_REWARDS)
    option_gamma: float = arg(0.99, "discount of the option policies. With the pseudo-reward "
                                    "use 0.9: it telescopes, so its action gap shrinks with "
                                    "1 - gamma (docs/results/option_gamma.md), and fitted-q "
                                    "on it diverges at 0.99")
    ridge: float = arg(1e-3, "fitted-q: ridge of each action's least squares, times its "
                             "sample count")
    passes: int = arg(10, "sgd: passes of off-policy Q-learning over the sampled transitions")
    max_option_steps: int = arg(200, "cap on one option run, in primitive steps, in "
                                     "sampling, in the agent and in Figure 4 (0: no cap)")
    f_inputs: str = arg("state", "what f (and so each termination set) is learned over: state "
                                 "(x, y, xdot, ydot), as the paper, or position (x, y) alone, "
                                 "so a set is a region at any speed "
                                 "(docs/results/later_options.md)", choices=tuple(F_INPUTS))

    def __post_init__(self):
        require(0 <= self.option_gamma < 1,
                 f"option_gamma must be in [0, 1), got {self.option_gamma}")
        require(self.trajectories > 0, f"trajectories must be positive, got {self.trajectories}")
        require(self.trajectory_length > 0,
                 f"trajectory_length must be positive, got {self.trajectory_length}")
        require_percentile(self.k)
        require_choice("orient", self.orient, WALK_ORIENTATIONS)
        require_choice("option_learner", self.option_learner, OPTION_LEARNERS)
        require_choice("option_reward", self.option_reward, OPTION_REWARDS)
        require(self.ridge > 0 and math.isfinite(self.ridge),
                 f"ridge must be a positive number, got {self.ridge}")
        require(self.passes > 0, f"passes must be positive, got {self.passes}")
        require_choice("f_inputs", self.f_inputs, F_INPUTS)
        require(self.max_option_steps >= 0,
                 f"max_option_steps must be >= 0 (0: no cap), got {self.max_option_steps}")

    @property
    def option_cap(self) -> int | None:
        """The duration cap of an option, None for none."""
        return self.max_option_steps or None

    @property
    def f_columns(self) -> tuple[int, ...] | None:
        """The observation columns f is learned over (None: all of them)."""
        return F_INPUTS[self.f_inputs]


@dataclass(frozen=True)
class PinballRunConfig:
    """One Pinball run: discover options (dco) or pretrain on the reward (base-pretrained),
    then learn the task for `episodes` episodes (the `pinball` task of `covering sweep`)."""

    method: str = arg("dco", "flat (primitives only), base-pretrained (flat, first trained on "
                             "the reward for as many episodes as discovery sampled), dco "
                             "(options discovered first), dco-online (options discovered "
                             "while learning, from the agent's own transitions) or diayn "
                             "(DIAYN's skills pretrained first, used as options)",
                      choices=PINBALL_METHODS)
    options: int = arg(3, "options to discover (dco; dco-online: the most it builds); "
                          "base-pretrained pretrains for options x trajectories episodes")
    env: str = arg("pinball_medium_gp1", "Pinball configuration: bundled name or .cfg path")
    episodes: int = arg(100, "episodes of learning the task")
    max_steps: int = arg(1000, "time limit of an episode (truncation, not termination)")
    discovery: PinballDiscoveryConfig = arg(PinballDiscoveryConfig(), "offline discovery")
    eigen: EigenConfig = arg(EigenConfig(eta=1.0), "how f is learned (the paper: eta = 1)")
    q: QConfig = arg(QConfig(), "Fourier Q-learning of the agent and the option policies")
    online: OnlineConfig = arg(OnlineConfig(), "dco-online: when options are built, and from "
                                               "what (discovery's sampling settings unused)")
    diayn: DIAYNConfig = arg(DIAYNConfig(), "diayn: the skills' pretraining (it learns "
                                            "diayn.skills, and the agent gets the first "
                                            "`options` of them)")

    def __post_init__(self):
        require_agent_fields(self)
        require(self.method != "diayn" or self.options <= self.diayn.skills,
                f"method diayn with options {self.options} needs at least that many skills, "
                f"got diayn.skills {self.diayn.skills}")
        require(self.method != "dco-online" or self.discovery.orient != "farthest-primitive",
                "orient farthest-primitive needs walks over primitives alone, which online "
                "discovery does not sample: choose away, toward, none or farthest")
