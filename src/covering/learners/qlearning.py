"""Linear Q-learning over Fourier features, SMDP-aware (Watkins & Dayan 1992; Sutton, Precup &
Singh 1999; Konidaris et al. 2011).

One-step target for an action that ran tau primitive steps with discounted return
R = sum_{t<tau} gamma^t r_t (tau = 1 for a primitive):

    target = R + gamma^tau * max_{a' available in s'} Q(s', a')     (0 instead if s' is terminal)

A time limit truncates an episode without making s' terminal, so the target keeps its bootstrap.
Weights move by alpha_i * delta * phi_i with per-feature step sizes alpha_i = alpha / ||c_i||.
With 256 features these steps sum to several times alpha, and plain updates overshoot and
diverge; so by default (`normalised`) the step is divided by max(1, sum_i (alpha_i / alpha)
phi_i^2), which makes one update move Q(s, a) at most a fraction alpha of the way to its target,
as alpha does in tabular Q-learning.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from covering.config import QConfig
from covering.features import FourierBasis
from covering.types import Transitions


def best_available(q: np.ndarray, available) -> np.ndarray:
    """The available actions of highest value, ties included, in increasing order.
    `available` is a bool array, or a lazy mask indexed by action (`covering.agent.
    Availability`), which is asked about as few actions as the answer needs: in decreasing
    order of value down to the first available one, then the rest of its ties."""
    if isinstance(available, np.ndarray):
        choices = np.flatnonzero(available)
        values = q[choices]
        return choices[values == values.max()]
    order = np.argsort(-q, kind="stable")
    for rank, action in enumerate(order):
        if available[action]:
            top = q[action]
            return np.sort(np.array([a for a in order[rank:] if q[a] == top and available[a]]))
    raise ValueError("no action is available")


def epsilon_greedy(values: Callable[[], np.ndarray], available,
                   rng: np.random.Generator, epsilon: float) -> int:
    """A uniformly random available action with probability epsilon, else the available one of
    highest value (ties broken uniformly). `values()` gives every action's value; it is only
    called when the choice is greedy. `available`: see `best_available`."""
    if rng.random() < epsilon:
        return int(rng.choice(np.flatnonzero(np.asarray(available))))
    best = best_available(values(), available)
    return int(best[0] if best.size == 1 else rng.choice(best))


def smdp_target(reward: float, discount: float, next_max_q: float) -> float:
    """R + gamma^tau max Q(s', .); `discount` is gamma^tau, or 0 when s' is terminal."""
    return reward + discount * next_max_q


@numba.njit(cache=True)
def _update(weights, phi, action, target, rates, normalised):
    prediction = 0.0
    for i in range(phi.size):
        prediction += weights[action, i] * phi[i]
    delta = target - prediction
    scale = 1.0
    if normalised:
        total = 0.0
        for i in range(phi.size):
            total += rates[i] * phi[i] * phi[i]
        if total > rates[0]:      # rates[0] is alpha (c = 0)
            scale = rates[0] / total
    for i in range(phi.size):
        weights[action, i] += scale * rates[i] * delta * phi[i]
    return delta


@numba.njit(cache=True)
def _offline_passes(weights, phi, action, reward, next_phi, terminal, orders, rates, gamma,
                    normalised):
    for p in range(orders.shape[0]):
        for j in range(orders.shape[1]):
            i = orders[p, j]
            target = reward[i]
            if not terminal[i]:
                best = -np.inf
                for a in range(weights.shape[0]):
                    q = 0.0
                    for f in range(next_phi.shape[1]):
                        q += weights[a, f] * next_phi[i, f]
                    best = max(best, q)
                target += gamma * best
            _update(weights, phi[i], action[i], target, rates, normalised)


class LinearQ:
    """Q(s, a) = w_a . phi(s) over `n_actions` actions; holds the weights, nothing else."""

    def __init__(self, basis: FourierBasis, n_actions: int, config: QConfig = QConfig(),
                 weights: np.ndarray | None = None):
        self.basis = basis
        self.config = config
        self.rates = basis.step_sizes(config.alpha)
        self.weights = np.zeros((n_actions, basis.n_features)) if weights is None \
            else np.array(weights, dtype=np.float64)
        if self.weights.shape != (n_actions, basis.n_features):
            raise ValueError(f"weights of shape {self.weights.shape} do not fit {n_actions} "
                             f"actions x {basis.n_features} features")

    def values(self, phi: np.ndarray) -> np.ndarray:
        return phi @ self.weights.T

    def add_action(self, n_primitives: int) -> None:
        """Append an action whose weights are the mean of the first `n_primitives` actions':
        its value is their mean value in every state (linear in the weights), and the other
        actions' weights are untouched."""
        if not 1 <= n_primitives <= self.weights.shape[0]:
            raise ValueError(f"n_primitives must be in [1, {self.weights.shape[0]}], got "
                             f"{n_primitives}")
        self.weights = np.concatenate([self.weights, np.zeros((1, self.weights.shape[1]))])
        self.reset_action(self.weights.shape[0] - 1, n_primitives)

    def reset_action(self, action: int, n_primitives: int) -> None:
        """Give `action` the mean of the first `n_primitives` actions' weights again (a new
        option in its place); the other actions' weights are untouched."""
        if not n_primitives <= action < self.weights.shape[0]:
            raise ValueError(f"only an option's action ({n_primitives} to "
                             f"{self.weights.shape[0] - 1}) can be reset, got {action}")
        self.weights[action] = self.weights[:n_primitives].mean(axis=0)

    def act(self, phi: np.ndarray, available: np.ndarray, rng: np.random.Generator,
            epsilon: float | None = None) -> int:
        """Epsilon-greedy over the available actions; ties go to a uniformly random one."""
        epsilon = self.config.epsilon if epsilon is None else epsilon
        return epsilon_greedy(lambda: self.values(phi), available, rng, epsilon)

    def update(self, phi: np.ndarray, action: int, reward: float, discount: float,
               next_phi: np.ndarray, next_available: np.ndarray) -> float:
        """One SMDP update; returns the TD error."""
        next_max = 0.0
        if discount > 0:
            q = self.values(next_phi)
            next_max = float(q[best_available(q, next_available)[0]])
        target = smdp_target(reward, discount, next_max)
        return float(_update(self.weights, phi, action, target, self.rates,
                             self.config.normalised))

    def fit_offline(self, phi: np.ndarray, action: np.ndarray, reward: np.ndarray,
                    next_phi: np.ndarray, terminal: np.ndarray, passes: int,
                    rng: np.random.Generator) -> None:
        """`passes` sweeps of one-step Q-learning over a fixed dataset, each in a new random
        order; a terminal transition (next state ends the option) does not bootstrap."""
        n = action.shape[0]
        orders = np.stack([rng.permutation(n) for _ in range(passes)]).astype(np.int64)
        _offline_passes(self.weights, np.ascontiguousarray(phi), action.astype(np.int64),
                        reward.astype(np.float64), np.ascontiguousarray(next_phi),
                        terminal.astype(np.bool_), orders, self.rates, self.config.gamma,
                        self.config.normalised)


@dataclass(frozen=True)
class LinearGreedyPolicy:
    """The greedy policy of a LinearQ over primitives: a batch of observations -> actions."""

    q: LinearQ
    info: dict | None = None   # how the fit went (the learner's diagnostics), for logs

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return np.argmax(self.q.values(self.q.basis(obs)), axis=-1)


@dataclass(frozen=True)
class FourierPolicyLearner:
    """Option policies by off-policy linear Q-learning on the pseudo-reward (Algorithm 1,
    line 6), `passes` sweeps over the dataset; a `PolicyLearner` for `build_option`."""

    basis: FourierBasis
    n_actions: int
    config: QConfig = QConfig()
    passes: int = 10

    def fit(self, data: Transitions, reward: np.ndarray, terminal: np.ndarray,
            rng: np.random.Generator) -> LinearGreedyPolicy:
        q = LinearQ(self.basis, self.n_actions, self.config)
        q.fit_offline(self.basis(data.obs), data.action, reward, self.basis(data.next_obs),
                      terminal, self.passes, rng)
        return LinearGreedyPolicy(q)
