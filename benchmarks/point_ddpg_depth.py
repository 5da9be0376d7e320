"""Why far point options fail: a dco-3 run's options per DDPG target rate, updates and reward.

In the sweep's PointMaze runs option 1 (about 22 steps from the start) arrives 20 of 20 times,
option 2 (50-96 steps) mostly, and option 3 (300 steps, where it arrives at all) rarely. An
offline DDPG critic with target rate tau moves its targets by about tau x updates time
constants, and each carries the reward about one more step back, so 20,000 updates at tau
0.001 may simply not reach a far set. This discovers a dco-3 run's three options exactly as
the `point` task does (same data, f and sets), once per DDPG setting, and runs each option 20
times from the start as the task's summary does (`point_figure4_data`, generator [seed, 13]).
With `--cache` the options are read from (and written to) the sweep's discovery cache, so the
sweep's own setting costs nothing to rerun. Each set is also located: its centre with the
robot at rest over the free space (`set_centres`).

    python benchmarks/point_ddpg_depth.py --task maze --seed 0 --variants 0.001:20000 \
        0.005:20000 [--reward goal|pseudo] [--gamma G] [--policy-inputs without-time]
        [--success-share S]
        [--options 3] [--last-only [--critic-map [--plot FILE]]]
        [--coverage]
        [--cache runs/discovery-cache]
        [--json] [--out FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from common import add_option_ddpg_args, parse_ddpg_variant, report  # noqa: E402

from covering.config import PointRunConfig  # noqa: E402
from covering.config.point import POINT_F_INPUTS  # noqa: E402
from covering.envs.point.layouts import LAYOUTS  # noqa: E402
from covering.experiments.point import point_figure4_data  # noqa: E402
from covering.point_discovery import build_point_option, discover_point_options  # noqa: E402


def rest_observations(task: str, observe_block: bool, points: int) -> np.ndarray:
    """(points, obs_dim) observations of the robot at rest at `points` free positions
    (generator 0): random headings, no velocity, time 0, the block where it starts."""
    import gymnasium as gym

    from covering.experiments.point import ENV_IDS

    env = gym.make(ENV_IDS[task], **({"observe_block": True} if observe_block else {}))
    start, _ = env.reset(seed=0)
    env.close()
    rng = np.random.default_rng(0)
    xy = LAYOUTS[task].sample_free(rng, points, 0.5)
    obs = np.tile(start, (points, 1))
    obs[:, :2], obs[:, 2], obs[:, 3:6] = xy, rng.uniform(-np.pi, np.pi, points), 0.0
    return obs


def set_centres(task: str, options, observe_block: bool, points: int = 20000) -> list:
    """Where each option's set lies with the robot at rest: the share of `points` free
    positions (`rest_observations`) in the set, and their mean (x, y)."""
    obs = rest_observations(task, observe_block, points)
    xy = obs[:, :2]
    centres = []
    for option in options:
        inside = option.termination(obs)
        centres.append({"share": float(inside.mean()), "centre": (
            [round(float(c), 2) for c in xy[inside].mean(axis=0)] if inside.any() else None)})
    return centres


def data_coverage(task: str, seed: int, found, config, observe_block: bool) -> dict:
    """How the last option's discovery data meets its set: that option's data resampled
    exactly as `build_point_option` samples it (generator [seed, 7, index], the options before
    it), then how many of its episodes ever enter the set, how often the data steps into it
    from outside, and (where the layout has no chasm) how far along the corridor the set's
    states lie beside how far each episode gets."""
    from covering.point_discovery import (
        corridor_distance,
        farthest_along,
        sample_point,
        walk_positions,
    )

    index = len(found) - 1
    data = sample_point(task, config.discovery.episodes, config.discovery.steps,
                        np.random.default_rng([seed, 7, index]),
                        options=tuple(d.option for d in found[:-1]),
                        observe_block=observe_block)
    option = found[-1].option
    inside, inside_next = option.termination(data.obs), option.termination(data.next_obs)
    episode = np.cumsum(np.r_[True, ~data.continues[:-1]]) - 1
    coverage = {"option": index + 1, "states": int(data.size),
                "set_share": float(inside.mean()),
                "episodes": int(episode[-1] + 1),
                "episodes_entering": len(set(episode[inside | inside_next].tolist())),
                "entries": int((~inside & inside_next).sum())}
    layout = LAYOUTS[task]
    if "C" not in "".join(layout.rows):
        along = corridor_distance(layout, data.obs[:, :2])
        farthest = farthest_along(layout, walk_positions(data, config.discovery.steps))
        set_along = float(np.nanmedian(along[inside])) if inside.any() else None
        coverage |= {"set_along_median": set_along,
                     "farthest_along_median": float(np.nanmedian(farthest)),
                     "episodes_as_far_as_the_set": (
                         None if set_along is None else int((farthest >= set_along).sum()))}
    return coverage


def critic_map(task: str, option, observe_block: bool, points: int = 20000) -> list:
    """What the last option's critic believes, cell by cell: Q(s, mu(s)) over `points` free
    positions at rest (random headings, the block where it starts), at the episode's start
    (time 0, as the reach trials begin) and at its middle (1000 steps), averaged per layout
    cell, with each cell's path distance from the start and its share of points in the set.
    A critic that has learned the corridor grows along it towards the set; one that has
    generalised through a wall is high in the start's cell. Only a policy fitted in this
    process has its critic (saved options keep the actor)."""
    import torch

    from covering.point_discovery import TIME_COLUMN, corridor_distance

    layout, policy = LAYOUTS[task], option.policy
    obs = rest_observations(task, observe_block, points)
    xy = obs[:, :2].copy()
    unique, cell = np.unique(layout.cell_of(xy), axis=0, return_inverse=True)
    cell = cell.ravel()
    along = corridor_distance(layout, np.array([layout.centre(i, j) for i, j in unique]))
    rows = []
    for t in (0.0, 1.0):
        obs[:, TIME_COLUMN] = t
        seen = obs if policy.columns is None else obs[:, policy.columns]
        with torch.no_grad():
            q = policy.ddpg.critic(torch.as_tensor(seen, dtype=torch.float32),
                                   torch.as_tensor(policy.ddpg.actions(seen),
                                                   dtype=torch.float32)).numpy().ravel()
        rows.append(q)
    inside = option.termination(obs)
    squares = critic_squares(layout, xy, rows, inside)
    table = []
    for k in np.argsort(along, kind="stable"):
        here = cell == k
        table.append({"cell": [int(unique[k][0]), int(unique[k][1])],
                      "centre": [round(float(v), 2) for v in layout.centre(*unique[k])],
                      "along": float(along[k]), "set_share": float(inside[here].mean()),
                      "q_at_start_time": float(rows[0][here].mean()),
                      "q_mid_episode": float(rows[1][here].mean())})
    return {"cells": table, "squares": squares}


def critic_squares(layout, xy: np.ndarray, q_by_time: list, inside: np.ndarray,
                   per_cell: int = 4) -> dict:
    """The critic's values finer than cells: mean Q per free square of side cell_size /
    `per_cell` as images (row = y from the bottom, None off the free space), and in the
    start's cell the square where Q is highest."""
    from covering.point_discovery import cell_means, free_space_grid, square_of

    grid = free_space_grid(layout, per_cell)
    square = square_of(layout, grid, xy, per_cell)
    index = grid.index_grid

    def image(values):
        means, _ = cell_means(values, square, grid.n_states)
        picture = np.where(index >= 0, means[np.maximum(index, 0)], np.nan)
        return [[None if np.isnan(v) else round(float(v), 4) for v in row] for row in picture]

    start = layout.cell_of(np.zeros((1, 2)))[0]
    in_start = (layout.cell_of(xy) == start).all(axis=1)
    means, _ = cell_means(np.where(in_start, q_by_time[0], np.nan), np.where(in_start, square,
                                                                             -1),
                          grid.n_states)
    best = int(np.nanargmax(means))
    best_xy = xy[square == best].mean(axis=0)
    return {"per_cell": per_cell, "q_at_start_time": image(q_by_time[0]),
            "q_mid_episode": image(q_by_time[1]), "set_share": image(inside.astype(float)),
            "start_cell_best_square": [round(float(v), 2) for v in best_xy]}


def plot_critic(task: str, squares: dict, path: str) -> None:
    """The critic's Q at time 0 per square over the layout, the set outlined."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    layout = LAYOUTS[task]
    q = np.array(squares["q_at_start_time"], dtype=float)
    in_set = np.array(squares["set_share"], dtype=float)
    x0, y0 = layout.centre(0, 0)
    half = layout.cell_size / 2
    rows, cols = layout.shape
    extent = (x0 - half, x0 - half + cols * layout.cell_size,
              y0 - half, y0 - half + rows * layout.cell_size)
    fig, ax = plt.subplots(figsize=(4.5, 4))
    shown = ax.imshow(q, origin="lower", extent=extent, cmap="viridis")
    ax.contour(np.nan_to_num(in_set), levels=[0.5], colors="white", origin="lower",
               extent=extent, linewidths=1.5)
    ax.plot(0, 0, "r^", label="start")
    ax.plot(*squares["start_cell_best_square"], "rx", label="Q highest in the start's cell")
    ax.set_title("option critic Q(s, mu(s)) at rest, t = 0\n(white: its termination set)",
                 fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    fig.colorbar(shown, ax=ax)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def one_variant(task: str, seed: int, tau: float, updates: int, cache,
                reward: str = "goal", n_options: int = 3, last_only: bool = False,
                gamma: float | None = None, coverage: bool = False,
                policy_inputs: str = "observation", critic: bool = False,
                success_share: float = 0.0, return_bound: bool = False) -> dict:
    """The run's options with DDPG at `tau`, `updates` and `gamma` (default: the point
    task's) and the option `reward`; with `last_only`, the options before the last are the
    sweep's own (its reward and DDPG), so the last one has the sweep's data, f and set, and
    only its policy differs."""
    config = PointRunConfig(task=task)
    ddpg = dataclasses.replace(config.ddpg, tau=tau, train_steps=updates,
                               gamma=config.ddpg.gamma if gamma is None else gamma,
                               success_share=success_share, return_bound=return_bound)
    discovery = dataclasses.replace(config.discovery, option_reward=reward,
                                    policy_inputs=policy_inputs)
    observe_block = config.observe_block and bool(LAYOUTS[task].block_axes)
    started = time.perf_counter()
    if last_only:
        found = discover_point_options(n_options - 1, task, discovery=config.discovery,
                                       eigen=config.eigen, ddpg=config.ddpg, seed=seed,
                                       observe_block=observe_block, cache=cache)
        found.append(build_point_option(task, tuple(d.option for d in found),
                                        discovery=discovery, eigen=config.eigen, ddpg=ddpg,
                                        seed=seed, index=n_options - 1,
                                        observe_block=observe_block))
    else:
        found = discover_point_options(n_options, task, discovery=discovery,
                                       eigen=config.eigen, ddpg=ddpg, seed=seed,
                                       observe_block=observe_block, cache=cache)
    seconds = time.perf_counter() - started
    summary = point_figure4_data(task, tuple(d.option for d in found),
                                 np.random.default_rng([seed, 13]), None,
                                 observe_block=observe_block, steps=config.discovery.steps)
    extra = {"coverage": data_coverage(task, seed, found, config, observe_block)
             } if coverage else {}
    if critic:
        extra["critic_map"] = critic_map(task, found[-1].option, observe_block)
    return {"reward": reward, "last_only": last_only, "tau": tau, "updates": updates,
            "gamma": ddpg.gamma, "policy_inputs": policy_inputs,
            "success_share": success_share, "return_bound": return_bound,
            "favoured_share": (found[-1].option.policy.info or {}).get("favoured_share"),
            "discovery_seconds": round(seconds, 1),
            "sets_at_rest": set_centres(task, [d.option for d in found], observe_block),
            **{k: v for k, v in summary.items() if k.startswith(("option", "corridor"))},
            **extra}


def fmt(x, spec=".1f") -> str:
    return "-" if x is None else format(x, spec)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="maze", choices=sorted(LAYOUTS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--variants", type=parse_ddpg_variant, nargs="+",
                        default=[(0.001, 20000), (0.005, 20000)],
                        help="DDPG settings as tau:updates (default: 0.001:20000 0.005:20000)")
    parser.add_argument("--reward", choices=("goal", "pseudo"), default="goal",
                        help="the option policies' reward (default: the point task's goal)")
    parser.add_argument("--options", type=int, default=3, choices=(1, 2, 3),
                        help="how many of the run's options to discover (default: 3)")
    parser.add_argument("--last-only", action="store_true",
                        help="only the last option learns with --reward and these DDPG "
                             "settings; the ones before are the sweep's own")
    parser.add_argument("--gamma", type=float, default=None,
                        help="the option policies' DDPG discount (default: the point task's, "
                             "0.99)")
    parser.add_argument("--policy-inputs", default="observation",
                        choices=POINT_F_INPUTS,
                        help="what the option policies see (default: the whole observation, "
                             "as the sweep's)")
    add_option_ddpg_args(parser)
    parser.add_argument("--critic-map", action="store_true",
                        help="with --last-only: the last option's critic, cell by cell")
    parser.add_argument("--plot", default=None,
                        help="with --critic-map: draw the first variant's critic there (PNG)")
    parser.add_argument("--coverage", action="store_true",
                        help="also resample the last option's discovery data and report how "
                             "it meets that option's set")
    parser.add_argument("--cache", default=None, help="a discovery cache directory")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    from covering.cache import DiscoveryCache

    if args.critic_map and not args.last_only:
        parser.error("--critic-map needs --last-only: only an option fitted here has its "
                     "critic")

    cache = DiscoveryCache(args.cache) if args.cache else None
    results = [one_variant(args.task, args.seed, tau, updates, cache, args.reward,
                           args.options, args.last_only, args.gamma, args.coverage,
                           args.policy_inputs, args.critic_map, args.success_share,
                           args.return_bound)
               for tau, updates in args.variants]

    def reach(r, i):
        if f"option{i}_reach_rate" not in r:
            return "-"
        rate, steps = r[f"option{i}_reach_rate"], r[f"option{i}_reach_steps_median"]
        return f"{round(20 * rate)}" + ("" if steps is None else f" ({steps:.0f})")

    def centre(r, i):
        at_rest = r["sets_at_rest"][i - 1] if i <= len(r["sets_at_rest"]) else None
        if at_rest is None or at_rest["centre"] is None:
            return "-"
        return f"({at_rest['centre'][0]:.1f}, {at_rest['centre'][1]:.1f})"

    lines = ["| reward | tau | updates | gamma | options 1, 2, 3 from the start: reached of "
             "20 (median steps) | their sets' centres at rest | discovery s |",
             "|---|---:|---:|---:|---|---|---:|"]
    def label(r):
        parts = [r["reward"] + (" (last option only)" if r["last_only"] else "")]
        if r["policy_inputs"] != "observation":
            parts.append(f"policy {r['policy_inputs']}")
        if r["success_share"]:
            parts.append(f"success share {r['success_share']}")
        if r.get("return_bound"):
            parts.append("return bound")
        return ", ".join(parts)

    lines += [f"| {label(r)} | "
              f"{r['tau']} | {r['updates']} | {r['gamma']} | "
              f"{reach(r, 1)}, {reach(r, 2)}, {reach(r, 3)} | "
              f"{centre(r, 1)}, {centre(r, 2)}, {centre(r, 3)} | "
              f"{r['discovery_seconds']:.0f} |" for r in results]
    if args.coverage:
        lines += ["", "| reward | tau | updates | gamma | option | its data: states in the set | "
                  "episodes entering it | steps into it from outside | set's median distance "
                  "along the corridor | episodes' median farthest | episodes as far as the "
                  "set |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        lines += [f"| {r['reward']} | {r['tau']} | {r['updates']} | {r['gamma']} | "
                  f"{c['option']} | {c['set_share']:.3f} | {c['episodes_entering']} of "
                  f"{c['episodes']} | {c['entries']} | {fmt(c.get('set_along_median'))} | "
                  f"{fmt(c.get('farthest_along_median'))} | "
                  f"{fmt(c.get('episodes_as_far_as_the_set'), 'd')} |"
                  for r in results for c in [r["coverage"]]]
    if args.critic_map:
        for r in results:
            lines += ["", f"Critic of option {args.options} ({r['reward']}, tau {r['tau']}, "
                      f"{r['updates']} updates, gamma {r['gamma']}, policy "
                      f"{r['policy_inputs']}): Q(s, mu(s)) at rest, per cell",
                      "| cell centre (x, y) | path distance from the start | share in the set "
                      "| Q at time 0 | Q at step 1000 |", "|---|---:|---:|---:|---:|"]
            lines += [f"| ({c['centre'][0]:.0f}, {c['centre'][1]:.0f}) | {c['along']:.1f} | "
                      f"{c['set_share']:.2f} | {c['q_at_start_time']:.3f} | "
                      f"{c['q_mid_episode']:.3f} |" for c in r["critic_map"]["cells"]]
            best = r["critic_map"]["squares"]["start_cell_best_square"]
            lines.append(f"\nIn the start's cell Q is highest near ({best[0]}, {best[1]}).")
        if args.plot:
            plot_critic(args.task, results[0]["critic_map"]["squares"], args.plot)
    report(args.out, args.json, {"variants": results},
           {"task": args.task, "seed": args.seed, "reward": args.reward,
            "options": args.options, "last_only": args.last_only, "gamma": args.gamma,
            "policy_inputs": args.policy_inputs, "success_share": args.success_share,
            "return_bound": args.return_bound,
            "cache": bool(args.cache)}, "\n".join(lines))


if __name__ == "__main__":
    main()
