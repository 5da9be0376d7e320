"""The `atari` task: options discovered from pixels in one game (the paper's Section 4.3,
Figure 4h-j), one run per game and seed.

Each run discovers `options` options one after another from random play
(`covering.atari_discovery`), then runs each from the start `discovery.trajectories` times
(epsilon-greedy, until it terminates, its cap or the episode's end), beside random play for
the same numbers of steps. The summary gives per option:

    terminated_share      the runs that ended in the option's termination set
    below_median_share    of those ends, the share where random play's visitation density is
                          below its median (density over 8-pixel cells, and rooms in
                          Montezuma, from the random play option 1 was learned from)
    random_below_median   the same share for random play's ends at the same step counts
    start_distance        the mean screen distance of those ends from the start (pixels)

and `separation`: the distance between the options' termination centroids against their
spread. The figure draws the ends over the game's first frame (`atari_figure`).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from covering.config.atari import AtariRunConfig
from covering.experiments.registry import Task, register

SUMMARY_PER_OPTION = ("terminated_share", "below_median_share", "random_below_median",
                      "start_distance", "median_steps")


def atari_task(config: AtariRunConfig, seed: int, ctx) -> dict:
    """Discover the options, then see where each terminates (module docstring)."""
    from covering.atari_discovery import (
        below_median_share,
        discover_atari_options,
        option_ends,
        random_ends,
        separation,
    )
    from covering.envs.atari import first_frame
    from covering.io import save_arrays

    started = time.perf_counter()
    found, plays, stats = discover_atari_options(config, seed, log=ctx.log)
    discovery_seconds = time.perf_counter() - started
    if ctx.directory is not None:
        save_atari_options(Path(ctx.directory) / "options", found, config)
    reference = plays[0]           # random play over the primitives alone
    starts = reference.xy[np.r_[0, np.nonzero(~reference.transitions.continues)[0][:-1] + 1]]
    start = starts.mean(axis=0)
    arrays = {"frame": first_frame(config.game, seed), "play_xy": reference.xy,
              "play_room": reference.room, "start_xy": start}
    summary: dict = {"game": config.game, "frames_per_option": [p.transitions.size
                                                                for p in plays],
                     "thresholds": [d.option.threshold for d in found],
                     "f_seconds": [s["seconds"] for s in stats]}
    per_option: dict = {key: [] for key in SUMMARY_PER_OPTION}
    ended_xy = []
    rng = np.random.default_rng([seed, 13])
    for i, (discovered, play) in enumerate(zip(found, plays, strict=True)):
        f = discovered.eigenfunction(play.transitions.next_obs)   # oriented: the set is f < beta'
        summary.update({f"option{i + 1}_{k}": v for k, v in f_diagnostics(
            f, discovered.option.threshold, play, config.discovery.max_option_steps).items()})
        arrays.update({f"data_{i}_f": f.astype(np.float32), f"data_{i}_xy": play.xy,
                       f"data_{i}_t": play.t, f"data_{i}_lives": play.lives})
        ends = option_ends(config.game, discovered.option, config.discovery.trajectories, rng,
                           epsilon=config.discovery.epsilon,
                           max_steps=config.discovery.max_option_steps,
                           life_loss_ends=config.discovery.life_loss_ends,
                           field_only=config.discovery.field_only)
        walks = random_ends(config.game, ends.steps, rng,
                            life_loss_ends=config.discovery.life_loss_ends)
        inside = ends.terminated
        ended_xy.append(ends.xy[inside])
        share = below_median_share(ends.xy[inside], ends.room[inside], reference.xy,
                                   reference.room)
        values = {"terminated_share": float(inside.mean()), "below_median_share": share,
                  "random_below_median": below_median_share(walks.xy, walks.room, reference.xy,
                                                            reference.room),
                  "start_distance": (float(np.linalg.norm(ends.xy[inside] - start,
                                                          axis=1).mean())
                                     if inside.any() else None),
                  "median_steps": float(np.median(ends.steps))}
        for key, value in values.items():
            per_option[key].append(value)
            summary[f"option{i + 1}_{key}"] = value
        ctx.record(option=i + 1, **values)
        arrays.update({f"option_{i}_xy": ends.xy, f"option_{i}_room": ends.room,
                       f"option_{i}_terminated": inside, f"option_{i}_steps": ends.steps,
                       f"random_{i}_xy": walks.xy, f"random_{i}_room": walks.room})
        ctx.log(f"option {i + 1}: {int(inside.sum())} of {len(inside)} runs terminated"
                + ("" if share is None else
                   f", {share:.2f} of them where random play is below its median density"))
    summary.update(per_option)
    summary.update({f"separation_{k}": v for k, v in separation(ended_xy).items()})
    if ctx.directory is not None:
        save_arrays(Path(ctx.directory) / "figure", arrays)
    summary["discovery_seconds"] = discovery_seconds
    summary["seconds"] = time.perf_counter() - started
    return summary


def save_atari_options(directory: Path, found, config: AtariRunConfig) -> None:
    """The options as `covering.saved_options` keeps them (f and the Q-network over its trunk,
    safetensors and JSON), for the game's environment; `load_discovered(directory,
    env=atari_env_id(game))` reads them back."""
    from covering.config import to_dict
    from covering.envs.atari import atari_env_id
    from covering.saved_options import save_options

    save_options(directory, found, env=atari_env_id(config.game), basis=None,
                 policy={"learner": "trunk-dqn", "reward": config.discovery.option_reward,
                         "gamma": config.dqn.gamma, "dqn": to_dict(config.dqn)},
                 extra={"game": config.game, "field_only": config.discovery.field_only})


def f_diagnostics(f: np.ndarray, threshold: float, play, max_option_steps: int) -> dict:
    """Whether f follows the game's clock rather than the player: the rank correlation of f
    (its values over the frames of `play` after each step, oriented so that the set is f <
    `threshold`) with the episode's step, the lives left and the player's x and y; and of the
    termination set's frames, the share later in their episode than an option run may last
    (from the start such frames lie out of an option's reach)."""
    from scipy.stats import spearmanr

    in_set = f < threshold

    def rank(values) -> float | None:
        values = np.asarray(values, dtype=np.float64)
        if np.ptp(values) == 0 or np.ptp(f) == 0:
            return None
        return float(spearmanr(f, values).statistic)

    return {"f_step_correlation": rank(play.t), "f_lives_correlation": rank(play.lives),
            "f_x_correlation": rank(play.xy[:, 0]), "f_y_correlation": rank(play.xy[:, 1]),
            "set_share": float(in_set.mean()),
            "set_beyond_reach": (float(np.mean(play.t[in_set] > max_option_steps))
                                 if in_set.any() else None)}


def atari_figure(run_dirs: dict[str, Path], path: Path) -> Path:
    """Figure 4h-j: one panel per game (`run_dirs`: game -> a run's directory), each over the
    game's first frame: where each option's runs from the start terminated (coloured by
    option), where random play was after as many steps (grey), and the start (white)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from covering.io import load_arrays

    fig, axes = plt.subplots(1, len(run_dirs), figsize=(4 * len(run_dirs), 5.4), squeeze=False)
    colours = ("tab:red", "tab:cyan", "tab:orange")
    for ax, (game, run_dir) in zip(axes[0], run_dirs.items(), strict=True):
        arrays = load_arrays(Path(run_dir) / "figure")
        ax.imshow(arrays["frame"], alpha=0.6)
        i = 0
        while f"option_{i}_xy" in arrays:
            walks = arrays[f"random_{i}_xy"]
            ax.scatter(walks[:, 0], walks[:, 1], s=10, c="0.7", marker="x",
                       label="random play, same steps" if i == 0 else None)
            inside = arrays[f"option_{i}_terminated"].astype(bool)
            ends = arrays[f"option_{i}_xy"][inside]
            ax.scatter(ends[:, 0], ends[:, 1], s=14, color=colours[i % len(colours)],
                       edgecolors="black", linewidths=0.3,
                       label=f"option {i + 1}: {inside.sum()} of {len(inside)} terminated")
            i += 1
        start = arrays["start_xy"]
        ax.scatter([start[0]], [start[1]], s=60, c="white", edgecolors="black", marker="*",
                   label="start")
        ax.set_title(game)
        ax.set_xlim(0, 160)
        ax.set_ylim(210, 0)
        ax.legend(fontsize=6, loc="lower left", framealpha=0.8)
    fig.suptitle("Where the options terminate (Figure 4h-j)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


TARGET_SHARE = 0.6   # issue 13: 60% of terminations where random play is below its median


def pooled_share(shares: list[float | None], counts: list[int]) -> float | None:
    """The share of all terminations below random play's median density, from each group's
    share and its number of terminations (a group without terminations has no share). None
    without terminations."""
    pairs = [(s, n) for s, n in zip(shares, counts, strict=True) if n > 0 and s is not None]
    total = sum(n for _, n in pairs)
    return sum(s * n for s, n in pairs) / total if total else None


def atari_table(root) -> str:
    """Per game and option, means over the sweep's seeds (and each seed's value): the runs
    that terminated, the share of their ends below random play's median density (random
    play's ends at the same step counts beside it), and their distance from the start; per
    game, that share pooled over all of its terminations (each seed's, and all seeds'), and
    the separation of the options' termination centroids against their spread; then the
    number of games that meet the 60% target on the pooled share."""
    from covering.experiments.report import load_results
    from covering.io import read_json

    runs = sorted(load_results(root).runs, key=lambda r: r["seed"])
    games = sorted({r["metrics"]["game"] for r in runs})

    def values(game: str, name: str) -> list[float]:
        return [r["metrics"][name] for r in runs
                if r["metrics"]["game"] == game and r["metrics"].get(name) is not None]

    def cell(vals: list[float], fmt: str = ".2f") -> str:
        if not vals:
            return "-"
        each = ", ".join(f"{v:{fmt}}" for v in vals)
        return f"{np.mean(vals):{fmt}} ({each})" if len(vals) > 1 else each

    def pooled(run: dict) -> tuple[list, list]:
        """A run's per-option shares and numbers of terminations."""
        trajectories = read_json(run["dir"] / "config.json")["config"]["discovery"][
            "trajectories"]
        m, options = run["metrics"], range(1, len(run["metrics"]["terminated_share"]) + 1)
        return ([m.get(f"option{i}_below_median_share") for i in options],
                [round(m[f"option{i}_terminated_share"] * trajectories) for i in options])

    lines = ["| game | option | terminated | below median: option ends | below median: random "
             "play, same steps | distance from the start (px) |", "|---|---:|---:|---:|---:|---:|"]
    for game in games:
        for i in (1, 2, 3):
            if not values(game, f"option{i}_terminated_share"):
                continue
            lines.append(f"| {game} | {i} | {cell(values(game, f'option{i}_terminated_share'))} "
                         f"| {cell(values(game, f'option{i}_below_median_share'))} "
                         f"| {cell(values(game, f'option{i}_random_below_median'))}"
                         f" | {cell(values(game, f'option{i}_start_distance'), '.0f')} |")
    lines += ["", "| game | terminations below median, pooled: all seeds (each seed) "
                  "| centroid distance / spread of the options' terminations |", "|---|---:|---:|"]
    met = 0
    for game in games:
        per_run = [pooled(r) for r in runs if r["metrics"]["game"] == game]
        everything = pooled_share(*(sum(column, []) for column in zip(*per_run, strict=True)))
        each = ", ".join("-" if (v := pooled_share(*p)) is None else f"{v:.2f}" for p in per_run)
        met += everything is not None and everything >= TARGET_SHARE
        lines.append(f"| {game} | {'-' if everything is None else f'{everything:.2f}'} ({each}) "
                     f"| {cell(values(game, 'separation_ratio'))} |")
    lines += ["", f"Games where at least {TARGET_SHARE:.0%} of the options' terminations (pooled "
                  f"over options and seeds) fall below random play's median density: {met} of "
                  f"{len(games)}."]
    return "\n".join(lines)


def atari_figures(root, folder) -> list:
    """Figure 4h-j from a sweep's first run of each game."""
    from covering.io import read_json

    first: dict[str, Path] = {}
    for run_dir in sorted(Path(root).iterdir()):
        if (run_dir / "figure" / "frame.npy").is_file():
            game = read_json(run_dir / "config.json")["config"]["game"]
            first.setdefault(game, run_dir)
    return [atari_figure(first, Path(folder) / "atari_terminations.png")] if first else []


register(Task("atari", AtariRunConfig, atari_task,
              columns=("option", *SUMMARY_PER_OPTION), key="below_median_share",
              metrics=tuple(f"option{i}_{k}" for i in (1, 2, 3) for k in SUMMARY_PER_OPTION)
              + ("separation_ratio", "separation_centroid_distance", "separation_spread"),
              timing=("seconds", "discovery_seconds"), figures=atari_figures))
