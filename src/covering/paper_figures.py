"""The paper's two explanatory figures, on a grid map (`covering paper-figures`).

- Figure 1: how far each state lies from one state, by the Fiedler vector, |f(s) - f(s0)|,
  against the Euclidean distance: the Fiedler vector measures distance along the walk, so the
  rooms of fourroom come out as steps.
- Figure 2: a deep covering option against a point option (a covering option, Jinnai et al.
  2019). The deep covering option terminates where the learned f is below its k-th
  percentile and initiates everywhere else; the point option initiates in one state and
  terminates in one, the two ends of the exact Fiedler vector.

Both are drawn from exact linear algebra (`covering.spectral`) and, for Figure 2's deep
covering option, one run of the eigenfunction learner on the map (seeded).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def on_map(grid, values: np.ndarray) -> np.ndarray:
    """A per-cell array as an image of the map, walls NaN."""
    image = np.full(grid.walls.shape, np.nan)
    image[grid.cells[:, 0], grid.cells[:, 1]] = values
    return image


def fiedler_distance(grid, source: int) -> tuple[np.ndarray, np.ndarray]:
    """Per cell: |f(s) - f(source)| for the exact Fiedler vector f, and the Euclidean distance
    from `source` in cells."""
    from covering.spectral import fiedler_of_map

    f = fiedler_of_map(grid).vector
    euclidean = np.linalg.norm(grid.cells - grid.cells[source], axis=1)
    return np.abs(f - f[source]), euclidean


def figure1(grid, path: Path, source: int | None = None) -> Path:
    """Figure 1: distance from `source` (the map's start) by the Fiedler vector and by
    Euclidean distance, side by side."""
    from matplotlib.figure import Figure

    from covering.plots import save_figure

    source = grid.starts[0] if source is None else source
    by_f, euclidean = fiedler_distance(grid, source)
    fig = Figure(figsize=(8, 3.8))
    for ax, values, title in zip(fig.subplots(1, 2), (by_f, euclidean),
                                 ("|f(s) - f(s0)|, f the Fiedler vector",
                                  "Euclidean distance from s0"), strict=True):
        shown = ax.imshow(on_map(grid, values), cmap="viridis")
        r, c = grid.cells[source]
        ax.plot(c, r, marker="*", color="white", markersize=12, markeredgecolor="black")
        ax.set_title(title, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
        fig.colorbar(shown, ax=ax, shrink=0.8)
    fig.suptitle(f"Distance from s0 (star) in {grid.name}")
    return save_figure(fig, path)


def option_sets(grid, k: float, seed: int, eigen=None) -> dict:
    """Figure 2's sets, per cell: a deep covering option's initiation and termination sets
    (the learned f, oriented away from the start, below its k-th percentile), and a point
    option's (its source and target, the two ends of the exact Fiedler vector)."""
    from covering.config import EigenConfig
    from covering.eigenfunction import train_eigenfunction
    from covering.envs.grid import cell_observations
    from covering.options import needs_flip, percentile_threshold
    from covering.sampling import sample_grid_transitions
    from covering.spectral import fiedler_of_map

    rng = np.random.default_rng(seed)
    data = sample_grid_transitions(grid, 20 * 500, 500, rng, obs_kind="xy")
    f_net, _ = train_eigenfunction(data, eigen or EigenConfig(), seed=int(rng.integers(2**31)))
    f = f_net(cell_observations(grid, "xy"))
    if needs_flip(f, f[list(grid.starts)]):
        f = -f
    termination = f < percentile_threshold(f, k)
    exact = fiedler_of_map(grid).vector
    source, target = int(np.argmin(exact)), int(np.argmax(exact))
    return {"dco_initiation": ~termination, "dco_termination": termination,
            "point_source": source, "point_target": target}


def figure2(grid, path: Path, *, k: float = 10.0, seed: int = 0, eigen=None) -> Path:
    """Figure 2: a deep covering option's initiation and termination sets beside a point
    option's."""
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    from covering.plots import save_figure

    sets = option_sets(grid, k, seed, eigen)
    colours = ListedColormap(["#dddddd", "#4c72b0", "#dd8452"])   # neither, initiation, term.
    dco = np.where(sets["dco_termination"], 2, 1)
    point = np.zeros(grid.n_states)
    point[sets["point_source"]], point[sets["point_target"]] = 1, 2
    fig = Figure(figsize=(8, 4.2))
    for ax, values, title in zip(
            fig.subplots(1, 2), (dco, point),
            (f"deep covering option\n(termination: f below its {k:g}th percentile)",
             "point option\n(the two ends of the Fiedler vector)"), strict=True):
        ax.imshow(on_map(grid, values), cmap=colours, vmin=0, vmax=2)
        ax.set_title(title, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.legend(handles=[Patch(color=c, label=label) for c, label in zip(
        colours.colors, ("neither", "initiation set", "termination set"), strict=True)],
        loc="lower center", ncol=3, fontsize=8)
    fig.suptitle(f"Initiation and termination sets in {grid.name}")
    return save_figure(fig, path)
