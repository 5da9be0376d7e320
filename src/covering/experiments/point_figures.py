"""Figure 4e-g of the paper, from the files of one PointMaze dco run (never from a live run).

    e: 10 walks of the uniform random behaviour without options, with how far along the
       U-corridor they get (path distance from the start, mean over walks);
    f: 5 of those walks and 5 with option 1, the same number for each five;
    g: each option's 20 runs from the start (5% random actions), over its termination set
       (shaded, at zero heading and velocity), with the share that reached it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from covering.io import CheckpointError

WALL, CHASM, BLOCK = "0.55", "0.15", "tab:brown"


def draw_layout(layout, ax) -> None:
    """The layout's walls, chasm, block and goal on `ax`, in world coordinates."""
    from matplotlib.patches import Circle, Rectangle

    from covering.envs.point.layouts import GOAL_RADIUS

    half = layout.cell_size / 2
    for i, row in enumerate(layout.rows):
        for j, cell in enumerate(row):
            colour = {"1": WALL, "C": CHASM, "B": BLOCK}.get(cell)
            if colour is not None:
                x, y = layout.centre(i, j)
                ax.add_patch(Rectangle((x - half, y - half), layout.cell_size,
                                       layout.cell_size, color=colour, zorder=2.5))
    ax.add_patch(Circle(layout.goal, GOAL_RADIUS, color="tab:green", alpha=0.25, zorder=2.6))
    ax.plot(0, 0, marker="o", color="black", markersize=4, zorder=5)
    (x0, y0) = layout.centre(0, 0)
    (x1, y1) = layout.centre(*(n - 1 for n in layout.shape))
    ax.set_xlim(x0 - half, x1 + half)
    ax.set_ylim(y0 - half, y1 + half)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def termination_grid(option, layout, resolution: int = 120):
    """(x, y, mask) of the option's termination set over the layout at zero heading, velocity
    and time (PointMaze's observation: 7 entries, no block)."""
    half = layout.cell_size / 2
    (x0, y0) = layout.centre(0, 0)
    (x1, y1) = layout.centre(*(n - 1 for n in layout.shape))
    xs = np.linspace(x0 - half, x1 + half, resolution)
    ys = np.linspace(y0 - half, y1 + half, resolution)
    xx, yy = np.meshgrid(xs, ys)
    obs = np.zeros((xx.size, 7))
    obs[:, 0], obs[:, 1] = xx.ravel(), yy.ravel()
    return xs, ys, option.termination(obs).reshape(xx.shape)


def _load(run_dir: Path, name: str) -> np.ndarray:
    path = run_dir / "figure4" / f"{name}.npy"
    if not path.is_file():
        raise CheckpointError(f"{path} is missing: Figure 4e-g needs a dco run of the point "
                              "task")
    return np.load(path, allow_pickle=False)


def _walks(ax, walks, colour) -> None:
    for walk in walks:
        ax.plot(walk[:, 0], walk[:, 1], color=colour, linewidth=0.6, alpha=0.6, zorder=3)


def point_figure4(run_dir: str | Path, out_dir: str | Path) -> list[Path]:
    """Write figure4_point.png (e-g) for one PointMaze dco run."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from covering.envs.point.layouts import LAYOUTS
    from covering.io import read_json
    from covering.plots import save_figure
    from covering.point_discovery import point_env_name
    from covering.saved_options import load_options

    run_dir, out_dir = Path(run_dir), Path(out_dir)
    config = read_json(run_dir / "config.json")["config"]
    if config["task"] != "maze":
        raise ValueError(f"Figure 4e-g is drawn in PointMaze, and run {run_dir.name} is "
                         f"Point{config['task'].capitalize()}")
    layout = LAYOUTS["maze"]
    options = load_options(run_dir / "options", env=point_env_name("maze"))
    summary = read_json(run_dir / "summary.json")["metrics"]
    without, mixed = _load(run_dir, "walks_without_options"), _load(run_dir,
                                                                    "walks_with_first_option")
    fig = Figure(figsize=(3.0 * (2 + len(options)), 3.3))
    axes = fig.subplots(1, 2 + len(options))
    for ax in axes:
        draw_layout(layout, ax)
    _walks(axes[0], without, "tab:blue")
    axes[0].set_title(f"(e) 10 random walks\nalong the corridor: "
                      f"{summary['corridor_without_10']:.1f}", fontsize=9)
    _walks(axes[1], mixed[:5], "tab:blue")
    _walks(axes[1], mixed[5:], "tab:orange")
    axes[1].set_title(f"(f) 5 walks (blue) + 5 with option 1\nalong the corridor: "
                      f"{summary['corridor_without_5']:.1f} -> "
                      f"{summary['corridor_with_5']:.1f}", fontsize=9)
    for i, (option, ax) in enumerate(zip(options, axes[2:], strict=True)):
        xs, ys, mask = termination_grid(option, layout)
        ax.contourf(xs, ys, mask.astype(float), levels=[0.5, 1.5], colors=["tab:red"],
                    alpha=0.25, zorder=2)
        tries, reached = _load(run_dir, f"option_{i}_tries"), _load(run_dir,
                                                                    f"option_{i}_reached")
        _walks(ax, tries, "tab:red")
        ax.set_title(f"(g) option {i + 1}: 20 runs from the start\n{reached.mean():.0%} "
                     "reached its set (shaded)", fontsize=9)
    fig.tight_layout()
    return [save_figure(fig, out_dir / "figure4_point.png")]
