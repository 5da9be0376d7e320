"""Named containers passed between modules."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Transitions(NamedTuple):
    """Primitive transitions in the order they were sampled.

    Consecutive rows continue one another (`next_obs[i]` is `obs[i + 1]`) unless
    `continues[i]` is False, which marks the last transition of a trajectory segment. That
    order lets the eigenfunction trainer draw pairs (s_t, s_{t+j}) with j > 1.
    """

    obs: np.ndarray
    """(N, *obs_shape) observation before the step."""
    action: np.ndarray
    """The primitive action taken (also inside options): (N,) int64 where actions are
    discrete, (N, action_dim) float where they are continuous (the point tasks)."""
    next_obs: np.ndarray
    """(N, *obs_shape) observation after the step."""
    continues: np.ndarray
    """(N,) bool: the next row starts at this row's next_obs, in the same trajectory."""
    state: np.ndarray | None = None
    """(N,) int64 tabular state index of obs, where the environment has one (grids)."""
    next_state: np.ndarray | None = None
    """(N,) int64 tabular state index of next_obs, where the environment has one."""

    @property
    def size(self) -> int:
        """Number of transitions (len() of a NamedTuple counts its fields)."""
        return int(self.action.shape[0])


def concat_transitions(parts: list[Transitions]) -> Transitions:
    """Join datasets; each part's last row ends a segment."""
    if not parts:
        raise ValueError("no transitions to join: sample at least one trajectory")
    continues = []
    for part in parts:
        c = part.continues.copy()
        if c.size:
            c[-1] = False
        continues.append(c)
    has_state = all(p.state is not None for p in parts)
    return Transitions(
        obs=np.concatenate([p.obs for p in parts]),
        action=np.concatenate([p.action for p in parts]),
        next_obs=np.concatenate([p.next_obs for p in parts]),
        continues=np.concatenate(continues),
        state=np.concatenate([p.state for p in parts]) if has_state else None,
        next_state=np.concatenate([p.next_state for p in parts]) if has_state else None,
    )


def kept_rows(data: Transitions, keep: np.ndarray) -> Transitions:
    """The rows of `data` where `keep` (N,) holds, in order; a kept row whose next row is
    dropped ends its segment, so pairs drawn along segments never jump over a gap."""
    keep = np.asarray(keep, dtype=bool)
    continues = data.continues & np.append(keep[1:], False)
    return Transitions(obs=data.obs[keep], action=data.action[keep],
                       next_obs=data.next_obs[keep], continues=continues[keep],
                       state=None if data.state is None else data.state[keep],
                       next_state=None if data.next_state is None else data.next_state[keep])
