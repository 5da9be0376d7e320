"""Pinball configuration files: parsing, validation and the obstacle geometry the kernel reads.

The format is the one of Konidaris & Barto (2009), "Skill discovery in continuous reinforcement
learning domains using skill chaining", as read by rlpy's Pinball (specs/pinball.md,
"Configuration files"): one directive per line, tokens split on whitespace, unknown first tokens
ignored, coordinates in the unit square.

    ball R                      ball radius
    target X Y R                goal circle
    start X1 Y1 [X2 Y2 ...]     start positions (the first one is the reset state)
    polygon X1 Y1 ... Xn Yn     an obstacle, closing edge implicit, any orientation

Walls are not implicit: a file lists them as polygons. A polygon listed twice is kept twice
(pinball_medium*.cfg do this, and the duplicate changes the physics: see physics.py).

Where rlpy silently accepts a broken file (odd coordinate counts are truncated by `zip`, a
missing target gets a default), this parser refuses it with a one-line `PinballConfigError`
naming the line, so a typo cannot quietly change the domain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import NamedTuple

import numpy as np

DIRECTIVES = ("ball", "target", "start", "polygon")


class PinballConfigError(ValueError):
    """A Pinball configuration that cannot be used; the message names the line and the fix."""


class Geometry(NamedTuple):
    """Everything the physics kernel reads, in the order `physics.step_ball` takes it."""

    radius: float
    """Ball radius; also the step length scale (position += v * radius / 20)."""
    target_x: float
    target_y: float
    target_r: float
    boxes: np.ndarray
    """(n_obstacles, 4) float64: min_x, max_x, min_y, max_y of each polygon."""
    edges: np.ndarray
    """(n_edges, 4) float64: x0, y0, x1, y1 of every edge (closing edges included), grouped by
    polygon in file order."""
    edge_boxes: np.ndarray
    """(n_edges, 4) float64: min_x, max_x, min_y, max_y of each edge."""
    offsets: np.ndarray
    """(n_obstacles + 1,) int64: obstacle p owns edges[offsets[p]:offsets[p + 1]]."""


@dataclass(frozen=True, eq=False)
class PinballConfig:
    """A parsed, validated Pinball configuration."""

    name: str
    """File stem (e.g. 'pinball_medium_gp1') or the name given to `parse_config`."""
    ball_radius: float
    """Radius of the ball."""
    target: tuple[float, float, float]
    """Goal circle (x, y, radius); the episode ends when the ball's centre is strictly inside."""
    starts: tuple[tuple[float, float], ...]
    """Start positions, in file order; `reset` uses the first one with zero velocity."""
    polygons: tuple[np.ndarray, ...]
    """One (n, 2) float64 array of vertices per obstacle, duplicates kept, in file order."""
    source: str = "<string>"
    """Where the text came from (a path or '<string>'), for messages."""

    @property
    def start_state(self) -> np.ndarray:
        """(x, y, 0, 0) at the first start: the reset state."""
        x, y = self.starts[0]
        return np.array([x, y, 0.0, 0.0], dtype=np.float64)

    @cached_property
    def geometry(self) -> Geometry:
        boxes = np.array([(p[:, 0].min(), p[:, 0].max(), p[:, 1].min(), p[:, 1].max())
                          for p in self.polygons], dtype=np.float64).reshape(-1, 4)
        edges = np.concatenate([np.hstack([p, np.roll(p, -1, axis=0)]) for p in self.polygons])
        edge_boxes = np.stack([np.minimum(edges[:, 0], edges[:, 2]),
                               np.maximum(edges[:, 0], edges[:, 2]),
                               np.minimum(edges[:, 1], edges[:, 3]),
                               np.maximum(edges[:, 1], edges[:, 3])], axis=1)
        offsets = np.concatenate([[0], np.cumsum([len(p) for p in self.polygons])])
        tx, ty, tr = self.target
        return Geometry(float(self.ball_radius), float(tx), float(ty), float(tr), boxes,
                        np.ascontiguousarray(edges), np.ascontiguousarray(edge_boxes),
                        offsets.astype(np.int64))

    def inside_obstacle(self, points: np.ndarray) -> np.ndarray:
        """(n,) bool: whether each (x, y) centre in `points` (n, >=2) lies inside a polygon."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, np.shape(points)[-1])
        inside = np.zeros(len(points), dtype=bool)
        for polygon in self.polygons:
            inside |= points_in_polygon(points[:, :2], polygon)
        return inside


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(n,) bool by the even-odd rule, so non-convex and either-orientation polygons work."""
    x = points[:, 0:1]
    y = points[:, 1:2]
    xi, yi = polygon[:, 0], polygon[:, 1]
    xj, yj = np.roll(xi, 1), np.roll(yi, 1)
    straddles = (yi > y) != (yj > y)
    # Horizontal edges never straddle, so their 0/0 is masked out; silence the warning only.
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = (xj - xi) * (y - yi) / (yj - yi) + xi
    return np.count_nonzero(straddles & (x < x_cross), axis=1) % 2 == 1


def bundled_configs() -> list[str]:
    """Names of the configurations shipped with the package (without the .cfg suffix)."""
    folder = resources.files("covering.envs.pinball") / "configs"
    return sorted(p.name[:-4] for p in folder.iterdir() if p.name.endswith(".cfg"))


def load_config(name_or_path: str | Path | PinballConfig) -> PinballConfig:
    """A bundled configuration by name ('pinball_medium_gp1'), or any .cfg file by path."""
    if isinstance(name_or_path, PinballConfig):
        return name_or_path
    path = Path(name_or_path)
    name = str(name_or_path).removesuffix(".cfg")
    bundled = resources.files("covering.envs.pinball") / "configs" / f"{name}.cfg"
    plain_name = len(path.parts) == 1
    # A bare name means a bundled file, so a stray local file cannot shadow it.
    if plain_name and bundled.is_file() and not (path.suffix == ".cfg" and path.is_file()):
        return parse_config(bundled.read_text(), name=name, source=f"{name}.cfg")
    if path.is_file():
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as err:
            raise PinballConfigError(f"cannot read Pinball config {str(path)!r}: {err}") from None
        return parse_config(text, name=path.stem, source=str(path))
    if not plain_name or path.suffix == ".cfg":
        raise PinballConfigError(f"Pinball config {str(path)!r} does not exist: check the path")
    raise PinballConfigError(f"no Pinball config named {name!r}: give a path to a .cfg file or "
                             f"one of {', '.join(bundled_configs())}")


def parse_config(text: str, *, name: str = "config", source: str | None = None) -> PinballConfig:
    """Parse configuration text; raises PinballConfigError (one line, naming the line)."""
    where = source or name

    def fail(lineno: int | None, problem: str) -> PinballConfigError:
        at = f"{where}, line {lineno}" if lineno is not None else where
        return PinballConfigError(f"{at}: {problem}")

    seen: dict[str, int] = {}
    ball: float | None = None
    target: tuple[float, float, float] | None = None
    starts: list[tuple[float, float]] = []
    polygons: list[np.ndarray] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        tokens = line.split()
        if not tokens:
            continue
        head = tokens[0]
        if head not in DIRECTIVES:
            # Unknown first tokens are ignored (the format's rule), but a near miss such as
            # 'Polygon' or 'polygon(0.1,' would silently drop an obstacle, so refuse it.
            near = [d for d in DIRECTIVES if head.lower().startswith(d)]
            if near:
                raise fail(lineno, f"unknown directive {head!r}: write '{near[0]}' followed by "
                                   "numbers separated by spaces")
            continue
        if head != "polygon" and head in seen:
            raise fail(lineno, f"second '{head}' line (the first is line {seen[head]}): keep one")
        seen.setdefault(head, lineno)
        values = []
        for token in tokens[1:]:
            try:
                value = float(token)
            except ValueError:
                raise fail(lineno, f"non-numeric token {token!r} in '{head}': write plain "
                                   "numbers separated by spaces") from None
            if not math.isfinite(value):
                raise fail(lineno, f"non-finite number {token!r} in '{head}'")
            values.append(value)
        if head == "ball":
            if len(values) != 1 or not 0.0 < values[0] < 0.5:
                raise fail(lineno, "'ball' takes one radius R with 0 < R < 0.5")
            ball = values[0]
        elif head == "target":
            if len(values) != 3 or values[2] <= 0.0:
                raise fail(lineno, "'target' takes X Y R with R > 0")
            if not (0.0 <= values[0] <= 1.0 and 0.0 <= values[1] <= 1.0):
                raise fail(lineno, f"target centre ({values[0]}, {values[1]}) is outside the "
                                   "unit square")
            target = (values[0], values[1], values[2])
        else:
            if len(values) % 2:
                raise fail(lineno, f"'{head}' has an odd number of coordinates ({len(values)}): "
                                   "give x y pairs")
            pairs = list(zip(values[0::2], values[1::2], strict=True))
            if head == "start":
                if not pairs:
                    raise fail(lineno, "'start' needs at least one x y pair")
                starts = pairs
            elif len(pairs) < 3:
                raise fail(lineno, f"polygon has {len(pairs)} vertices: give at least 3")
            else:
                polygons.append(np.array(pairs, dtype=np.float64))
    for head, missing in (("ball", ball is None), ("target", target is None),
                          ("start", not starts)):
        if missing:
            usage = {"ball": "ball R", "target": "target X Y R", "start": "start X Y"}[head]
            raise fail(None, f"no '{head}' line: add one such as '{usage}'")
    if not polygons:
        raise fail(None, "no 'polygon' line: the arena walls are not implicit, list them")
    config = PinballConfig(name=name, ball_radius=float(ball), target=target,
                           starts=tuple(starts), polygons=tuple(polygons), source=where)
    inside = config.inside_obstacle(np.array(starts))
    for (x, y), blocked in zip(starts, inside, strict=True):
        if not (0.0 <= x <= 1.0 and 0.0 <= y <= 1.0):
            raise fail(seen["start"], f"start ({x}, {y}) is outside the unit square")
        if blocked:
            raise fail(seen["start"], f"start ({x}, {y}) is inside an obstacle")
    return config
