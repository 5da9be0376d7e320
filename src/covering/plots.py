"""Figures from arrays: Pinball maps with visited states, a function over the map, and a shaded
termination set, as in Figure 4 of Jinnai et al. (ICLR 2020) on Konidaris & Barto's (2009)
Pinball.

The paper's conventions (specs/pinball.md, "Drawing"): y up, obstacles filled black, visited
states as small blue dots, the start a purple disc, the goal a red cross, termination sets
shaded. Figures are `matplotlib.figure.Figure` objects rendered by Agg, so nothing here needs a
display or touches pyplot's global state; results are plotted from saved arrays, never inside
a training loop (style rule 10). This module imports nothing from training code.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle
from matplotlib.patches import Polygon as PolygonPatch

from covering.envs.pinball.config import PinballConfig, load_config

START_COLOUR = "purple"
GOAL_COLOUR = "red"
VISIT_COLOUR = "tab:blue"
TERMINATION_COLOUR = "tab:orange"

ConfigLike = str | Path | PinballConfig
StateFunction = Callable[[np.ndarray], np.ndarray]


def pinball_axes(config: ConfigLike = "pinball_medium_gp1", ax: Axes | None = None,
                 size: float = 4.0, start: bool = True, goal: bool = True
                 ) -> tuple[Figure, Axes]:
    """The map on `ax` (a new square figure when None): unit square, y up, obstacles black."""
    config = load_config(config)
    if ax is None:
        fig = Figure(figsize=(size, size))
        ax = fig.add_subplot()
    fig = ax.figure
    for polygon in config.polygons:
        ax.add_patch(PolygonPatch(polygon, closed=True, facecolor="black", edgecolor="black",
                                  linewidth=0.5, zorder=3))
    if start:
        x, y = config.starts[0]
        ax.add_patch(Circle((x, y), config.ball_radius, color=START_COLOUR, zorder=5))
    if goal:
        tx, ty, tr = config.target
        ax.add_line(Line2D([tx], [ty], marker="x", markersize=10, markeredgewidth=2.5,
                           color=GOAL_COLOUR, zorder=6))
        ax.add_patch(Circle((tx, ty), tr, fill=False, edgecolor=GOAL_COLOUR, linewidth=0.8,
                            linestyle=":", zorder=6))
    ax.set_xlim(0.0, 1.0)
    ax.set_ylim(0.0, 1.0)  # y up, as the paper draws it
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    return fig, ax


def map_states(resolution: int = 100, velocity: Sequence[float] = (0.0, 0.0)) -> np.ndarray:
    """(resolution^2, 4) states at the centres of a resolution x resolution grid over the unit
    square, with the given velocity; row-major with y increasing (row i is y = (i + 0.5) / res).
    """
    coords = (np.arange(resolution) + 0.5) / resolution
    xs, ys = np.meshgrid(coords, coords)
    states = np.zeros((resolution * resolution, 4), dtype=np.float64)
    states[:, 0] = xs.ravel()
    states[:, 1] = ys.ravel()
    states[:, 2:] = np.asarray(velocity, dtype=np.float64)
    return states


def plot_visitation(states, config: ConfigLike = "pinball_medium_gp1", ax: Axes | None = None,
                    max_points: int | None = 50_000, seed: int = 0, dot_size: float = 1.0,
                    colour: str = VISIT_COLOUR) -> tuple[Figure, Axes]:
    """Scatter of visited (x, y) over the map.

    `states` is one array (..., >= 2) or a sequence of trajectories (T_i, >= 2); only x and y
    are drawn. At most `max_points` of them, chosen uniformly with `seed`, keep files small.
    """
    if isinstance(states, np.ndarray):
        points = states.reshape(-1, states.shape[-1])[:, :2]
    else:
        points = np.concatenate([np.asarray(s).reshape(-1, np.shape(s)[-1])[:, :2]
                                 for s in states]) if len(states) else np.zeros((0, 2))
    if max_points is not None and len(points) > max_points:
        keep = np.random.default_rng(seed).choice(len(points), size=max_points, replace=False)
        points = points[np.sort(keep)]
    fig, ax = pinball_axes(config, ax)
    ax.scatter(points[:, 0], points[:, 1], s=dot_size, c=colour, linewidths=0, zorder=2)
    return fig, ax


def _values_on_map(values, config: PinballConfig, resolution: int,
                   velocity: Sequence[float]) -> np.ndarray:
    """(res, res) values, row 0 at y = 0, NaN at centres inside an obstacle."""
    states = map_states(resolution, velocity)
    if callable(values):
        grid = np.asarray(values(states), dtype=np.float64).reshape(resolution, resolution)
    else:
        grid = np.array(values, dtype=np.float64)
        if grid.shape != (resolution, resolution):
            raise ValueError(f"values must be ({resolution}, {resolution}) (row 0 at y = 0) or "
                             f"a function of (n, 4) states, got shape {grid.shape}")
    blocked = config.inside_obstacle(states).reshape(resolution, resolution)
    grid[blocked] = np.nan
    return grid


def plot_function(values: StateFunction | np.ndarray,
                  config: ConfigLike = "pinball_medium_gp1", ax: Axes | None = None,
                  resolution: int = 100, velocity: Sequence[float] = (0.0, 0.0),
                  cmap: str = "viridis", colorbar: bool = True) -> tuple[Figure, Axes]:
    """A scalar function over the map at a fixed velocity (zero: the eigenfunction plots).

    `values` is a function of (n, 4) float64 states returning (n,) numbers, evaluated at the
    centres of `map_states(resolution, velocity)`, or that (res, res) grid already computed.
    Centres inside obstacles are left blank under the black obstacles.
    """
    config = load_config(config)
    grid = _values_on_map(values, config, resolution, velocity)
    fig, ax = pinball_axes(config, ax)
    image = ax.imshow(np.ma.masked_invalid(grid), origin="lower", extent=(0, 1, 0, 1),
                      cmap=cmap, interpolation="nearest", zorder=1)
    if colorbar:
        fig.colorbar(image, ax=ax, fraction=0.046, pad=0.04)
    return fig, ax


def plot_termination_set(in_set: StateFunction | np.ndarray,
                         config: ConfigLike = "pinball_medium_gp1", ax: Axes | None = None,
                         resolution: int = 100, velocity: Sequence[float] = (0.0, 0.0),
                         colour: str = TERMINATION_COLOUR, alpha: float = 0.5
                         ) -> tuple[Figure, Axes]:
    """Shade where `in_set` holds: a function of (n, 4) states returning (n,) booleans, or a
    (res, res) boolean grid (row 0 at y = 0). Draws over whatever `ax` already shows, so it
    can follow `plot_visitation` or `plot_function` on the same axes."""
    config = load_config(config)
    grid = _values_on_map(in_set, config, resolution, velocity)
    shaded = np.ma.masked_where(~(np.nan_to_num(grid) > 0.5), np.ones_like(grid))
    fig, ax = pinball_axes(config, ax)
    ax.imshow(shaded, origin="lower", extent=(0, 1, 0, 1), cmap=ListedColormap([colour]),
              alpha=alpha, vmin=0, vmax=1, interpolation="nearest", zorder=2.5)
    return fig, ax


def save_figure(fig: Figure, path: str | Path, dpi: int = 150) -> Path:
    """Write `fig` (format from the suffix), creating the folder; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    return path


SKILL_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def plot_skill_walks(walks: np.ndarray, labels: np.ndarray, draw_map, ax: Axes,
                     max_per_skill: int = 5) -> None:
    """Walks of DIAYN's skills, (walks, steps + 1, >= 2) positions (NaN after an end), one
    colour per skill (`labels`), over a map that `draw_map(ax)` draws."""
    draw_map(ax)
    for z in np.unique(labels):
        for i, walk in enumerate(walks[labels == z][:max_per_skill]):
            ax.plot(walk[:, 0], walk[:, 1], color=SKILL_COLOURS[int(z) % len(SKILL_COLOURS)],
                    linewidth=0.6, alpha=0.8, zorder=4, label=f"skill {z + 1}" if i == 0 else None)
    ax.legend(fontsize=7, loc="lower right")
