"""Tabular options as arrays, and Monte Carlo cover time of a grid world with and without them.

Cover time is the expected number of steps a random walk needs to visit every state (Broder &
Karlin 1989); the paper bounds it by n^2 ln n / lambda_2 (Jinnai et al., ICLR 2020, Eq. 1), and
covering options (Jinnai et al., ICML 2019) add options that raise lambda_2 to shrink that bound.
Two ways to count it (specs/algorithm.md, "Cover time"), both from a uniformly random start:

- `cover_time`, as an agent (the project's standard): each decision is uniform over the 4 moves
  (a blocked move stays and still costs a step) plus the options whose initiation set holds the
  current state; an option runs step by step to termination, every primitive step counts and
  every state it passes through counts as visited;
- `graph_cover_time`, as a graph (the theory): each step goes to a neighbour chosen in proportion
  to the edge weight, so an added edge is one more neighbour and one step.

The walk loops are numba kernels on plain arrays that draw from an explicit
`np.random.default_rng(seed)` passed in (numba compiles Generator methods), so one seed gives
identical samples on every run and numpy's global state is never touched.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np
import scipy.sparse as sp

if TYPE_CHECKING:
    from collections.abc import Sequence

    from covering.envs.gridmap import GridMap

__all__ = [
    "CoverTime",
    "TabularOption",
    "cover_time",
    "execute_option",
    "graph_cover_time",
    "point_option",
]


# ----------------------------------------------------------------------------------------------
# Options
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class TabularOption:
    """An option on the n free cells of a grid map, as three arrays (one representation for all).

    Started in a state of `initiation`, it takes `policy[s]` at each state s until it enters a
    state of `termination` (checked after every step, as in the options framework, so it always
    takes at least one step) or a cap on its length is hit.
    """

    initiation: np.ndarray
    """(n,) bool: the states where the option may be started."""
    termination: np.ndarray
    """(n,) bool: the states where the option stops."""
    policy: np.ndarray
    """(n,) int64: the action (0 up, 1 right, 2 down, 3 left) taken at each state while it runs."""

    def __post_init__(self) -> None:
        init = np.asarray(self.initiation)
        term = np.asarray(self.termination)
        policy = np.asarray(self.policy)
        if init.ndim != 1 or init.dtype != np.bool_:
            raise ValueError(f"initiation must be a 1-D bool array, got {init.dtype} {init.shape}")
        if term.shape != init.shape or term.dtype != np.bool_:
            raise ValueError(f"termination must be bool with shape {init.shape}, got "
                             f"{term.dtype} {term.shape}")
        if policy.shape != init.shape or not np.issubdtype(policy.dtype, np.integer):
            raise ValueError(f"policy must be integer with shape {init.shape}, got "
                             f"{policy.dtype} {policy.shape}")
        if policy.size and (policy.min() < 0 or policy.max() > 3):
            raise ValueError("policy holds actions outside 0..3: use 0 up, 1 right, 2 down, 3 left")
        for name, arr, dtype in (("initiation", init, np.bool_), ("termination", term, np.bool_),
                                 ("policy", policy, np.int64)):
            arr = np.array(arr, dtype=dtype)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)

    @property
    def n_states(self) -> int:
        return int(self.initiation.shape[0])


def point_option(grid: GridMap, source: int, target: int) -> TabularOption:
    """A point option (Jinnai et al. 2019): from `source`, walk a shortest path to `target`.

    The policy at every state is the first action of a BFS shortest path to `target` (the lowest
    action index among ties); states that cannot reach `target` get action 0.
    """
    n = grid.n_states
    for name, s in (("source", source), ("target", target)):
        if not 0 <= s < n:
            raise ValueError(f"{name}={s} is not a free-cell index of map {grid.name!r} "
                             f"(0..{n - 1})")
    if source == target:
        raise ValueError(f"source and target are both {source}: a point option must move")
    next_cell = np.asarray(grid.next_cell)
    predecessors: list[list[int]] = [[] for _ in range(n)]
    for s in range(n):
        for s_next in set(next_cell[s].tolist()) - {s}:
            predecessors[s_next].append(s)
    dist = np.full(n, -1, dtype=np.int64)
    dist[target] = 0
    queue = deque([target])
    while queue:
        s = queue.popleft()
        for p in predecessors[s]:
            if dist[p] < 0:
                dist[p] = dist[s] + 1
                queue.append(p)
    if dist[source] < 0:
        raise ValueError(f"target {target} cannot be reached from source {source}")
    policy = np.zeros(n, dtype=np.int64)
    for s in np.flatnonzero(dist > 0):
        policy[s] = int(np.argmax(dist[next_cell[s]] == dist[s] - 1))
    initiation = np.zeros(n, dtype=bool)
    initiation[source] = True
    termination = np.zeros(n, dtype=bool)
    termination[target] = True
    return TabularOption(initiation, termination, policy)


def execute_option(grid: GridMap, option: TabularOption, state: int, *,
                   max_len: int | None = None) -> np.ndarray:
    """The states an option passes through when started in `state`, one per primitive step.

    Stops on entering the termination set or after `max_len` steps (default 4 n), so a broken
    policy cannot hang a walk. The cover-time kernel executes options the same way.
    """
    _check_options([option], grid.n_states)
    if not 0 <= state < grid.n_states or not option.initiation[state]:
        raise ValueError(f"state {state} is not in the option's initiation set")
    cap = 4 * grid.n_states if max_len is None else int(max_len)
    path = []
    for _ in range(cap):
        state = int(grid.next_cell[state, option.policy[state]])
        path.append(state)
        if option.termination[state]:
            break
    return np.array(path, dtype=np.int64)


# ----------------------------------------------------------------------------------------------
# Cover time
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class CoverTime:
    """Monte Carlo estimate of the expected cover time, in primitive steps."""

    mean: float
    """Mean of `samples`; a lower bound on the expectation when `n_censored` > 0."""
    ci95: tuple[float, float]
    """Normal-approximation 95% interval, mean -/+ 1.96 std / sqrt(n_walks) (nan for 1 walk)."""
    samples: np.ndarray
    """(n_walks,) int64: steps each walk took to visit every state (max_steps when censored)."""
    n_censored: int
    """Walks that hit max_steps before visiting every state."""
    n_walks: int
    """Number of walks."""


def cover_time(grid: GridMap, options: Sequence[TabularOption] = (), *, n_walks: int = 200,
               max_steps: int = 200_000, seed: int = 0,
               option_cap: int | None = None) -> CoverTime:
    """Cover time as an agent: uniform over 4 moves plus available options, every step counted.

    Each walk starts in a uniformly random free cell. At each decision the agent picks uniformly
    among the 4 moves and the options whose initiation set holds its state; an option runs to
    termination (or `option_cap` steps, default 4 n). A walk that has not visited every cell
    after `max_steps` primitive steps is censored at max_steps, so the mean is then a lower
    bound. One `seed` gives identical samples on every run.
    """
    n = grid.n_states
    _check_walk_args(n_walks, max_steps, seed)
    options = list(options)
    _check_options(options, n)
    cap = 4 * n if option_cap is None else int(option_cap)
    if cap < 1:
        raise ValueError(f"option_cap must be >= 1, got {cap}")
    k = len(options)
    init = np.array([o.initiation for o in options], dtype=np.bool_).reshape(k, n)
    term = np.array([o.termination for o in options], dtype=np.bool_).reshape(k, n)
    policy = np.array([o.policy for o in options], dtype=np.int64).reshape(k, n)
    # CSR list of the options available in each state, so a decision costs O(1).
    avail = sp.csr_matrix(init.T.astype(np.int8))
    samples, covered = _agent_walks(
        np.ascontiguousarray(grid.next_cell, dtype=np.int64), avail.indptr.astype(np.int64),
        avail.indices.astype(np.int64), term, policy, cap, int(n_walks), int(max_steps),
        np.random.default_rng(int(seed)))
    return _summary(samples, covered)


def graph_cover_time(adj: np.ndarray, edges: Sequence[tuple[int, int]] = (), *,
                     n_walks: int = 200, max_steps: int = 200_000, seed: int = 0) -> CoverTime:
    """Cover time as a graph: each step goes to a neighbour drawn in proportion to edge weight.

    `adj` is a (weighted, non-negative) adjacency; each pair in `edges` adds weight 1 both ways,
    so an added edge is one more neighbour, crossed in one step. A diagonal entry is a self loop
    that costs a step. Walks start in a uniformly random node; censoring as in `cover_time`.
    """
    _check_walk_args(n_walks, max_steps, seed)
    weights = sp.lil_matrix(adj, dtype=np.float64) if sp.issparse(adj) else \
        np.array(adj, dtype=np.float64)
    if weights.ndim != 2 or weights.shape[0] != weights.shape[1]:
        raise ValueError(f"adj must be a square matrix, got shape {weights.shape}")
    n = weights.shape[0]
    for i, j in edges:
        if not (0 <= i < n and 0 <= j < n):
            raise ValueError(f"edge ({i}, {j}) has a node outside 0..{n - 1}")
        weights[i, j] += 1.0
        if i != j:
            weights[j, i] += 1.0
    weights = sp.csr_matrix(weights)
    weights.eliminate_zeros()
    if not np.all(np.isfinite(weights.data)) or (weights.data < 0).any():
        raise ValueError("adj has negative, NaN or infinite entries: give non-negative weights")
    row_sum = np.asarray(weights.sum(axis=1)).ravel()
    if n > 1 and (row_sum <= 0).any():
        raise ValueError(f"node {int(np.argmax(row_sum <= 0))} has no neighbour, so a walk "
                         "stops there: connect it or remove it")
    cum = np.empty_like(weights.data)
    for i in range(n):
        lo, hi = weights.indptr[i], weights.indptr[i + 1]
        cum[lo:hi] = np.cumsum(weights.data[lo:hi])
    samples, covered = _graph_walks(weights.indptr.astype(np.int64),
                                    weights.indices.astype(np.int64), cum, n, int(n_walks),
                                    int(max_steps), np.random.default_rng(int(seed)))
    return _summary(samples, covered)


def _summary(samples: np.ndarray, covered: np.ndarray) -> CoverTime:
    n_walks = int(samples.size)
    mean = float(samples.mean())
    half = 1.96 * float(samples.std(ddof=1)) / np.sqrt(n_walks) if n_walks > 1 else np.nan
    return CoverTime(mean=mean, ci95=(float(mean - half), float(mean + half)), samples=samples,
                     n_censored=int((~covered).sum()), n_walks=n_walks)


def _check_walk_args(n_walks: int, max_steps: int, seed: int) -> None:
    if int(n_walks) < 1:
        raise ValueError(f"n_walks must be >= 1, got {n_walks}")
    if int(max_steps) < 1:
        raise ValueError(f"max_steps must be >= 1, got {max_steps}")
    if int(seed) < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed}")


def _check_options(options: Sequence[TabularOption], n: int) -> None:
    for i, option in enumerate(options):
        if not isinstance(option, TabularOption):
            raise ValueError(f"options[{i}] is a {type(option).__name__}, not a TabularOption")
        if option.n_states != n:
            raise ValueError(f"options[{i}] is defined on {option.n_states} states but the map "
                             f"has {n}: build it from this map")


# ----------------------------------------------------------------------------------------------
# Kernels (numba), drawing from the np.random.Generator they are given.
# ----------------------------------------------------------------------------------------------


@numba.njit(cache=True)
def _agent_walks(next_cell, avail_ptr, avail_opt, term, policy, option_cap, n_walks, max_steps,
                 rng):
    n = next_cell.shape[0]
    samples = np.empty(n_walks, dtype=np.int64)
    covered = np.zeros(n_walks, dtype=np.bool_)
    last_seen = np.full(n, -1, dtype=np.int64)  # walk index of the last visit: no reset per walk
    for w in range(n_walks):
        s = rng.integers(0, n)
        last_seen[s] = w
        n_seen = 1
        t = 0
        while n_seen < n and t < max_steps:
            lo = avail_ptr[s]
            choice = rng.integers(0, 4 + avail_ptr[s + 1] - lo)
            if choice < 4:
                s = next_cell[s, choice]
                t += 1
                if last_seen[s] != w:
                    last_seen[s] = w
                    n_seen += 1
            else:
                o = avail_opt[lo + choice - 4]
                for _ in range(option_cap):
                    s = next_cell[s, policy[o, s]]
                    t += 1
                    if last_seen[s] != w:
                        last_seen[s] = w
                        n_seen += 1
                    if term[o, s] or n_seen == n or t >= max_steps:
                        break
        covered[w] = n_seen == n
        samples[w] = t
    return samples, covered


@numba.njit(cache=True)
def _graph_walks(indptr, indices, cum_weight, n, n_walks, max_steps, rng):
    samples = np.empty(n_walks, dtype=np.int64)
    covered = np.zeros(n_walks, dtype=np.bool_)
    last_seen = np.full(n, -1, dtype=np.int64)
    for w in range(n_walks):
        s = rng.integers(0, n)
        last_seen[s] = w
        n_seen = 1
        t = 0
        while n_seen < n and t < max_steps:
            lo = indptr[s]
            hi = indptr[s + 1]
            u = rng.random() * cum_weight[hi - 1]
            k = lo + np.searchsorted(cum_weight[lo:hi], u, side="right")
            s = indices[min(k, hi - 1)]
            t += 1
            if last_seen[s] != w:
                last_seen[s] = w
                n_seen += 1
        covered[w] = n_seen == n
        samples[w] = t
    return samples, covered
