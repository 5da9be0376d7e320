"""The hierarchical agent: SMDP Q-learning over primitives plus options (Sutton et al. 1999).

Its action set in state s is the primitive actions plus every option whose initiation set
holds s. A chosen option runs its policy, one primitive step at a time, until it reaches its
termination set, runs for its duration cap (`Option.max_steps`), or the episode ends; the
agent then makes one SMDP update with the option's discounted return R and duration tau
(`covering.learners.qlearning.smdp_target`).
- Reaching an option's termination set ends the option, not the episode.
- Reaching the goal ends the episode: the target does not bootstrap.
- A time limit truncates the episode: the target still bootstraps from s'.

The action set can grow mid-training (online discovery, `covering.online`): `add_option`
appends an option and gives the high level one more action, whose values start at the mean of
the primitives' values in every state, and changes no existing value; `replace_option` puts a
new option in an old one's place, its values started the same way.

The high level is a parameter (`HighLevel`): Fourier-basis Q-learning (`FourierHighLevel`,
Pinball, the paper's) or a double DQN over a replay of SMDP transitions (`DQNHighLevel`, the
point tasks). The primitive actions are a list of what the environment takes (Pinball's
action ids, or fixed continuous actions for the point robot), and option policies return
such actions too, so one loop serves both.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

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
class Pick:
    """One run of an option the agent picked (`HierarchicalAgent.picks`, when it is a list):
    which option (from 1), after how many primitive steps of the episode, how long it ran,
    whether it reached its termination set or was cut short by the goal or the time limit,
    and the observations and env infos where it started and ended."""

    option: int
    at_step: int
    steps: int
    reached: bool
    cut: bool
    start_obs: np.ndarray
    end_obs: np.ndarray
    start_info: dict
    end_info: dict


@dataclass(frozen=True)
class EpisodeResult:
    episode_return: float
    steps: int
    terminated: bool          # reached the goal
    decisions: int            # high-level choices, primitives and options


class Availability:
    """Which actions are available in one state: the primitives always, option i where its
    initiation set holds the state. Each option is asked only when a learner needs to know
    (an initiation set costs an evaluation of f, and a greedy choice, or the max in a target,
    mostly needs none: `covering.learners.qlearning.best_available`), and once. Indexing gives
    one action's answer, `np.asarray` all of them."""

    def __init__(self, n_primitives: int, options: tuple[Option, ...], obs: np.ndarray):
        self.n_primitives, self.options, self.obs = n_primitives, options, obs
        self._known: dict[int, bool] = {}

    def __len__(self) -> int:
        return self.n_primitives + len(self.options)

    def __getitem__(self, action) -> bool:
        action = int(action)
        if not 0 <= action < len(self):
            raise IndexError(f"action {action} is not one of the {len(self)} actions")
        if action < self.n_primitives:
            return True
        if action not in self._known:
            option = self.options[action - self.n_primitives]
            self._known[action] = bool(option.initiation(self.obs[None])[0])
        return self._known[action]

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        return np.array([self[a] for a in range(len(self))], dtype=dtype or bool)


class HighLevel(Protocol):
    """What the agent's loop needs of a high-level learner over primitives plus options."""

    gamma: float

    def features(self, obs: np.ndarray):
        """What `act` and `learn` take for an observation (computed once per state)."""
        ...

    def act(self, features, available: Availability, rng: np.random.Generator) -> int:
        """An epsilon-greedy choice among the available actions."""
        ...

    def learn(self, features, choice: int, discounted: float, discount: float, next_features,
              next_available: Availability) -> None:
        """One SMDP transition: R, then `discount` (gamma^tau, 0 at the goal) to s'."""
        ...

    def add_action(self, n_primitives: int, initiation=None) -> None:
        """One more action, last, valued at the mean of the first `n_primitives` actions in
        every state; every existing action keeps its values. `initiation` says where it is
        available (a batch of observations -> bool), for learners that keep a replay."""
        ...

    def reset_action(self, action: int, n_primitives: int, initiation=None) -> None:
        """`action` is a new option now: its values start again as `add_action`'s."""
        ...


class FourierHighLevel:
    """Linear SMDP Q-learning over a Fourier basis (the paper's Pinball high level)."""

    def __init__(self, basis: FourierBasis, n_actions: int, config: QConfig = QConfig()):
        self.basis, self.gamma = basis, config.gamma
        self.q = LinearQ(basis, n_actions, config)

    def features(self, obs: np.ndarray) -> np.ndarray:
        return self.basis(obs)

    def act(self, features, available, rng) -> int:
        return self.q.act(features, available, rng)

    def learn(self, features, choice, discounted, discount, next_features, next_available):
        self.q.update(features, choice, discounted, discount, next_features, next_available)

    def add_action(self, n_primitives: int, initiation=None) -> None:
        self.q.add_action(n_primitives)

    def reset_action(self, action: int, n_primitives: int, initiation=None) -> None:
        self.q.reset_action(action, n_primitives)


class HierarchicalAgent:
    """The high level, the primitive actions and the options; the loop is `run_episode`."""

    def __init__(self, high: HighLevel, primitives, options: tuple[Option, ...] = ()):
        self.high = high
        self.primitives = list(primitives)
        self.n_primitives = len(self.primitives)
        self.options = tuple(options)
        self.records = [OptionRecord() for _ in self.options]
        self.picks: list[Pick] | None = None
        """Set to a list to have `run_episode` append a `Pick` for every option it runs."""

    @classmethod
    def fourier(cls, basis: FourierBasis, n_primitives: int, options: tuple[Option, ...] = (),
                config: QConfig = QConfig()) -> HierarchicalAgent:
        """Fourier Q-learning over primitive actions 0 .. n_primitives - 1 plus `options`."""
        return cls(FourierHighLevel(basis, n_primitives + len(options), config),
                   range(n_primitives), options)

    def available(self, obs: np.ndarray) -> Availability:
        """Primitives always; an option where its initiation set holds obs (asked lazily)."""
        return Availability(self.n_primitives, self.options, obs)

    def option_summary(self) -> list[dict]:
        return [r.summary() for r in self.records]

    def add_option(self, option: Option) -> None:
        """Add `option` to the action set, last (online discovery); see the module docstring
        for how its values start."""
        self.high.add_action(self.n_primitives, option.initiation)
        self.options = (*self.options, option)
        self.records.append(OptionRecord())

    def replace_option(self, slot: int, option: Option) -> None:
        """Put `option` in the place of option `slot` (online discovery keeping only its
        latest): its values start again at the primitives' mean, and no other value moves.
        The slot's record goes on counting, so it holds every option that held the slot."""
        self.high.reset_action(self.n_primitives + slot, self.n_primitives, option.initiation)
        self.options = (*self.options[:slot], option, *self.options[slot + 1:])


def run_option(env, option: Option, obs: np.ndarray, gamma: float,
               rng: np.random.Generator | None = None, *, cap: int | None = None,
               on_step: Callable | None = None):
    """Run `option` from obs until its termination set, its duration cap
    (`option.max_steps`, or `cap` where that is shorter), a chance stop
    (`option.stop_probability`, drawn from `rng`), the goal or the time limit. `on_step` is
    called after each primitive step with one tuple, (obs, action, reward, next_obs,
    terminated, truncated, info): `list.append` records them.

    Returns (next_obs, discounted return, undiscounted return, tau, terminated, truncated,
    reached the termination set). A chance stop counts as reaching it: the option ended as
    its beta says."""
    discounted, total, tau = 0.0, 0.0, 0
    cap = min((c for c in (option.max_steps, cap) if c is not None), default=np.inf)
    chance = option.stop_probability
    if chance > 0 and rng is None:
        raise ValueError("this option stops by chance: pass rng= to run_option")
    generic = np.generic
    while True:
        action = option.policy(obs[None])[0]
        if isinstance(action, generic):   # an id (a vector stays an array)
            action = action.item()
        next_obs, reward, terminated, truncated, info = env.step(action)
        if on_step is not None:
            on_step((obs, action, reward, next_obs, terminated, truncated, info))
        obs = next_obs
        discounted += gamma**tau * reward
        total += reward
        tau += 1
        if option.termination(obs[None])[0] or (chance > 0 and rng.random() < chance):
            return obs, discounted, total, tau, terminated, truncated, True
        if terminated or truncated or tau >= cap:
            return obs, discounted, total, tau, terminated, truncated, False


def run_episode(env, agent: HierarchicalAgent, rng: np.random.Generator, *,
                learn: bool = True, seed: int | None = None,
                between: Callable[[], bool] | None = None) -> EpisodeResult:
    """One episode of epsilon-greedy SMDP learning (no learning if `learn` is False).
    `between` is called after each decision's update, before the next choice, and returns
    True when it changed the agent's options (online discovery adds them there)."""
    high = agent.high
    gamma = high.gamma
    picks = agent.picks
    obs, info = env.reset(seed=seed)
    features, available = high.features(obs), agent.available(obs)
    episode_return, steps, decisions = 0.0, 0, 0
    while True:
        choice = high.act(features, available, rng)
        decisions += 1
        if choice < agent.n_primitives:
            next_obs, reward, terminated, truncated, next_info = env.step(
                agent.primitives[choice])
            discounted, tau = reward, 1
            episode_return += reward
        else:
            index = choice - agent.n_primitives
            record = agent.records[index]
            trail = []   # the option's steps, kept only for `picks`
            next_obs, discounted, total, tau, terminated, truncated, reached = run_option(
                env, agent.options[index], obs, gamma, rng,
                on_step=None if picks is None else trail.append)
            cut = not reached and (terminated or truncated)
            record.picked += 1
            record.reached += int(reached)
            record.cut += int(cut)
            record.steps += tau
            episode_return += total
            next_info = trail[-1][6] if trail else info
            if picks is not None:
                picks.append(Pick(index + 1, steps, tau, bool(reached), bool(cut), obs,
                                  next_obs, info, next_info))
        steps += tau
        next_features, next_available = high.features(next_obs), agent.available(next_obs)
        if learn:
            discount = 0.0 if terminated else gamma**tau
            high.learn(features, choice, discounted, discount, next_features, next_available)
        if between is not None and between():
            next_available = agent.available(next_obs)
        if terminated or truncated:
            return EpisodeResult(episode_return, steps, bool(terminated), decisions)
        obs, info, features, available = next_obs, next_info, next_features, next_available
