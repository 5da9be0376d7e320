"""Grid maps: parsing text maps into free cells and a deterministic move table.

A map is a rectangle of characters, one line per row:

    'X', 'w', '#'   wall
    ' ', '-'        free
    'a', 'S'        start (free)
    'g', 'G'        goal (free)

Four moves (up, right, down, left); a move into a wall or off the map stays in place. This is
the state graph whose Laplacian the method approximates (see specs/algorithm.md, "Ground truth
for a grid world").
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

WALL_CHARS = frozenset("Xw#")
FREE_CHARS = frozenset(" -")
START_CHARS = frozenset("aS")
GOAL_CHARS = frozenset("gG")
KNOWN_CHARS = WALL_CHARS | FREE_CHARS | START_CHARS | GOAL_CHARS

# (d_row, d_col) for actions 0..3: up, right, down, left.
MOVES = np.array([(-1, 0), (0, 1), (1, 0), (0, -1)], dtype=np.int64)
ACTION_NAMES = ("up", "right", "down", "left")


class MapError(ValueError):
    """A grid map that cannot be used; the message says what is wrong and how to fix it."""


@dataclass(frozen=True, eq=False)
class GridMap:
    """A parsed grid map. Free cells are indexed 0..n-1 in reading order (row, then column)."""

    name: str
    walls: np.ndarray
    """(height, width) bool, True where the map has a wall."""
    cells: np.ndarray
    """(n, 2) int64: (row, col) of each free cell, in reading order."""
    next_cell: np.ndarray
    """(n, 4) int64: the free-cell index reached by each action (itself when blocked)."""
    starts: tuple[int, ...]
    """Indices of the cells marked 'a' or 'S'; the first free cell when the map marks none."""
    goals: tuple[int, ...]
    """Indices of the cells marked 'g' or 'G' (may be empty)."""

    @property
    def height(self) -> int:
        return int(self.walls.shape[0])

    @property
    def width(self) -> int:
        return int(self.walls.shape[1])

    @property
    def n_states(self) -> int:
        return int(self.cells.shape[0])

    def index_of(self, row: int, col: int) -> int:
        """Free-cell index of (row, col); raises MapError for a wall or off-map cell."""
        lookup = self.index_grid
        if not (0 <= row < self.height and 0 <= col < self.width) or lookup[row, col] < 0:
            raise MapError(f"cell ({row}, {col}) is not a free cell of map {self.name!r}")
        return int(lookup[row, col])

    @property
    def index_grid(self) -> np.ndarray:
        """(height, width) int64: the free-cell index at each position, -1 on walls."""
        grid = np.full(self.walls.shape, -1, dtype=np.int64)
        grid[self.cells[:, 0], self.cells[:, 1]] = np.arange(self.n_states)
        return grid

    def adjacency(self) -> np.ndarray:
        """(n, n) symmetric 0/1 adjacency of 4-neighbouring free cells (no self loops)."""
        n = self.n_states
        adj = np.zeros((n, n), dtype=np.float64)
        src = np.repeat(np.arange(n), 4)
        dst = self.next_cell.reshape(-1)
        moved = src != dst
        adj[src[moved], dst[moved]] = 1.0
        return adj

    def to_text(self) -> str:
        """The map as text, with 'X' walls, ' ' free, 'S' starts and 'G' goals."""
        chars = np.where(self.walls, "X", " ").astype("<U1")
        for i in self.goals:
            chars[tuple(self.cells[i])] = "G"
        for i in self.starts:
            chars[tuple(self.cells[i])] = "S"
        return "\n".join("".join(row) for row in chars) + "\n"


def bundled_maps() -> list[str]:
    """Names of the maps shipped with the package (without the .txt suffix)."""
    folder = resources.files("covering.envs") / "maps"
    return sorted(p.name[:-4] for p in folder.iterdir() if p.name.endswith(".txt"))


def load_map(name_or_path: str | Path, *, on_disconnected: str = "error") -> GridMap:
    """Load a bundled map by name (e.g. 'fourroom', 'GridRoom-16') or a map file by path."""
    path = Path(name_or_path)
    name = str(name_or_path).removesuffix(".txt")
    bundled = resources.files("covering.envs") / "maps" / f"{name}.txt"
    plain_name = len(path.parts) == 1
    # A bare name means a bundled map, so a stray local file cannot shadow it.
    if plain_name and bundled.is_file() and not (path.suffix == ".txt" and path.is_file()):
        return parse_map(bundled.read_text(), name=name, on_disconnected=on_disconnected)
    if path.is_file():
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as err:
            raise MapError(f"cannot read map file {str(path)!r}: {err}") from None
        return parse_map(text, name=path.stem, on_disconnected=on_disconnected)
    if path.is_dir():
        raise MapError(f"{str(path)!r} is a directory: give the path of a map file")
    if not plain_name or path.suffix == ".txt":
        raise MapError(f"map file {str(path)!r} does not exist: check the path")
    raise MapError(
        f"no map named {name!r}: give a path to a map file or one of {', '.join(bundled_maps())}"
    )


def parse_map(text: str, *, name: str = "map", on_disconnected: str = "error") -> GridMap:
    """Parse map text. Raises MapError on unknown characters, ragged rows or no free cell.

    `on_disconnected` says what to do when the free cells form several regions: "error"
    (default) refuses the map, "warn" keeps the region holding the start and warns.
    """
    if on_disconnected not in ("error", "warn"):
        raise MapError(f"on_disconnected must be 'error' or 'warn', got {on_disconnected!r}")
    lines = [line.rstrip("\r\n") for line in text.split("\n")]
    while lines and lines[-1] == "":
        lines.pop()
    if not lines:
        raise MapError(f"map {name!r} is empty: write one line of characters per row")
    width = len(lines[0])
    for r, line in enumerate(lines):
        if len(line) != width:
            raise MapError(
                f"map {name!r} is ragged: line {r + 1} has {len(line)} characters, line 1 has "
                f"{width}; pad every row to the same width"
            )
        for c, ch in enumerate(line):
            if ch not in KNOWN_CHARS:
                raise MapError(
                    f"map {name!r} has unknown character {ch!r} at line {r + 1}, column {c + 1}; "
                    "use 'X'/'w'/'#' wall, ' '/'-' free, 'a'/'S' start, 'g'/'G' goal"
                )
    chars = np.array([list(line) for line in lines], dtype="<U1")
    walls = np.isin(chars, list(WALL_CHARS))
    if walls.all():
        raise MapError(f"map {name!r} has no free cell: mark at least one cell ' ' or '-'")

    keep = ~walls
    starts_mask = np.isin(chars, list(START_CHARS))
    region = _region_of(keep, _first_true(starts_mask if starts_mask.any() else keep))
    if (keep & ~region).any():
        n_regions = _count_regions(keep)
        msg = (
            f"map {name!r} has {n_regions} disconnected free regions; every cell must be "
            "reachable"
        )
        if on_disconnected == "error":
            raise MapError(msg + " (wall off the extra regions, or pass on_disconnected='warn')")
        warnings.warn(msg + f"; keeping the {int(region.sum())} cells connected to the start",
                      stacklevel=2)
        walls = walls | (keep & ~region)

    index = np.full(walls.shape, -1, dtype=np.int64)
    rows, cols = np.nonzero(~walls)
    index[rows, cols] = np.arange(rows.size)
    cells = np.stack([rows, cols], axis=1).astype(np.int64)
    next_cell = np.empty((rows.size, 4), dtype=np.int64)
    for a, (dr, dc) in enumerate(MOVES):
        nr, nc = rows + dr, cols + dc
        inside = (nr >= 0) & (nr < walls.shape[0]) & (nc >= 0) & (nc < walls.shape[1])
        target = np.full(rows.size, -1, dtype=np.int64)
        target[inside] = index[nr[inside], nc[inside]]
        next_cell[:, a] = np.where(target >= 0, target, np.arange(rows.size))

    def marked(mask: np.ndarray) -> tuple[int, ...]:
        return tuple(int(index[r, c]) for r, c in zip(*np.nonzero(mask & ~walls), strict=True))

    starts = marked(starts_mask) or (0,)
    return GridMap(name=name, walls=walls, cells=cells, next_cell=next_cell, starts=starts,
                   goals=marked(np.isin(chars, list(GOAL_CHARS))))


def _first_true(mask: np.ndarray) -> tuple[int, int]:
    r, c = np.argwhere(mask)[0]
    return int(r), int(c)


def _region_of(free: np.ndarray, seed: tuple[int, int]) -> np.ndarray:
    """Flood fill over 4-neighbours from `seed`."""
    region = np.zeros_like(free)
    stack = [seed]
    region[seed] = True
    while stack:
        r, c = stack.pop()
        for dr, dc in MOVES:
            nr, nc = r + dr, c + dc
            if 0 <= nr < free.shape[0] and 0 <= nc < free.shape[1] and free[nr, nc] \
                    and not region[nr, nc]:
                region[nr, nc] = True
                stack.append((nr, nc))
    return region


def _count_regions(free: np.ndarray) -> int:
    remaining = free.copy()
    count = 0
    while remaining.any():
        remaining &= ~_region_of(free, _first_true(remaining))
        count += 1
    return count
