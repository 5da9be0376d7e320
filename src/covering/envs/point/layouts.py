"""The three point tasks' mazes as data: layouts, goals and the geometry read from them.

HIRO's tasks (Nachum et al. 2018, `efficient-hrl` `environments/maze_env.py`), as
`../shared/specs/point-envs.md` gives them. A layout is a list of rows of cells: '1' wall,
'0' free, 'r' the robot's start, 'B' the movable block, 'C' chasm. Cell (i, j) is centred at
(j s - x_r, i s - y_r) with (x_r, y_r) the start cell's (j s, i s), so the robot starts at the
origin and row i grows along +y.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CELL_SIZE = 4.0
"""HIRO's size_scaling for the point robot."""

GOAL_RADIUS = 5.0 * CELL_SIZE / 8.0
"""The goal counts as reached within this distance: HIRO's success radius of 5 at cell size 8
(the ant), scaled to the point's cell size, 2.5 (the paper does not say)."""

CELL_KINDS = {"1": "wall", "0": "free", "r": "start", "B": "block", "C": "chasm"}


class LayoutError(ValueError):
    """A layout string the point tasks cannot build; the message says what is wrong."""


@dataclass(frozen=True)
class Layout:
    """A maze: its rows, its goal (world coordinates) and which way its block may move."""

    name: str
    rows: tuple[str, ...]
    goal: tuple[float, float]
    block_axes: str = ""
    """The block's slide joints, "xy" (PointPush) or "yz" (PointFall); "" for no block."""
    elevated: bool = False
    """Free cells stand on platforms half a cell high and chasm cells are holes (PointFall)."""
    cell_size: float = CELL_SIZE

    def __post_init__(self):
        widths = {len(row) for row in self.rows}
        if len(widths) != 1:
            raise LayoutError(f"layout {self.name!r}: rows have different lengths {sorted(widths)}")
        unknown = sorted({c for row in self.rows for c in row} - set(CELL_KINDS))
        if unknown:
            raise LayoutError(f"layout {self.name!r}: unknown cell characters {unknown}; use "
                              f"{', '.join(repr(c) for c in CELL_KINDS)}")
        starts = [c for row in self.rows for c in row if c == "r"]
        if len(starts) != 1:
            raise LayoutError(f"layout {self.name!r} needs exactly one start 'r', "
                              f"got {len(starts)}")
        blocks = sum(row.count("B") for row in self.rows)
        if blocks != (1 if self.block_axes else 0):
            raise LayoutError(f"layout {self.name!r} has {blocks} blocks 'B' and block axes "
                              f"{self.block_axes!r}: give one block exactly when it can move")
        if "C" in "".join(self.rows) and not self.elevated:
            raise LayoutError(f"layout {self.name!r} has chasm cells 'C' but is not elevated")

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.rows), len(self.rows[0])

    @property
    def start_cell(self) -> tuple[int, int]:
        return next((i, row.index("r")) for i, row in enumerate(self.rows) if "r" in row)

    def cells(self, kinds: str) -> list[tuple[int, int]]:
        """(i, j) of every cell whose character is in `kinds`, row by row."""
        return [(i, j) for i, row in enumerate(self.rows) for j, c in enumerate(row)
                if c in kinds]

    def centre(self, i: int, j: int) -> tuple[float, float]:
        """World (x, y) of cell (i, j)'s centre."""
        i_r, j_r = self.start_cell
        return ((j - j_r) * self.cell_size, (i - i_r) * self.cell_size)

    @property
    def platform_height(self) -> float:
        """Height of the floor the robot starts on: half a cell when elevated, else 0."""
        return 0.5 * self.cell_size if self.elevated else 0.0

    @property
    def max_goal_distance(self) -> float:
        """The largest L2 distance to the goal over the free space (every corner of every
        cell that is not a wall): the dense reward's scale."""
        half = self.cell_size / 2
        corners = np.array([(x + dx, y + dy) for i, j in self.cells("0rBC")
                            for x, y in [self.centre(i, j)]
                            for dx in (-half, half) for dy in (-half, half)])
        return float(np.linalg.norm(corners - np.asarray(self.goal), axis=1).max())

    def clearance(self, xy: np.ndarray) -> np.ndarray:
        """(N,) distance from each world point `xy` (N, 2) to the nearest cell the robot
        cannot stand in: a wall, a chasm, the block's cell, or outside the layout."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        half = self.cell_size / 2
        blocked = np.array([self.centre(i, j) for i, j in self.cells("1CB")])
        gaps = np.maximum(np.abs(xy[:, None, :] - blocked[None]) - half, 0.0)
        return np.linalg.norm(gaps, axis=2).min(axis=1)

    def sample_free(self, rng: np.random.Generator, n: int, margin: float) -> np.ndarray:
        """(n, 2) points drawn uniformly over the free cells, each at least `margin` from
        every cell the robot cannot stand in (rejection sampling)."""
        cells = np.array([self.centre(i, j) for i, j in self.cells("0r")])
        points = np.empty((0, 2))
        while len(points) < n:
            draw = cells[rng.integers(len(cells), size=2 * n)] + rng.uniform(
                -self.cell_size / 2, self.cell_size / 2, size=(2 * n, 2))
            points = np.concatenate([points, draw[self.clearance(draw) >= margin]])
        return points[:n]

    def cell_of(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) integer (i, j) of the cells holding world points `xy` (N, 2)."""
        i_r, j_r = self.start_cell
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        j = np.floor(xy[:, 0] / self.cell_size + 0.5).astype(np.int64) + j_r
        i = np.floor(xy[:, 1] / self.cell_size + 0.5).astype(np.int64) + i_r
        return np.stack([i, j], axis=1)


S = CELL_SIZE
LAYOUTS = {
    # U-shaped corridor: the goal lies behind a wall, first move away from it.
    "maze": Layout("maze", ("11111", "1r001", "11101", "10001", "11111"), goal=(0.0, 2 * S)),
    # The block blocks the corridor to the goal: push it sideways, not forward.
    "push": Layout("push", ("11111", "10r11", "10B01", "11011", "11111"),
                   goal=(0.0, 2.375 * S), block_axes="xy"),
    # A chasm between robot and goal: push the block in to make a bridge.
    "fall": Layout("fall", ("1111", "1r01", "10B1", "1CC1", "1001", "1111"),
                   goal=(0.0, 3.375 * S), block_axes="yz", elevated=True),
}

