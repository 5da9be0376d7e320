"""Sampling transitions on grid worlds with a uniformly random behaviour (Algorithm 1's H).

Walks run side by side, vectorised over walks. At each decision a walk picks uniformly among
the four moves and the options whose initiation set holds its state; an option then runs its
policy until it reaches its termination set (or a length cap). Every primitive step is one
recorded transition, with the primitive action taken, also inside an option.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from covering.envs.grid import cell_observations
from covering.envs.gridmap import GridMap
from covering.types import Transitions


class TabularOptionLike(Protocol):
    initiation: np.ndarray
    termination: np.ndarray
    policy: np.ndarray


def random_walk_cells(grid: GridMap, starts: np.ndarray, walk_length: int,
                      rng: np.random.Generator, options: tuple[TabularOptionLike, ...] = (),
                      max_option_steps: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Cells (W, T + 1) and primitive actions (W, T) of W walks of T primitive steps."""
    n_walks = starts.shape[0]
    cap = max_option_steps or 4 * grid.n_states
    cells = np.empty((n_walks, walk_length + 1), dtype=np.int64)
    actions = np.empty((n_walks, walk_length), dtype=np.int64)
    cells[:, 0] = starts
    if options:
        init = np.stack([o.initiation for o in options])        # (O, n)
        term = np.stack([o.termination for o in options])
        policy = np.stack([o.policy for o in options])
    running = np.full(n_walks, -1, dtype=np.int64)               # option id, -1 for none
    running_for = np.zeros(n_walks, dtype=np.int64)
    for t in range(walk_length):
        here = cells[:, t]
        action = rng.integers(4, size=n_walks)
        if options:
            deciding = running < 0
            available = init[:, here].T & deciding[:, None]      # (W, O)
            n_choices = 4 + available.sum(axis=1)
            pick = (rng.random(n_walks) * n_choices).astype(np.int64)
            # pick >= 4 selects the (pick - 4)-th available option
            chose = deciding & (pick >= 4)
            rank = np.cumsum(available, axis=1) - 1
            chosen = np.argmax(available & (rank == (pick - 4)[:, None]), axis=1)
            running = np.where(chose, chosen, running)
            running_for = np.where(chose, 0, running_for)
            action = np.where(deciding & ~chose, pick, action)
            in_option = running >= 0
            action = np.where(in_option, policy[np.maximum(running, 0), here], action)
        nxt = grid.next_cell[here, action]
        cells[:, t + 1] = nxt
        actions[:, t] = action
        if options:
            running_for += in_option
            done = in_option & (term[np.maximum(running, 0), nxt] | (running_for >= cap))
            running = np.where(done, -1, running)
    return cells, actions


def sample_grid_transitions(grid: GridMap, n_transitions: int, walk_length: int,
                            rng: np.random.Generator, *, obs_kind: str = "xy",
                            start: str = "uniform",
                            options: tuple[TabularOptionLike, ...] = ()) -> Transitions:
    """Walks of `walk_length` steps from uniform (or the map's start) cells, enough walks to
    make `n_transitions` (the last walk is cut)."""
    if n_transitions < 1 or walk_length < 1:
        raise ValueError(f"need at least one transition and one step per walk, got "
                         f"{n_transitions} transitions of walks of {walk_length}")
    n_walks = -(-n_transitions // walk_length)
    if start == "uniform":
        starts = rng.integers(grid.n_states, size=n_walks)
    elif start == "fixed":
        starts = np.full(n_walks, grid.starts[0], dtype=np.int64)
    else:
        raise ValueError(f"start must be 'uniform' or 'fixed', got {start!r}")
    cells, actions = random_walk_cells(grid, starts, walk_length, rng, options)
    return transitions_from_walks(grid, cells, actions, obs_kind, limit=n_transitions)


def transitions_from_walks(grid: GridMap, cells: np.ndarray, actions: np.ndarray,
                           obs_kind: str = "xy", limit: int | None = None) -> Transitions:
    """Flatten walks (W, T + 1) into transitions in walk order."""
    n_walks, length = actions.shape
    state = cells[:, :-1].reshape(-1)
    next_state = cells[:, 1:].reshape(-1)
    continues = np.ones((n_walks, length), dtype=bool)
    continues[:, -1] = False
    continues = continues.reshape(-1)
    action = actions.reshape(-1)
    if limit is not None:
        state, next_state, action = state[:limit], next_state[:limit], action[:limit]
        continues = continues[:limit].copy()
        continues[-1] = False
    table = cell_observations(grid, obs_kind)
    return Transitions(obs=table[state], action=action, next_obs=table[next_state],
                       continues=continues, state=state, next_state=next_state)
