"""Tabular Q-learning, off-policy from a fixed dataset (Watkins & Dayan 1992).

Used for option policies on grid worlds (Algorithm 1, line 6): sweeps of the one-step update
Q(s, a) += alpha (r + gamma (1 - terminal) max_a' Q(s', a') - Q(s, a)) over the dataset's
transitions in random order. A transition whose next state ends the option does not bootstrap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from covering.types import Transitions


@numba.njit(cache=True)
def _q_sweeps(q, state, action, reward, next_state, terminal, order, alpha, gamma):
    for i in order:
        s, a, s2 = state[i], action[i], next_state[i]
        target = reward[i]
        if not terminal[i]:
            target += gamma * q[s2].max()
        q[s, a] += alpha * (target - q[s, a])


@dataclass(frozen=True)
class ObservationIndex:
    """Maps observations back to tabular state indices by exact lookup."""

    table: np.ndarray
    """(n_states, *obs_shape): the observation of every state."""

    def __post_init__(self):
        table = np.ascontiguousarray(self.table)
        object.__setattr__(self, "_lookup", {row.tobytes(): i for i, row in enumerate(table)})

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.ascontiguousarray(obs, dtype=self.table.dtype)
        try:
            return np.array([self._lookup[row.tobytes()] for row in obs], dtype=np.int64)
        except KeyError:
            raise ValueError("an observation matches no state of this environment: check the "
                             "observation kind") from None


@dataclass(frozen=True)
class TabularPolicy:
    """Greedy policy of a Q table; ties go to the lowest action."""

    q: np.ndarray
    """(n_states, n_actions) action values."""
    index: ObservationIndex

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.q[self.index(obs)].argmax(axis=1)

    @property
    def greedy(self) -> np.ndarray:
        """(n_states,) greedy action of every state."""
        return self.q.argmax(axis=1)


@dataclass(frozen=True)
class TabularQLearner:
    """Off-policy tabular Q-learning over a dataset that carries state indices."""

    index: ObservationIndex
    n_actions: int = 4
    alpha: float = 0.1
    gamma: float = 0.99
    sweeps: int = 30

    def fit(self, data: Transitions, reward: np.ndarray, terminal: np.ndarray,
            rng: np.random.Generator) -> TabularPolicy:
        if data.state is None or data.next_state is None:
            raise ValueError("tabular Q-learning needs state indices in the dataset "
                             "(Transitions.state); sample it from a grid world")
        n_states = self.index.table.shape[0]
        q = np.zeros((n_states, self.n_actions))
        reward = np.asarray(reward, dtype=np.float64)
        terminal = np.asarray(terminal, dtype=np.bool_)
        for _ in range(self.sweeps):
            order = rng.permutation(data.size)
            _q_sweeps(q, data.state, data.action, reward, data.next_state, terminal, order,
                      self.alpha, self.gamma)
        return TabularPolicy(q, self.index)
