"""Grid-world Gymnasium environment over a text map (see `covering.envs.gridmap`)."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from covering.envs.gridmap import GridMap, MapError, load_map

OBS_KINDS = ("xy", "onehot", "image")
START_KINDS = ("fixed", "uniform")

# Pixel values of the image observation.
IMAGE_WALL, IMAGE_FREE, IMAGE_AGENT = 0, 128, 255


def cell_observations(grid: GridMap, kind: str) -> np.ndarray:
    """Observation of every free cell, stacked: (n, 2), (n, n) or (n, height, width, 1)."""
    if kind == "xy":
        # x is the column and y the row, each scaled to [0, 1].
        scale = np.array([max(grid.width - 1, 1), max(grid.height - 1, 1)], dtype=np.float32)
        return grid.cells[:, ::-1].astype(np.float32) / scale
    if kind == "onehot":
        return np.eye(grid.n_states, dtype=np.float32)
    if kind == "image":
        base = np.where(grid.walls, IMAGE_WALL, IMAGE_FREE).astype(np.uint8)
        images = np.repeat(base[None], grid.n_states, axis=0)
        images[np.arange(grid.n_states), grid.cells[:, 0], grid.cells[:, 1]] = IMAGE_AGENT
        return images[..., None]
    raise MapError(f"unknown observation kind {kind!r}: choose one of {', '.join(OBS_KINDS)}")


class GridEnv(gym.Env):
    """A grid world built from a text map.

    ## Description
    An agent moves between the free cells of a map. The uniform random policy over its four
    moves induces the state graph whose Laplacian eigenfunctions deep covering options learn.

    ## Action Space
    `Discrete(4)`: 0 up, 1 right, 2 down, 3 left. A move into a wall or off the map stays in
    place.

    ## Observation Space
    - `"xy"` (default): `Box(0, 1, (2,), float32)`, the column and row scaled to [0, 1].
    - `"onehot"`: `Box(0, 1, (n,), float32)`, one entry per free cell (reading order).
    - `"image"`: `Box(0, 255, (height, width, 1), uint8)`: walls 0, free 128, agent 255.

    ## Rewards
    `step_reward` on every step, plus `goal_reward` when the agent enters a goal cell.

    ## Starting State
    `start="fixed"`: the map's first start cell ('a' or 'S'; the first free cell when it marks
    none). `start="uniform"`: a uniformly random free cell. `reset(options={"cell": (row, col)})`
    starts from a given free cell.

    ## Episode End
    Terminated on entering a goal cell when `terminate_at_goal` and the map has a goal.
    Truncation comes from `max_episode_steps` at registration (or `gymnasium.make`).

    ## Arguments
    `map` (bundled map name or path), `obs` ("xy", "onehot", "image"), `start`
    ("fixed", "uniform"), `goal_reward` (default 1.0), `step_reward` (default 0.0),
    `terminate_at_goal` (default True), `on_disconnected` ("error" or "warn").

    ## Version History
    - v0: initial version.

    `info` holds `cell` (the free-cell index) and `pos` (row, col).
    """

    metadata = {"render_modes": ["rgb_array", "ansi"], "render_fps": 10}

    def __init__(self, map: str | Path | GridMap = "fourroom", obs: str = "xy",
                 start: str = "fixed", goal_reward: float = 1.0, step_reward: float = 0.0,
                 terminate_at_goal: bool = True, on_disconnected: str = "error",
                 render_mode: str | None = None):
        if start not in START_KINDS:
            raise MapError(f"unknown start {start!r}: choose one of {', '.join(START_KINDS)}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise MapError(f"unknown render_mode {render_mode!r}: use 'rgb_array' or 'ansi'")
        self.grid = map if isinstance(map, GridMap) else load_map(map,
                                                                  on_disconnected=on_disconnected)
        self.obs_kind = obs
        self._cell_obs = cell_observations(self.grid, obs)
        self.start = start
        self.goal_reward = float(goal_reward)
        self.step_reward = float(step_reward)
        self.terminate_at_goal = bool(terminate_at_goal)
        self.render_mode = render_mode
        self._is_goal = np.zeros(self.grid.n_states, dtype=bool)
        self._is_goal[list(self.grid.goals)] = True

        self.action_space = spaces.Discrete(4)
        if obs == "image":
            self.observation_space = spaces.Box(0, 255, self._cell_obs.shape[1:], np.uint8)
        else:
            self.observation_space = spaces.Box(0.0, 1.0, self._cell_obs.shape[1:], np.float32)
        self.cell = self.grid.starts[0]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "cell" in options:
            row, col = options["cell"]
            self.cell = self.grid.index_of(int(row), int(col))
        elif self.start == "uniform":
            self.cell = int(self.np_random.integers(self.grid.n_states))
        else:
            self.cell = self.grid.starts[0]
        return self._cell_obs[self.cell].copy(), self._info()

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r} is not in Discrete(4): use 0 up, 1 right, "
                             "2 down, 3 left")
        self.cell = int(self.grid.next_cell[self.cell, int(action)])
        at_goal = bool(self._is_goal[self.cell])
        reward = self.step_reward + (self.goal_reward if at_goal else 0.0)
        terminated = at_goal and self.terminate_at_goal
        return self._cell_obs[self.cell].copy(), reward, terminated, False, self._info()

    def render(self):
        if self.render_mode == "ansi":
            chars = [list(row) for row in self.grid.to_text().splitlines()]
            r, c = self.grid.cells[self.cell]
            chars[r][c] = "@"
            return "\n".join("".join(row) for row in chars) + "\n"
        if self.render_mode == "rgb_array":
            image = np.where(self.grid.walls[..., None], 0, 255).astype(np.uint8)
            image = np.repeat(image, 3, axis=2)
            for g in self.grid.goals:
                image[tuple(self.grid.cells[g])] = (220, 30, 30)
            image[tuple(self.grid.cells[self.cell])] = (30, 30, 220)
            return np.kron(image, np.ones((8, 8, 1), dtype=np.uint8))
        return None

    def _info(self) -> dict:
        row, col = self.grid.cells[self.cell]
        return {"cell": self.cell, "pos": (int(row), int(col))}
