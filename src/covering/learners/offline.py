"""What the deep learners' offline fits share (Algorithm 1, line 6): a fixed dataset checked
and turned into tensors once, and minibatches drawn from it by an explicit generator."""

from __future__ import annotations

from collections.abc import Iterator
from typing import NamedTuple

import numpy as np
import torch


class OfflineData(NamedTuple):
    """A fixed dataset as tensors; `discount` is gamma, or 0 where the next state is terminal."""

    obs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    discount: torch.Tensor
    next_obs: torch.Tensor

    def minibatches(self, batch_size: int, steps: int, generator: torch.Generator,
                    favoured: np.ndarray | None = None,
                    share: float = 0.0) -> Iterator[tuple[torch.Tensor, ...]]:
        """`steps` minibatches (obs, action, reward, discount, next_obs), each drawn
        uniformly with replacement; with `favoured` row indices and a `share` in (0, 1), that
        share of each minibatch is drawn uniformly from those rows instead."""
        for i in self.rows(batch_size, steps, generator, favoured, share):
            yield tuple(t[i] for t in self)

    def rows(self, batch_size: int, steps: int, generator: torch.Generator,
             favoured: np.ndarray | None = None, share: float = 0.0) -> Iterator[torch.Tensor]:
        """The row indices of `minibatches`, one tensor per minibatch."""
        n = len(self.reward)
        extra = 0 if favoured is None or len(favoured) == 0 else round(share * batch_size)
        chosen = None if extra == 0 else torch.as_tensor(np.asarray(favoured, dtype=np.int64))
        for _ in range(steps):
            i = torch.randint(n, (batch_size - extra,), generator=generator)
            if extra:
                i = torch.cat([i, chosen[torch.randint(len(chosen), (extra,),
                                                       generator=generator)]])
            yield i


def entries(terminal: np.ndarray, continues: np.ndarray) -> np.ndarray:
    """(N,) bool: the terminal transitions whose own state was not reached by a terminal one
    (the first transition of a segment counts as from outside)."""
    terminal, continues = np.asarray(terminal, dtype=bool), np.asarray(continues, dtype=bool)
    was_inside = np.r_[False, terminal[:-1] & continues[:-1]]
    return terminal & ~was_inside


def leading_to(events: np.ndarray, continues: np.ndarray, horizon: int) -> np.ndarray:
    """Row indices of each event transition and of the `horizon` transitions before it in
    its trajectory segment (`continues[i]` False ends a segment), in order."""
    events, continues = np.asarray(events, dtype=bool), np.asarray(continues, dtype=bool)
    if events.shape != continues.shape or horizon < 0:
        raise ValueError(f"need events and continues of one shape and horizon >= 0, got "
                         f"{events.shape}, {continues.shape} and {horizon}")
    marked = np.zeros(len(events), dtype=bool)
    left = -1
    for i in range(len(events) - 1, -1, -1):
        if not continues[i]:
            left = -1
        if events[i]:
            left = horizon
        if left >= 0:
            marked[i] = True
            left -= 1
    return np.flatnonzero(marked)


def segment_returns(reward: np.ndarray, terminal: np.ndarray, continues: np.ndarray,
                    gamma: float) -> np.ndarray:
    """(N,) float: each transition's discounted return in the data itself, up to the first
    terminal transition at or after it, or the end of its trajectory segment
    (`continues[i]` False ends one): G_i = r_i + gamma * G_(i+1), with nothing after a
    terminal transition or a segment's end."""
    reward = np.asarray(reward, dtype=np.float64)
    if not reward.shape == np.shape(terminal) == np.shape(continues):
        raise ValueError(f"need reward, terminal and continues of one shape, got "
                         f"{reward.shape}, {np.shape(terminal)} and {np.shape(continues)}")
    stop = np.asarray(terminal, dtype=bool) | ~np.asarray(continues, dtype=bool)
    returns = np.empty_like(reward)
    later = 0.0
    for i in range(len(reward) - 1, -1, -1):
        later = reward[i] + (0.0 if stop[i] else gamma * later)
        returns[i] = later
    return returns


def offline_data(obs: np.ndarray, action: np.ndarray, reward: np.ndarray, next_obs: np.ndarray,
                 terminal: np.ndarray, gamma: float, action_dtype=np.int64) -> OfflineData:
    """The dataset checked (not empty, no NaN) and as tensors; float32 observations."""
    n = len(reward)
    if n == 0:
        raise ValueError("the dataset holds no transitions: sample some before fitting")
    arrays = [np.asarray(a, np.float32) for a in (obs, reward, next_obs)]
    action = np.asarray(action)
    if not (all(np.isfinite(a).all() for a in arrays) and np.isfinite(action).all()):
        raise ValueError("the dataset holds NaN or infinite rewards, actions or observations")
    obs_t, reward_t, next_t = (torch.as_tensor(a) for a in arrays)
    discount = torch.as_tensor(np.where(terminal, 0.0, gamma), dtype=torch.float32)
    return OfflineData(obs_t, torch.as_tensor(action.astype(action_dtype)), reward_t, discount,
                       next_t)
