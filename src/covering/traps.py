"""Traps: regions of the state space the behaviour never leaves once it enters them.

PointFall's chasm is one: a robot that falls in can never climb out. When an agent's own
transitions build an option (online discovery), most of them can lie in the chasm, f puts it at
one end, and the option learns to jump in: its termination set is the trap. `find_traps` finds
such regions from the transitions alone, with no knowledge of the task:

1. States become nodes: the tabular state where the data has one, otherwise one of `clusters`
   k-means clusters of the standardised observations (obs and next_obs together).
2. Node b *follows* node a when some trajectory segment visits b after its first visit of a:
   what the behaviour was seen to reach from a, read off whole trajectories rather than single
   transitions.
3. A node is in a trap when (a) nearly everything that follows it also comes back to it (at
   most a share `tolerance` of its followers does not): it lies in a region with no way out;
   (b) no segment's start state follows it, nor is it one: the region is not where the
   behaviour began; and (c) the behaviour stays at least `dwell` steps after visiting it (the
   median over its visits, to the end of the segment): this keeps out what only looks closed
   because the data ends there, like a goal that ends the episode.

Reading reachability off whole trajectories, not off the graph of single transitions, is what
makes this hold up when the observation does not separate trap and non-trap states cleanly. In
PointFall the observation has no height, so a cluster at the chasm's edge holds robots on the
platform and robots fallen in: in the transition graph that cluster joins the chasm to the
platform, and no region is closed; along trajectories, nothing that follows a fallen robot is
ever on the platform. A region the behaviour leaves for good, like the platform once the block
has dropped into the chasm, is no trap by (a) as long as the data shows a way on from it.

`build_option(..., trapped=)` then draws the termination set from the states outside traps,
or only keeps entries into the set that land in a trap from earning the option's reward
(`trap_handling`). `find_trap_region` also gives the traps as a test on new observations
(`TrapRegion`), so that an option can refuse to start in one (`threshold_option(avoid=)`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.cluster.vq import kmeans2

from covering.config import ConfigError
from covering.types import Transitions


def steps_to_segment_end(continues: np.ndarray) -> np.ndarray:
    """(N,) int: how many transitions follow row i in its trajectory segment (0 on a
    segment's last row)."""
    segment = segment_ids(continues)
    last_row = np.flatnonzero(np.r_[~continues[:-1], True])
    return last_row[segment] - np.arange(continues.shape[0])


def segment_ids(continues: np.ndarray) -> np.ndarray:
    """(N,) int: which trajectory segment each row belongs to, from 0."""
    starts = np.ones(continues.shape[0], dtype=np.int64)
    starts[1:] = ~continues[:-1]
    return np.cumsum(starts) - 1


def follows_matrix(node: np.ndarray, segment: np.ndarray, n_nodes: int) -> np.ndarray:
    """(n_nodes, n_nodes) bool: [a, b] is whether some segment visits node b after its first
    visit of node a (rows in time order; `node` is the node visited at each row)."""
    n_segments = int(segment.max()) + 1 if segment.size else 0
    time = np.arange(node.shape[0], dtype=np.float64)
    first = np.full((n_segments, n_nodes), np.inf)
    last = np.full((n_segments, n_nodes), -np.inf)
    np.minimum.at(first, (segment, node), time)
    np.maximum.at(last, (segment, node), time)
    follows = np.zeros((n_nodes, n_nodes), dtype=bool)
    chunk = max(1, 2**24 // max(n_nodes * n_nodes, 1))     # bounds the (chunk, n, n) block
    for begin in range(0, n_segments, chunk):
        block = slice(begin, begin + chunk)
        follows |= (last[block, None, :] > first[block, :, None]).any(axis=0)
    np.fill_diagonal(follows, False)
    return follows


def trap_nodes(follows: np.ndarray, start_nodes: np.ndarray, dwell_after: np.ndarray,
               dwell: int, tolerance: float) -> np.ndarray:
    """(n_nodes,) bool: the nodes in a trap by the module's rules (a)-(c), from `follows`
    (`follows_matrix`), which nodes segments start in, and each node's median steps to its
    segment's end."""
    followers = follows.sum(axis=1)
    returning = (follows & follows.T).sum(axis=1)
    closed = returning >= (1 - tolerance) * followers        # no followers: closed
    reaches_start = (follows & start_nodes[None, :]).any(axis=1) | start_nodes
    return closed & ~reaches_start & (dwell_after >= dwell)


def trap_node_mask(node: np.ndarray, next_node: np.ndarray, continues: np.ndarray,
                   n_nodes: int, dwell: int, tolerance: float = 0.2) -> np.ndarray:
    """(n_nodes,) bool: which nodes lie in a trap (the module's rules), from each transition's
    node and next node and the segments' ends (`continues`)."""
    segment = segment_ids(continues)
    start_nodes = np.zeros(n_nodes, dtype=bool)
    start_nodes[node[np.r_[True, ~continues[:-1]]]] = True
    remaining = steps_to_segment_end(continues)
    dwell_after = np.zeros(n_nodes)
    order = np.argsort(next_node, kind="stable")
    visited, first_row = np.unique(next_node[order], return_index=True)
    for n, rows in zip(visited, np.split(order, first_row[1:]), strict=True):
        dwell_after[n] = np.median(remaining[rows])
    return trap_nodes(follows_matrix(next_node, segment, n_nodes), start_nodes, dwell_after,
                      dwell, tolerance)


def trap_mask(node: np.ndarray, next_node: np.ndarray, continues: np.ndarray, n_nodes: int,
              dwell: int, tolerance: float = 0.2) -> np.ndarray:
    """(N,) bool: which transitions' next nodes lie in a trap (`trap_node_mask`)."""
    return trap_node_mask(node, next_node, continues, n_nodes, dwell, tolerance)[next_node]


@dataclass(frozen=True)
class TrapRegion:
    """The data's traps as a test on new observations: an observation lies in a trap when the
    k-means centre nearest to its standardised `columns` is a trap node. (The data's own
    marks, `find_traps`, come from k-means' last assignment, one update before its final
    centres, so on the data the two can differ at a cluster's edge.)"""

    mean: np.ndarray        # (D,) the standardisation of the clustered columns
    scale: np.ndarray       # (D,)
    centres: np.ndarray     # (n_nodes, D), standardised
    trapped: np.ndarray     # (n_nodes,) bool
    columns: tuple[int, ...] | None = None

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """(N,) bool for a batch of observations (N, obs_dim)."""
        points = np.asarray(obs, dtype=np.float64).reshape(len(obs), -1)
        if self.columns is not None:
            points = points[:, list(self.columns)]
        if points.shape[1] != self.centres.shape[1]:
            raise ValueError(f"this trap region tests {self.centres.shape[1]} observation "
                             f"columns, got observations with {points.shape[1]}: use it on "
                             "the environment it was found in")
        points = (points - self.mean) / self.scale
        nearest = np.empty(len(points), dtype=np.int64)
        for begin in range(0, len(points), 4096):   # bounds the (chunk, n_nodes) distances
            chunk = points[begin:begin + 4096]
            distances = ((chunk[:, None, :] - self.centres[None, :, :]) ** 2).sum(axis=2)
            nearest[begin:begin + 4096] = distances.argmin(axis=1)
        return self.trapped[nearest]


def cluster_states(obs: np.ndarray, next_obs: np.ndarray, clusters: int,
                   rng: np.random.Generator):
    """Each state's k-means cluster (k = `clusters`), over the standardised (N, D)
    observations of both obs and next_obs: (node of obs, node of next_obs, the standardised
    centres, the mean and the scale of the standardisation)."""
    points = np.concatenate([obs, next_obs]).reshape(2 * obs.shape[0], -1).astype(np.float64)
    mean, scale = points.mean(axis=0), points.std(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    points = (points - mean) / scale
    with warnings.catch_warnings():   # an empty cluster is an unused node, not a problem
        warnings.simplefilter("ignore")
        centres, label = kmeans2(points, clusters, minit="++", rng=rng)
    return label[: obs.shape[0]], label[obs.shape[0]:], centres, mean, scale


def _check_trap_settings(data: Transitions, clusters: int, dwell: int,
                         tolerance: float) -> None:
    if clusters < 2:
        raise ConfigError(f"trap clusters must be at least 2, got {clusters}")
    if dwell < 1:
        raise ConfigError(f"trap dwell must be at least 1 step, got {dwell}")
    if not 0 <= tolerance < 1:
        raise ConfigError(f"trap tolerance must lie in [0, 1), got {tolerance}")
    if data.size == 0:
        raise ConfigError("no transitions to find traps in: sample some first")


def find_traps(data: Transitions, *, clusters: int = 200, dwell: int = 100,
               tolerance: float = 0.2, columns: tuple[int, ...] | None = None,
               rng: np.random.Generator | None = None) -> np.ndarray:
    """(N,) bool: which transitions of `data` end in a trap (module docstring). States are
    the data's tabular states where it has them, else k-means clusters of the observation
    `columns` (all by default) drawn with `rng`."""
    _check_trap_settings(data, clusters, dwell, tolerance)
    if data.state is not None and data.next_state is not None:
        node, next_node = np.asarray(data.state), np.asarray(data.next_state)
        n_nodes = int(max(node.max(), next_node.max())) + 1
        return trap_mask(node, next_node, np.asarray(data.continues, dtype=bool), n_nodes,
                         dwell, tolerance)
    return find_trap_region(data, clusters=clusters, dwell=dwell, tolerance=tolerance,
                            columns=columns, rng=rng)[0]


def find_trap_region(data: Transitions, *, clusters: int = 200, dwell: int = 100,
                     tolerance: float = 0.2, columns: tuple[int, ...] | None = None,
                     rng: np.random.Generator | None = None) -> tuple[np.ndarray, TrapRegion]:
    """`find_traps` over k-means clusters of the observation `columns`, with the traps as a
    `TrapRegion` for new observations: (marks, region). The same draws from `rng` as
    `find_traps`, so the marks are its marks."""
    _check_trap_settings(data, clusters, dwell, tolerance)
    if rng is None:
        raise ConfigError("find_traps clusters observations at random: pass rng=")
    obs, next_obs = data.obs, data.next_obs
    if columns is not None:
        obs, next_obs = obs[:, list(columns)], next_obs[:, list(columns)]
    n_nodes = min(clusters, data.size)
    node, next_node, centres, mean, scale = cluster_states(obs, next_obs, n_nodes, rng)
    trapped = trap_node_mask(node, next_node, np.asarray(data.continues, dtype=bool), n_nodes,
                             dwell, tolerance)
    region = TrapRegion(mean, scale, np.asarray(centres, dtype=np.float64), trapped,
                        None if columns is None else tuple(int(c) for c in columns))
    return trapped[next_node], region
