"""Fitted Q-iteration over a fixed feature map (Ernst, Geurts & Wehenkel 2005), with exact
ridge least squares per action: the batch option learner.

For a dataset of transitions (phi_t, a_t, r_t, phi_t+1, terminal_t), iterate

    y_t      = r_t + gamma * (1 - terminal_t) * max_b  w_b . phi_t+1      (Bellman target)
    y_t      = clip(y_t, low, high)                                        (when bounds are known)
    w_a      = (Phi_a^T Phi_a + ridge * n_a * I)^-1 Phi_a^T y_a            (least squares)

until the targets stop moving. The matrix of each action is the same every iteration, so it is
factored once (Cholesky) and reused; one iteration is one pass over the features (each row's
target needs max Q of the row below, its next state, and its own features then go into the
right-hand side) and one triangular solve per action.

Why here: one pass of SGD Q-learning with steps capped at alpha moves Q about one Bellman
backup per 10 passes, so an option whose termination set lies hundreds of steps away learns
nothing before its budget ends (docs/results/option_learner.md). Fitted Q-iteration makes a
full backup per iteration at the cost of one pass over the features.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import scipy.linalg

from covering.features import FourierBasis
from covering.learners.qlearning import LinearGreedyPolicy, LinearQ
from covering.types import Transitions


@dataclass(frozen=True)
class FittedQResult:
    weights: np.ndarray      # (n_actions, n_features)
    iterations: int
    converged: bool
    change: float            # largest change of a target in the last iteration


@numba.njit(cache=True, fastmath=True)
def _row_max(phi, i, weights):
    """max_a w_a . phi_i over float32 features."""
    best = np.float32(-np.inf)
    for a in range(weights.shape[0]):
        q = np.float32(0.0)
        for f in range(phi.shape[1]):
            q += weights[a, f] * phi[i, f]
        best = max(best, q)
    return best


@numba.njit(cache=True, fastmath=True)
def _accumulate(row, y, phi, i):
    """row += y phi_i."""
    for f in range(phi.shape[1]):
        row[f] += y * phi[i, f]


@numba.njit(cache=True)
def _bellman_pass(phi, weights, action, reward, terminal, follows, next_max, gamma, low, high,
                  targets, rhs):
    """One iteration's targets and normal-equation right-hand sides in one pass over the
    features: row i's target takes max Q of row i + 1 (its next state, where `follows[i]`;
    else `next_max[i]`), and row i's features, just read, go into rhs[action[i]] (Phi_a^T y_a).
    Writes the targets and returns the largest change of one. The target arithmetic is
    numpy's (`bellman_targets`, then clip), without fused multiply-adds."""
    rhs[:] = 0.0
    change = 0.0
    for i in range(phi.shape[0]):
        best = np.float64(_row_max(phi, i + 1, weights)) if follows[i] else next_max[i]
        y = reward[i] + gamma * (0.0 if terminal[i] else best)
        y = min(max(y, low), high)      # (-inf, inf) without bounds: y itself
        change = max(change, abs(y - targets[i]))
        targets[i] = y
        _accumulate(rhs[action[i]], y, phi, i)
    return change


def bellman_targets(reward: np.ndarray, next_max: np.ndarray, terminal: np.ndarray,
                    gamma: float) -> np.ndarray:
    """y = r + gamma max_b Q(s', b), and r alone where s' is terminal."""
    return reward + gamma * np.where(terminal, 0.0, next_max)


def fitted_q_iteration(phi: np.ndarray, action: np.ndarray, reward: np.ndarray,
                       next_phi: np.ndarray, terminal: np.ndarray, n_actions: int, *,
                       gamma: float, ridge: float = 1e-3, bounds: tuple[float, float] | None = None,
                       tol: float = 1e-4, max_iterations: int = 1000) -> FittedQResult:
    """Fitted Q-iteration to convergence (module docstring).

    `ridge` is relative to each action's sample count, `bounds` clip the targets (the values
    of a reward in [0, 1] that ends the episode lie in [0, 1]), and iteration stops once no
    target moves by more than `tol` times the largest target."""
    n, n_features = phi.shape
    if not (action.shape == reward.shape == terminal.shape == (n,)
            and next_phi.shape == (n, n_features)):
        raise ValueError(f"fitted Q-iteration needs phi (n, f), next_phi (n, f) and action, "
                         f"reward, terminal of length n; got {phi.shape}, {next_phi.shape}, "
                         f"{action.shape}, {reward.shape}, {terminal.shape}")
    if not 0 <= gamma < 1 or ridge < 0 or tol <= 0 or max_iterations < 1:
        raise ValueError(f"need 0 <= gamma < 1, ridge >= 0, tol > 0, max_iterations >= 1; got "
                         f"{gamma}, {ridge}, {tol}, {max_iterations}")
    if not (np.isfinite(reward).all() and np.isfinite(phi).all() and np.isfinite(next_phi).all()):
        raise ValueError("fitted Q-iteration got NaN or infinite rewards or features")
    action = np.asarray(action, dtype=np.int64)
    factors = []
    for a in range(n_actions):
        block = phi[action == a]
        factors.append(scipy.linalg.cho_factor(block.T @ block + ridge * max(len(block), 1)
                                               * np.eye(n_features)))
    # Transitions of a trajectory continue one another, so most next states are the next row's
    # state, whose max Q the pass reads beside that row's own update: an iteration reads the
    # features once (float32, the products' rounding is far below tol). The few other next
    # states, the segment ends, get a matrix of their own.
    follows = np.zeros(n, dtype=bool)
    follows[:-1] = np.all(next_phi[:-1] == phi[1:], axis=1)
    others = np.flatnonzero(~follows)
    phi32 = np.ascontiguousarray(phi, dtype=np.float32)
    other_phi = np.ascontiguousarray(next_phi[others], dtype=np.float32)
    reward = np.asarray(reward, dtype=np.float64)
    terminal = np.asarray(terminal, dtype=np.bool_)
    low, high = (-np.inf, np.inf) if bounds is None else map(float, bounds)
    weights = np.zeros((n_actions, n_features))
    targets = np.zeros(n)
    next_max = np.zeros(n)
    rhs = np.zeros((n_actions, n_features))
    change = np.inf
    for iteration in range(1, max_iterations + 1):
        weights32 = weights.astype(np.float32)
        next_max[others] = (other_phi @ weights32.T).max(axis=1)
        change = _bellman_pass(phi32, weights32, action, reward, terminal, follows, next_max,
                               gamma, low, high, targets, rhs)
        for a in range(n_actions):
            weights[a] = scipy.linalg.cho_solve(factors[a], rhs[a])
        if change <= tol * max(float(np.abs(targets).max()), 1e-12):
            return FittedQResult(weights, iteration, True, change)
    return FittedQResult(weights, max_iterations, False, change)


def row_features(basis: FourierBasis, data: Transitions) -> tuple[np.ndarray, np.ndarray]:
    """The features of every obs and next_obs. Consecutive rows continue one another
    (next_obs[i] is obs[i + 1], whose features are already there), so the basis runs on the
    observations and on the last state of each segment only."""
    phi = basis(data.obs)
    ends = np.flatnonzero(~data.continues)
    next_phi = np.empty_like(phi)
    next_phi[:-1] = phi[1:]
    next_phi[ends] = basis(data.next_obs[ends])
    return phi, next_phi


@dataclass(frozen=True)
class FittedQPolicyLearner:
    """Option policies by fitted Q-iteration over a Fourier basis; a `PolicyLearner` for
    `covering.options.build_option`. `bounds` clip the targets (see `fitted_q_iteration`)."""

    basis: FourierBasis
    n_actions: int
    gamma: float = 0.99
    ridge: float = 1e-3
    bounds: tuple[float, float] | None = None
    tol: float = 1e-4
    max_iterations: int = 1000

    def fit(self, data: Transitions, reward: np.ndarray, terminal: np.ndarray,
            rng: np.random.Generator) -> LinearGreedyPolicy:
        phi, next_phi = row_features(self.basis, data)
        result = fitted_q_iteration(phi, data.action, reward, next_phi, terminal, self.n_actions,
                                    gamma=self.gamma, ridge=self.ridge, bounds=self.bounds,
                                    tol=self.tol, max_iterations=self.max_iterations)
        return LinearGreedyPolicy(LinearQ(self.basis, self.n_actions, weights=result.weights),
                                  info={"iterations": result.iterations,
                                        "converged": result.converged})
