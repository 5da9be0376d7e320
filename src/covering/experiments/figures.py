"""Figure 4a-d of the paper, from the files of one `pinball` dco run (never from a live run).

    a: states visited by 10 random walks without options;
    b: the first option's termination set (shaded) and its runs from the start: 20 tries with
       5% random actions, drawn thin, one of them drawn bold, with the share that reached it;
    c: states visited by 5 walks without options and 5 with the first option, with the shares
       of walks that came within 0.15 of the goal;
    d: the same as b for each later option;
and, per option, the learned f over (x, y) at zero velocity.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from covering.envs.pinball.config import load_config
from covering.io import CheckpointError


def _load(run_dir: Path, name: str) -> np.ndarray:
    path = run_dir / "figure4" / f"{name}.npy"
    if not path.is_file():
        raise CheckpointError(f"{path} is missing: Figure 4 needs a dco run of the pinball task")
    return np.load(path, allow_pickle=False)


def figure4(run_dir: str | Path, out_dir: str | Path) -> list[Path]:
    """Write figure4.png (a-d) and figure4_f.png (f of each option) for one run."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from covering.io import read_json
    from covering.plots import (
        plot_function,
        plot_termination_set,
        plot_visitation,
        save_figure,
    )
    from covering.saved_options import load_options

    run_dir, out_dir = Path(run_dir), Path(out_dir)
    env = read_json(run_dir / "config.json")["config"]["env"]
    options = load_options(run_dir / "options", env=load_config(env).name)
    summary = read_json(run_dir / "summary.json")["metrics"]
    n = len(options)
    fig = Figure(figsize=(3.2 * (2 + n), 3.4))
    axes = fig.subplots(1, 2 + n)
    plot_visitation(_load(run_dir, "walks_without_options"), env, axes[0])
    axes[0].set_title(f"(a) 10 walks, no options\ncoverage "
                      f"{summary['coverage_without_options']:.2f}", fontsize=9)
    plot_visitation(_load(run_dir, "walks_with_first_option"), env, axes[2])
    near = ""
    if "near_goal_with_5" in summary:
        near = (f"; near the goal {summary['near_goal_without_5']:.0%} -> "
                f"{summary['near_goal_with_5']:.0%}")
    axes[2].set_title(f"(c) 5 walks + 5 with option 1\ncoverage "
                      f"{summary['coverage_with_first_option']:.2f}{near}", fontsize=9)
    panels = [axes[1], *axes[3:]]
    for i, (option, ax) in enumerate(zip(options, panels, strict=True)):
        plot_termination_set(lambda s, o=option: o.termination(s), env, ax)
        tries, reached = _load(run_dir, f"option_{i}_tries"), _load(run_dir, f"option_{i}_reached")
        for path in tries:
            ax.plot(path[:, 0], path[:, 1], color="tab:blue", linewidth=0.5, alpha=0.35,
                    zorder=3)
        example = tries[int(np.argmax(reached))]   # the first run that arrived, else the first
        ax.plot(example[:, 0], example[:, 1], color="tab:blue", linewidth=1.6, zorder=4)
        share = termination_share(option, load_config(env))
        ax.set_title(f"({'b' if i == 0 else 'd'}) option {i + 1}: termination set "
                     f"({share:.0%} of the map)\n{len(tries)} runs from the start, "
                     f"{reached.mean():.0%} reached it", fontsize=9)
    fig.tight_layout()
    paths = [save_figure(fig, out_dir / "figure4.png")]
    fig = Figure(figsize=(3.6 * n, 3.2))
    axes = np.atleast_1d(fig.subplots(1, n))
    for i, (option, ax) in enumerate(zip(options, axes, strict=True)):
        plot_function(_option_f(run_dir, i), env, ax)
        ax.set_title(f"f of option {i + 1} at zero velocity\n(threshold "
                     f"{option.threshold:.3f})", fontsize=9)
    fig.tight_layout()
    paths.append(save_figure(fig, out_dir / "figure4_f.png"))
    return paths


def termination_share(option, config, resolution: int = 100) -> float:
    """Fraction of the free (x, y) map, at zero velocity, inside the option's termination set."""
    from covering.plots import map_states

    states = map_states(resolution)
    free = ~config.inside_obstacle(states)
    return float(option.termination(states[free]).mean())


def _option_f(run_dir: Path, i: int):
    from covering.eigenfunction import Eigenfunction

    return Eigenfunction.load(run_dir / "options" / f"option-{i}")


def skill_walks_figure(run_dir: str | Path, out_dir: str | Path, draw_map,
                       name: str = "diayn_skills.png") -> list[Path]:
    """Where each of DIAYN's skills goes: the walks one diayn run saved (skills/walks.npy),
    over the map `draw_map(ax)` draws, titled with the held-out discriminator accuracy."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from covering.io import read_json
    from covering.plots import plot_skill_walks, save_figure

    run_dir = Path(run_dir)
    walks = np.load(run_dir / "skills" / "walks.npy", allow_pickle=False)
    labels = np.load(run_dir / "skills" / "labels.npy", allow_pickle=False)
    summary = read_json(run_dir / "summary.json")
    fig = Figure(figsize=(4.2, 4.4))
    ax = fig.add_subplot()
    plot_skill_walks(walks, labels, draw_map, ax)
    accuracy = summary["metrics"].get("diayn_accuracy")
    ax.set_title(f"DIAYN skills, seed {summary['seed']}\nheld-out discriminator accuracy "
                 f"{accuracy:.2f}" if accuracy is not None else "DIAYN skills", fontsize=9)
    return [save_figure(fig, Path(out_dir) / name)]


def first_skill_run(root, keep=None) -> Path | None:
    """The lowest seed's run that saved DIAYN skill walks, among the runs `keep(run_dir)`
    holds true for (all by default), or None."""
    from covering.experiments.report import load_results

    runs = sorted((r for r in load_results(root).runs
                   if (r["dir"] / "skills" / "walks.npy").is_file()
                   and (keep is None or keep(r["dir"]))), key=lambda r: r["seed"])
    return runs[0]["dir"] if runs else None
