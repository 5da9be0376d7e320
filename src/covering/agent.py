"""The hierarchical agent: SMDP Q-learning over primitives plus options (Sutton et al. 1999).

Its action set in state s is the primitive actions plus every option whose initiation set
holds s. A chosen option runs its policy, one primitive step at a time, until it reaches its
termination set, runs for its duration cap (`Option.max_steps`), or the episode ends; the
agent then makes one SMDP update with the option's discounted return R and duration tau
(`covering.learners.qlearning.smdp_target`).
- Reaching an option's termination set ends the option, not the episode.
- Reaching the goal ends the episode: the target does not bootstrap.
- A time limit truncates the episode: the target still bootstraps from s'.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from covering.config import QConfig
from covering.features import FourierBasis
from covering.learners.qlearning import LinearQ
from covering.options import Option


@dataclass
class OptionRecord:
    """Per-option diagnostics: how often it was picked, reached its termination set, was cut
    short by the goal or the episode's time limit before reaching it, and ran."""

    picked: int = 0
    reached: int = 0
    cut: int = 0
    steps: int = 0

    def summary(self) -> dict:
        uncut = self.picked - self.cut
        return {"picked": self.picked, "reached": self.reached, "cut": self.cut,
                "reached_fraction": self.reached / self.picked if self.picked else None,
                "reached_fraction_uncut": self.reached / uncut if uncut else None,
                "mean_duration": self.steps / self.picked if self.picked else None}


@dataclass(frozen=True)
class EpisodeResult:
    episode_return: float
    steps: int
    terminated: bool          # reached the goal
    decisions: int            # high-level choices, primitives and options


class HierarchicalAgent:
    """Holds the high-level Q function and the options; the loop is `run_episode`."""

    def __init__(self, basis: FourierBasis, n_primitives: int, options: tuple[Option, ...] = (),
                 config: QConfig = QConfig()):
        self.basis = basis
        self.n_primitives = n_primitives
        self.options = tuple(options)
        self.config = config
        self.q = LinearQ(basis, n_primitives + len(self.options), config)
        self.records = [OptionRecord() for _ in self.options]

    def available(self, obs: np.ndarray) -> np.ndarray:
        """Primitives always; an option where its initiation set holds obs."""
        mask = np.ones(self.n_primitives + len(self.options), dtype=bool)
        for i, option in enumerate(self.options):
            mask[self.n_primitives + i] = bool(option.initiation(obs[None])[0])
        return mask

    def option_summary(self) -> list[dict]:
        return [r.summary() for r in self.records]


def run_option(env, option: Option, obs: np.ndarray, gamma: float):
    """Run `option` from obs until its termination set, its duration cap
    (`option.max_steps`), the goal or the time limit.

    Returns (next_obs, discounted return, undiscounted return, tau, terminated, truncated,
    reached the termination set)."""
    discounted, total, tau = 0.0, 0.0, 0
    cap = option.max_steps or np.inf
    while True:
        action = int(option.policy(obs[None])[0])
        obs, reward, terminated, truncated, _ = env.step(action)
        discounted += gamma**tau * reward
        total += reward
        tau += 1
        reached = bool(option.termination(obs[None])[0])
        if reached or terminated or truncated or tau >= cap:
            return obs, discounted, total, tau, terminated, truncated, reached


def run_episode(env, agent: HierarchicalAgent, rng: np.random.Generator, *,
                learn: bool = True, seed: int | None = None) -> EpisodeResult:
    """One episode of epsilon-greedy SMDP Q-learning (no learning if `learn` is False)."""
    gamma = agent.config.gamma
    obs, _ = env.reset(seed=seed)
    phi, available = agent.basis(obs), agent.available(obs)
    episode_return, steps, decisions = 0.0, 0, 0
    while True:
        choice = agent.q.act(phi, available, rng)
        decisions += 1
        if choice < agent.n_primitives:
            next_obs, reward, terminated, truncated, _ = env.step(choice)
            discounted, tau = reward, 1
            episode_return += reward
        else:
            record = agent.records[choice - agent.n_primitives]
            next_obs, discounted, total, tau, terminated, truncated, reached = run_option(
                env, agent.options[choice - agent.n_primitives], obs, gamma)
            record.picked += 1
            record.reached += int(reached)
            record.cut += int(not reached and (terminated or truncated))
            record.steps += tau
            episode_return += total
        steps += tau
        next_phi, next_available = agent.basis(next_obs), agent.available(next_obs)
        if learn:
            discount = 0.0 if terminated else gamma**tau
            agent.q.update(phi, choice, discounted, discount, next_phi, next_available)
        if terminated or truncated:
            return EpisodeResult(episode_return, steps, bool(terminated), decisions)
        obs, phi, available = next_obs, next_phi, next_available
