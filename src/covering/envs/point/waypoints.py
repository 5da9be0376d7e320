"""A scripted controller for the point robot: turn toward a waypoint, move at full speed once
facing it, and go on to the next. It pins the tasks down in the tests (it reaches every goal
along the right waypoints) and probes where an option leaves the robot (benchmarks)."""

from __future__ import annotations

import math

import numpy as np

from covering.envs.point.env import ACTION_HIGH

REACHED = 0.3   # a waypoint counts as passed within this distance
FACING = 0.3    # move only once the heading is this close (rad) to the waypoint's bearing


def toward(obs: np.ndarray, target) -> tuple[np.ndarray, float]:
    """The action that turns toward `target` (x, y), moving at full speed once facing it (within
    `FACING`), and the distance to it."""
    dx, dy = target[0] - obs[0], target[1] - obs[1]
    error = (math.atan2(dy, dx) - obs[2] + math.pi) % (2 * math.pi) - math.pi
    move = 1.0 if abs(error) < FACING else 0.0
    turn = ACTION_HIGH[1]
    return np.array([move, np.clip(error, -turn, turn)]), math.hypot(dx, dy)


def follow(env, obs: np.ndarray, waypoints, steps: int) -> tuple[int | None, list[dict]]:
    """Drive `env` from `obs` through `waypoints` (the last one is held) for at most `steps`
    steps. Returns the step the episode terminated at (the goal; None if it did not) and the
    info of every step, with its reward added."""
    k, infos = 0, []
    for t in range(steps):
        action, distance = toward(obs, waypoints[k])
        if distance < REACHED and k < len(waypoints) - 1:
            k += 1
            action, _ = toward(obs, waypoints[k])
        obs, reward, terminated, _, info = env.step(action)
        infos.append({**info, "reward": reward})
        if terminated:
            return t + 1, infos
    return None, infos
