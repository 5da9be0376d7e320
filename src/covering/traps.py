"""Traps: regions of the state space the behaviour never leaves once it enters them.

PointFall's chasm is one: a robot that falls in can never climb out. When an agent's own
transitions build an option (online discovery), most of them can lie in the chasm, f puts it at
one end, and the option learns to jump in: its termination set is the trap. `find_traps` finds
such regions from the transitions alone, with no knowledge of the task:

1. States become nodes: the tabular state where the data has one, otherwise one of `clusters`
   k-means clusters of the standardised observations (obs and next_obs together).
2. Each transition is an edge from its state's node to its next state's node. The strongly
   connected components of that graph are the classes of nodes that reach one another.
3. A trap is a closed class (no transition leaves it) that holds no segment's start state and
   that the behaviour, once it enters, stays in for at least `dwell` steps (the median over
   its entries, to the end of the segment). The dwell rule keeps out what only looks closed
   because the data ends there: a goal that ends the episode, or a corner a walk reached just
   before its time ran out.

`build_option(..., trapped=)` then draws the termination set from the states outside traps.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.cluster.vq import kmeans2
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from covering.config import ConfigError
from covering.types import Transitions


def steps_to_segment_end(continues: np.ndarray) -> np.ndarray:
    """(N,) int: how many transitions follow row i in its trajectory segment (0 on a
    segment's last row)."""
    remaining = np.zeros(continues.shape[0], dtype=np.int64)
    for i in range(continues.shape[0] - 2, -1, -1):
        remaining[i] = remaining[i + 1] + 1 if continues[i] else 0
    return remaining


def closed_classes(source: np.ndarray, target: np.ndarray,
                   n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """The strongly connected components of the graph with edges source[i] -> target[i]:
    (component of each node (n_nodes,), whether each component is closed, i.e. no edge leaves
    it)."""
    graph = coo_matrix((np.ones(source.shape[0]), (source, target)), shape=(n_nodes, n_nodes))
    n_components, component = connected_components(graph.tocsr(), directed=True,
                                                   connection="strong")
    leaves = component[source] != component[target]
    closed = np.ones(n_components, dtype=bool)
    closed[component[source[leaves]]] = False
    return component, closed


def trap_mask(node: np.ndarray, next_node: np.ndarray, continues: np.ndarray, n_nodes: int,
              dwell: int) -> np.ndarray:
    """(N,) bool: which transitions' next nodes lie in a trap (see the module's rules), from
    each transition's node and next node and the segments' ends (`continues`)."""
    component, closed = closed_classes(node, next_node, n_nodes)
    starts = np.ones(continues.shape[0], dtype=bool)
    starts[1:] = ~continues[:-1]
    candidate = closed.copy()
    candidate[component[node[starts]]] = False
    comp_of, comp_next = component[node], component[next_node]
    entries = np.flatnonzero(candidate[comp_next] & (comp_of != comp_next))
    stays = steps_to_segment_end(continues)[entries]
    trap = np.zeros_like(closed)
    for c in np.unique(comp_next[entries]):
        trap[c] = np.median(stays[comp_next[entries] == c]) >= dwell
    return trap[comp_next]


def cluster_states(obs: np.ndarray, next_obs: np.ndarray, clusters: int,
                   rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Each state's k-means cluster (k = `clusters`), over the standardised (N, D)
    observations of both obs and next_obs: (node of obs, node of next_obs)."""
    points = np.concatenate([obs, next_obs]).reshape(2 * obs.shape[0], -1).astype(np.float64)
    scale = points.std(axis=0)
    points = (points - points.mean(axis=0)) / np.where(scale > 0, scale, 1.0)
    with warnings.catch_warnings():   # an empty cluster is an unused node, not a problem
        warnings.simplefilter("ignore")
        _, label = kmeans2(points, clusters, minit="++", rng=rng)
    return label[: obs.shape[0]], label[obs.shape[0]:]


def find_traps(data: Transitions, *, clusters: int = 100, dwell: int = 100,
               columns: tuple[int, ...] | None = None,
               rng: np.random.Generator | None = None) -> np.ndarray:
    """(N,) bool: which transitions of `data` end in a trap (module docstring). States are
    the data's tabular states where it has them, else k-means clusters of the observation
    `columns` (all by default) drawn with `rng`."""
    if clusters < 2:
        raise ConfigError(f"trap clusters must be at least 2, got {clusters}")
    if dwell < 1:
        raise ConfigError(f"trap dwell must be at least 1 step, got {dwell}")
    if data.size == 0:
        raise ConfigError("no transitions to find traps in: sample some first")
    if data.state is not None and data.next_state is not None:
        node, next_node = np.asarray(data.state), np.asarray(data.next_state)
        n_nodes = int(max(node.max(), next_node.max())) + 1
    else:
        obs, next_obs = data.obs, data.next_obs
        if columns is not None:
            obs, next_obs = obs[:, list(columns)], next_obs[:, list(columns)]
        rng = rng if rng is not None else np.random.default_rng(0)
        node, next_node = cluster_states(obs, next_obs, min(clusters, data.size), rng)
        n_nodes = min(clusters, data.size)
    return trap_mask(node, next_node, np.asarray(data.continues, dtype=bool), n_nodes, dwell)
