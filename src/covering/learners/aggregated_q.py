"""Fitted Q-iteration over a state aggregation (Gordon 1995): value iteration on the MDP whose
states are the cells of a grid over the observation box, estimated from a fixed dataset.

    Q(c, a) = mean over the transitions (s, a, r, s') with s in cell c of
              r + gamma * (1 - terminal) * max_b Q(cell(s'), b)

A cell-action pair the data never tried keeps Q = 0: for the goal reward (values in [0, 1])
that is the pessimistic answer, so a value is never carried across a wall the data did not
cross. The Fourier basis generalises smoothly, through obstacles too: an option whose set lies
behind one sees high values where the data never reaches it (docs/results/pinball-offline.md).
An aggregation is an averager, so the iteration is a contraction and converges; one iteration
is one pass over the transitions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from covering.types import Transitions


@dataclass(frozen=True)
class GridCells:
    """Cells of a regular grid over the box [low, high]: `bins[i]` intervals along dimension i,
    observations outside the box go to the nearest cell."""

    low: tuple[float, ...]
    high: tuple[float, ...]
    bins: tuple[int, ...]

    def __post_init__(self):
        if not len(self.low) == len(self.high) == len(self.bins) or min(self.bins) < 1 or any(
                h <= lo for lo, h in zip(self.low, self.high, strict=True)):
            raise ValueError(f"GridCells needs low < high and bins >= 1 per dimension, got "
                             f"low {self.low}, high {self.high}, bins {self.bins}")

    @property
    def n_cells(self) -> int:
        return int(np.prod(self.bins))

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        if obs.shape[-1] != len(self.bins):
            raise ValueError(f"expected observations with {len(self.bins)} values, got shape "
                             f"{obs.shape}")
        low, high, bins = np.array(self.low), np.array(self.high), np.array(self.bins)
        index = np.floor((obs - low) / (high - low) * bins).astype(np.int64)
        return np.ravel_multi_index(tuple(np.clip(index, 0, bins - 1).T), self.bins)


@numba.njit(cache=True)
def _iterate(cell, action, reward, next_cell, terminal, counts, q, gamma, low, high, tol,
             max_iterations):
    n_cells, n_actions = q.shape
    sums = np.zeros_like(q)
    next_max = np.empty(n_cells)
    for iteration in range(1, max_iterations + 1):
        for c in range(n_cells):
            next_max[c] = q[c].max()
        sums[:] = 0.0
        for i in range(cell.shape[0]):
            y = reward[i] + (0.0 if terminal[i] else gamma * next_max[next_cell[i]])
            sums[cell[i], action[i]] += min(max(y, low), high)
        change = 0.0
        for c in range(n_cells):
            for a in range(n_actions):
                if counts[c, a] > 0:
                    value = sums[c, a] / counts[c, a]
                    change = max(change, abs(value - q[c, a]))
                    q[c, a] = value
        if change <= tol * max(np.abs(q).max(), 1e-12):
            return iteration, True
    return max_iterations, False


@dataclass(frozen=True)
class AggregatedQResult:
    q: np.ndarray            # (n_cells, n_actions); 0 where the data has no sample
    counts: np.ndarray       # (n_cells, n_actions) samples per pair
    iterations: int
    converged: bool


def aggregated_q_iteration(cell: np.ndarray, action: np.ndarray, reward: np.ndarray,
                           next_cell: np.ndarray, terminal: np.ndarray, n_cells: int,
                           n_actions: int, *, gamma: float,
                           bounds: tuple[float, float] | None = None, tol: float = 1e-4,
                           max_iterations: int = 1000) -> AggregatedQResult:
    """Value iteration on the aggregated MDP to convergence (module docstring); `bounds` clip
    the targets, and it stops once no value moves by more than `tol` times the largest."""
    n = len(cell)
    if not (len(action) == len(reward) == len(next_cell) == len(terminal) == n) or n == 0:
        raise ValueError(f"aggregated Q-iteration needs non-empty cell, action, reward, "
                         f"next_cell and terminal of one length; got {len(cell)}, {len(action)}, "
                         f"{len(reward)}, {len(next_cell)}, {len(terminal)}")
    if not 0 <= gamma < 1 or tol <= 0 or max_iterations < 1:
        raise ValueError(f"need 0 <= gamma < 1, tol > 0, max_iterations >= 1; got {gamma}, "
                         f"{tol}, {max_iterations}")
    if not np.isfinite(reward).all():
        raise ValueError("aggregated Q-iteration got NaN or infinite rewards")
    cell, next_cell = np.asarray(cell, np.int64), np.asarray(next_cell, np.int64)
    action = np.asarray(action, np.int64)
    counts = np.zeros((n_cells, n_actions), dtype=np.int64)
    np.add.at(counts, (cell, action), 1)
    q = np.zeros((n_cells, n_actions))
    low, high = (-np.inf, np.inf) if bounds is None else map(float, bounds)
    iterations, converged = _iterate(cell, action, np.asarray(reward, np.float64), next_cell,
                                     np.asarray(terminal, np.bool_), counts, q, gamma, low, high,
                                     tol, max_iterations)
    return AggregatedQResult(q, counts, int(iterations), bool(converged))


@dataclass(frozen=True)
class CellGreedyPolicy:
    """The greedy policy of an aggregated Q: a batch of observations -> actions (the lowest
    index among tied actions)."""

    cells: GridCells
    q: np.ndarray
    info: dict | None = None

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return np.argmax(self.q[self.cells(obs)], axis=-1)


@dataclass(frozen=True)
class AggregatedQPolicyLearner:
    """Option policies by aggregated Q-iteration; a `PolicyLearner` for
    `covering.options.build_option`."""

    cells: GridCells
    n_actions: int
    gamma: float = 0.99
    bounds: tuple[float, float] | None = None
    tol: float = 1e-4
    max_iterations: int = 1000

    def fit(self, data: Transitions, reward: np.ndarray, terminal: np.ndarray,
            rng: np.random.Generator) -> CellGreedyPolicy:
        result = aggregated_q_iteration(self.cells(data.obs), data.action, reward,
                                        self.cells(data.next_obs), terminal,
                                        self.cells.n_cells, self.n_actions, gamma=self.gamma,
                                        bounds=self.bounds, tol=self.tol,
                                        max_iterations=self.max_iterations)
        return CellGreedyPolicy(self.cells, result.q, info={
            "iterations": result.iterations, "converged": result.converged,
            "pairs_seen": float((result.counts > 0).mean())})
