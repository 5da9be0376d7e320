"""Do the options work? Measurements a user can read off discovered Pinball options.

- `reach_trials`: an option run from the start many times, with a share of random actions:
  how often it reaches its termination set before its duration cap, and in how many steps
  (Figure 4b from many tries, not one trajectory).
- `near_goal_share`: the share of walks that come within a radius of the goal, without
  options against with the first option (a number for the paper's Figure 4c claim, "the agent
  now consistently gets through the narrow passages").
- `option_diagnostics`: both, with the coverage of a 20 x 20 grid, as one dict (what
  `covering discover --json` prints).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from covering.envs.pinball.config import PinballConfig
from covering.envs.pinball.physics import N_ACTIONS, step_batch
from covering.options import Option


class ReachTrials(NamedTuple):
    reached: np.ndarray      # (tries,) bool: entered the termination set before the cap
    steps: np.ndarray        # (tries,) int: primitive steps the run took
    positions: np.ndarray    # (tries, max_steps + 1, 2): (x, y), NaN after the run ended
    final_obs: np.ndarray | None = None   # (tries, obs_dim): where each run ended (point tasks)
    fell: np.ndarray | None = None        # (tries,) bool: the run ended in PointFall's chasm
    after: list | None = None             # (tries,): `on_arrival`'s result, None if no arrival


def reach_trials(config: PinballConfig, option: Option, rng: np.random.Generator, *,
                 tries: int = 20, epsilon: float = 0.05, max_steps: int | None = None,
                 starts: np.ndarray | None = None) -> ReachTrials:
    """Run `option` `tries` times at once from the start (or once from each of `starts`),
    each step a uniformly random primitive with probability `epsilon`, until its termination
    set, the goal or `max_steps` (default: the option's cap, else 1000)."""
    if starts is not None:
        tries = len(starts)
    if tries < 1 or not 0 <= epsilon <= 1:
        raise ValueError(f"need tries >= 1 and epsilon in [0, 1], got {tries}, {epsilon}")
    limit = int(max_steps or option.max_steps or 1000)
    states = np.tile(config.start_state, (tries, 1)) if starts is None \
        else np.array(starts, dtype=np.float64)
    positions = np.full((tries, limit + 1, 2), np.nan)
    positions[:, 0] = states[:, :2]
    reached = np.asarray(option.termination(states), dtype=bool).copy()
    running = ~reached
    steps = np.zeros(tries, dtype=np.int64)
    for t in range(limit):
        if not running.any():
            break
        actions = np.zeros(tries, dtype=np.int64)
        actions[running] = option.policy(states[running])
        explore = running & (rng.random(tries) < epsilon)
        actions[explore] = rng.integers(N_ACTIONS, size=int(explore.sum()))
        nxt, goal = step_batch(states, actions, config.geometry)
        states = np.where(running[:, None], nxt, states)
        positions[running, t + 1] = states[running, :2]
        steps[running] += 1
        arrived = running & np.asarray(option.termination(states), dtype=bool)
        reached |= arrived
        running &= ~arrived & ~goal
    return ReachTrials(reached, steps, positions)


def near_goal_share(config: PinballConfig, positions: np.ndarray, radius: float = 0.15) -> float:
    """Share of walks, (walks, steps, 2) positions with NaN padding, whose ball centre comes
    within `radius` of the goal's centre."""
    target = np.asarray(config.target[:2])
    distance = np.linalg.norm(positions - target, axis=-1)
    closest = np.min(np.where(np.isfinite(distance), distance, np.inf), axis=1)
    return float(np.mean(closest < radius))


def option_diagnostics(config: PinballConfig, options: tuple[Option, ...],
                       rng: np.random.Generator, *, tries: int = 20, walks: int = 10,
                       length: int = 1000) -> dict:
    """Per option, its reach rate and median steps from the start (`reach_trials`); for the
    first option, the Figure 4c shares near the goal and the coverage, `walks` walks of
    `length` steps without options against as many with option 1."""
    from covering.discovery import sample_pinball, visited_fraction

    trials = [reach_trials(config, option, rng, tries=tries) for option in options]
    without = sample_pinball(config, (), walks, length, rng)[1]
    with_first = sample_pinball(config, tuple(options[:1]), walks, length, rng)[1]
    return {
        "reach_rate": [float(t.reached.mean()) for t in trials],
        "reach_steps_median": [float(np.median(t.steps[t.reached])) if t.reached.any()
                               else None for t in trials],
        "near_goal_without": near_goal_share(config, without),
        "near_goal_with": near_goal_share(config, with_first),
        "coverage_without": visited_fraction(config, without),
        "coverage_with": visited_fraction(config, with_first),
    }
