"""The learners' settings: the eigenfunction, Fourier Q-learning, double DQN and DDPG."""

from __future__ import annotations

import math
from dataclasses import dataclass

from covering.config.fields import arg, require, require_choice

OBJECTIVES = ("gdo", "ggdo", "allo")


@dataclass(frozen=True)
class EigenConfig:
    """How f, the Laplacian eigenfunction, is learned from transitions."""

    objective: str = arg("gdo", "objective: gdo (the paper's, errata fixed), ggdo or allo",
                         choices=OBJECTIVES)
    d: int = arg(3, "number of eigenfunctions, the constant one included; gdo with d = 2 is "
                    "the paper's Eq. 5, with d > 2 f is the smoothest learned direction "
                    "(Rayleigh-Ritz), which is robust to a small gap lambda_3 - lambda_2")
    eta: float = arg(2.0, "repulsion weight of gdo/ggdo (the paper's Lagrange multiplier), "
                          "relative to the Rayleigh quotient of f unless eta_scale is fixed")
    eta_scale: str = arg("rayleigh", "rayleigh: eta (and ALLO's barrier) times a running "
                                     "estimate of f's Rayleigh quotient; fixed: as given (the "
                                     "paper: fixed eta = 1)", choices=("rayleigh", "fixed"))
    hidden: tuple[int, ...] = arg((128, 128), "hidden layer widths of the MLP")
    lr: float = arg(2e-3, "Adam learning rate")
    batch_size: int = arg(512, "transitions (and repulsive states) per minibatch")
    train_steps: int = arg(4000, "gradient steps of training")
    pair_discount: float = arg(0.99, "pairs (s_t, s_t+j) with j ~ Geometric(1 - discount); "
                                    "0 uses consecutive transitions only")
    barrier_init: float = arg(2.0, "ALLO: initial barrier coefficient b")
    barrier_lr: float = arg(1.0, "ALLO: barrier growth rate")
    dual_lr: float = arg(0.01, "ALLO: dual-variable ascent rate")
    max_seconds: float = arg(math.inf, "stop training after this many seconds")

    def __post_init__(self):
        require_choice("objective", self.objective, OBJECTIVES)
        require(self.d >= 2, f"d must be at least 2 (the constant and f), got {self.d}")
        require(self.eta > 0 and math.isfinite(self.eta),
                 f"eta must be a positive number, got {self.eta}")
        require(self.eta_scale in ("rayleigh", "fixed"),
                 f"eta_scale must be rayleigh or fixed, got {self.eta_scale!r}")
        require(len(self.hidden) >= 1 and all(h > 0 for h in self.hidden),
                 f"hidden must list positive layer widths, got {self.hidden}")
        require(self.lr > 0, f"lr must be positive, got {self.lr}")
        require(self.batch_size > 0, f"batch_size must be positive, got {self.batch_size}")
        require(self.train_steps > 0, f"train_steps must be positive, got {self.train_steps}")
        require(0 <= self.pair_discount < 1,
                 f"pair_discount must be in [0, 1), got {self.pair_discount}")
        require(self.barrier_init > 0, f"barrier_init must be positive, got {self.barrier_init}")
        require(self.barrier_lr >= 0 and self.dual_lr >= 0,
                 f"barrier_lr and dual_lr must be >= 0, got {self.barrier_lr}, {self.dual_lr}")
        require(self.max_seconds > 0, f"max_seconds must be positive, got {self.max_seconds}")


@dataclass(frozen=True)
class QConfig:
    """Linear Q-learning over a Fourier basis (the paper's Appendix A.1 values)."""

    order: int = arg(3, "order of the Fourier basis ((order + 1)^dim features)")
    alpha: float = arg(0.1, "step size; feature i learns at alpha / ||c_i||")
    gamma: float = arg(0.99, "discount")
    epsilon: float = arg(0.05, "exploration rate of epsilon-greedy")
    normalised: bool = arg(True, "divide each step by max(1, sum_i (alpha_i / alpha) phi_i^2) "
                                 "so an update moves Q(s, a) at most alpha of the way to its "
                                 "target; plain steps diverge with 256 features")

    def __post_init__(self):
        require(0 <= self.order <= 8, f"Fourier order must be in 0..8, got {self.order}")
        require(0 < self.alpha <= 1, f"alpha must be in (0, 1], got {self.alpha}")
        require(0 <= self.gamma < 1, f"gamma must be in [0, 1), got {self.gamma}")
        require(0 <= self.epsilon <= 1, f"epsilon must be in [0, 1], got {self.epsilon}")


@dataclass(frozen=True)
class DQNConfig:
    """Double DQN (van Hasselt et al. 2016); defaults are the paper's high-level network and
    settings for the point tasks (Appendix A.2): 2 x 400 with batch norm, Adam 1e-4, batch 64,
    a target network that tracks at rate 0.001 per step, epsilon 0.05."""

    hidden: tuple[int, ...] = arg((400, 400), "hidden layer widths of the Q-network")
    batch_norm: bool = arg(True, "batch normalisation before each hidden ReLU")
    lr: float = arg(1e-4, "Adam learning rate")
    batch_size: int = arg(64, "transitions per update")
    tau: float = arg(0.001, "target network update rate per step (1 copies the online net)")
    gamma: float = arg(0.99, "discount")
    epsilon: float = arg(0.05, "exploration rate of epsilon-greedy")
    train_steps: int = arg(20000, "updates of an offline fit (Algorithm 1, line 6)")
    huber: bool = arg(True, "Huber loss on the TD error (squared error when False)")
    train_every: int = arg(1, "online: one update per this many stored transitions (the "
                              "paper is silent; 1 updates at every decision, Mnih et al. "
                              "2015 and Stable-Baselines3 use 4)")

    def __post_init__(self):
        require(len(self.hidden) >= 1 and all(h > 0 for h in self.hidden),
                 f"hidden must list positive layer widths, got {self.hidden}")
        require(self.lr > 0, f"lr must be positive, got {self.lr}")
        require(self.batch_size > 1, f"batch_size must be at least 2, got {self.batch_size}")
        require(0 < self.tau <= 1, f"tau must be in (0, 1], got {self.tau}")
        require(0 <= self.gamma < 1, f"gamma must be in [0, 1), got {self.gamma}")
        require(0 <= self.epsilon <= 1, f"epsilon must be in [0, 1], got {self.epsilon}")
        require(self.train_steps > 0, f"train_steps must be positive, got {self.train_steps}")
        require(self.train_every >= 1, f"train_every must be at least 1, got {self.train_every}")


@dataclass(frozen=True)
class DDPGConfig:
    """DDPG (Lillicrap et al. 2016) for the point tasks' option policies. The paper uses "the
    same hyperparameters as Wu et al. (2019)", whose appendix we could not read; these are a
    proxy from HIRO's configs (`efficient-hrl` base_uvf.gin, train_uvf.gin;
    ../shared/specs/learners.md): actor 2 x 300, critic 300 on the state, the action joined,
    then 300; Adam 1e-4 (actor) and 1e-3 (critic); batch 100; gamma 0.99; tau 0.001;
    Gaussian exploration 0.1 of the action range's half-width (HIRO's Point config)."""

    actor_hidden: tuple[int, ...] = arg((300, 300), "hidden layer widths of the actor")
    critic_hidden: tuple[int, int] = arg((300, 300), "the critic's layer on the state, then "
                                                     "its layer on (that, action)")
    actor_lr: float = arg(1e-4, "Adam learning rate of the actor")
    critic_lr: float = arg(1e-3, "Adam learning rate of the critic")
    batch_size: int = arg(100, "transitions per update")
    gamma: float = arg(0.99, "discount")
    tau: float = arg(0.001, "target networks' update rate per step")
    exploration_noise: float = arg(0.1, "std of the Gaussian exploration noise, as a fraction "
                                        "of the action range's half-width")
    target_noise: float = arg(0.0, "TD3-style target smoothing: std of the noise added to the "
                                   "target action (fraction of the half-width; 0: none)")
    target_noise_clip: float = arg(0.5, "clip of the target noise (fraction of the half-width)")
    train_steps: int = arg(20000, "updates of an offline fit (Algorithm 1, line 6)")
    success_share: float = arg(0.0, "share of each offline minibatch drawn from the "
                                    "transitions that lead into the termination set (within "
                                    "success_horizon steps of entering it; 0: uniform)")
    success_horizon: int = arg(500, "steps before entering the set that success_share favours")
    bc_alpha: float = arg(0.0, "TD3+BC (Fujimoto & Gu 2021): the actor's loss becomes "
                                "-alpha Q(s, mu(s)) / mean |Q| + ((mu(s) - a) / half-width)^2, "
                                "which keeps an offline actor near the data's actions (the "
                                "paper's 2.5); 0: plain DDPG")
    return_bound: bool = arg(False, "offline: raise each critic target to at least the data's "
                                    "own discounted return from that transition (what the "
                                    "behaviour got, a lower bound on the optimal value), so "
                                    "a far set's value reaches the states that led to it in "
                                    "one update, not one step per pass; needs rewards >= 0 "
                                    "(the goal reward)")

    def __post_init__(self):
        require(self.bc_alpha >= 0, f"bc_alpha must be >= 0 (0: plain DDPG), got {self.bc_alpha}")
        require(0 <= self.success_share < 1,
                 f"success_share must be in [0, 1), got {self.success_share}")
        require(self.success_horizon >= 0,
                 f"success_horizon must be >= 0, got {self.success_horizon}")
        require(len(self.actor_hidden) >= 1 and all(h > 0 for h in self.actor_hidden),
                 f"actor_hidden must list positive layer widths, got {self.actor_hidden}")
        require(len(self.critic_hidden) == 2 and all(h > 0 for h in self.critic_hidden),
                 f"critic_hidden must be two positive widths, got {self.critic_hidden}")
        require(self.actor_lr > 0 and self.critic_lr > 0,
                 f"learning rates must be positive, got {self.actor_lr} and {self.critic_lr}")
        require(self.batch_size > 1, f"batch_size must be at least 2, got {self.batch_size}")
        require(0 <= self.gamma < 1, f"gamma must be in [0, 1), got {self.gamma}")
        require(0 < self.tau <= 1, f"tau must be in (0, 1], got {self.tau}")
        for name in ("exploration_noise", "target_noise", "target_noise_clip"):
            value = getattr(self, name)
            require(value >= 0 and math.isfinite(value),
                     f"{name} must be a non-negative number, got {value}")
        require(self.train_steps > 0, f"train_steps must be positive, got {self.train_steps}")
