"""Fitted Q-iteration over a fixed feature map (Ernst, Geurts & Wehenkel 2005), with exact
ridge least squares per action: the batch option learner.

For a dataset of transitions (phi_t, a_t, r_t, phi_t+1, terminal_t), iterate

    y_t      = r_t + gamma * (1 - terminal_t) * max_b  w_b . phi_t+1      (Bellman target)
    y_t      = clip(y_t, low, high)                                        (when bounds are known)
    w_a      = (Phi_a^T Phi_a + ridge * n_a * I)^-1 Phi_a^T y_a            (least squares)

until the targets stop moving. The matrix of each action is the same every iteration, so it is
factored once (Cholesky) and reused; one iteration costs a product of the next-state features
with the weights and one triangular solve per action.

Why here: one pass of SGD Q-learning with steps capped at alpha moves Q about one Bellman
backup per 10 passes, so an option whose termination set lies hundreds of steps away learns
nothing before its budget ends (docs/results/option_learner.md). Fitted Q-iteration makes a
full backup per iteration at the cost of a few matrix products.
"""

from __future__ import annotations

from dataclasses import dataclass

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


def bellman_targets(reward: np.ndarray, terminal: np.ndarray, next_q: np.ndarray,
                    gamma: float) -> np.ndarray:
    """y = r + gamma max_b Q(s', b), and r alone where s' is terminal."""
    return reward + gamma * np.where(terminal, 0.0, next_q.max(axis=1))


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
    # Row blocks per action, their factored normal matrices, and (float32) next features: the
    # next-state product dominates an iteration and float32 halves its memory traffic.
    rows = [np.flatnonzero(action == a) for a in range(n_actions)]
    blocks = [np.ascontiguousarray(phi[r].T) for r in rows]
    factors = [scipy.linalg.cho_factor(b @ b.T + ridge * max(r.size, 1) * np.eye(n_features))
               for b, r in zip(blocks, rows, strict=True)]
    blocks = [b.astype(np.float32) for b in blocks]
    next_phi32 = np.ascontiguousarray(next_phi, dtype=np.float32)
    weights = np.zeros((n_actions, n_features))
    targets = np.zeros(n)
    change = np.inf
    for iteration in range(1, max_iterations + 1):
        next_q = next_phi32 @ weights.T.astype(np.float32)
        new_targets = bellman_targets(reward, terminal, next_q.astype(np.float64), gamma)
        if bounds is not None:
            np.clip(new_targets, bounds[0], bounds[1], out=new_targets)
        change = float(np.abs(new_targets - targets).max())
        targets = new_targets
        for a in range(n_actions):
            if rows[a].size:
                rhs = blocks[a] @ targets[rows[a]].astype(np.float32)
                weights[a] = scipy.linalg.cho_solve(factors[a], rhs.astype(np.float64))
        if change <= tol * max(float(np.abs(targets).max()), 1e-12):
            return FittedQResult(weights, iteration, True, change)
    return FittedQResult(weights, max_iterations, False, change)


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
        result = fitted_q_iteration(self.basis(data.obs), data.action, reward,
                                    self.basis(data.next_obs), terminal, self.n_actions,
                                    gamma=self.gamma, ridge=self.ridge, bounds=self.bounds,
                                    tol=self.tol, max_iterations=self.max_iterations)
        return LinearGreedyPolicy(LinearQ(self.basis, self.n_actions, weights=result.weights),
                                  info={"iterations": result.iterations,
                                        "converged": result.converged})
