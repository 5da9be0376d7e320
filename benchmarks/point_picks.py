"""Where the agent's option runs fail in the point tasks: from each run's picks.csv (one row per
option run the agent made, `covering.experiments.point.point_pick_row`), per option, how many
runs arrived in the option's termination set, split by the state they started from:

- fallen: the robot was already in PointFall's chasm (it can never leave it; nothing an
  option does there matters to the return);
- bridge built: the block had already dropped into the chasm (PointFall);
- block moved: the block was off its platform cell's centre by more than `MOVED_BEYOND`, not
  dropped (pushed towards a wall, say, where no push can drop it any more);
- at the start: the option was the episode's first decision;
- elsewhere: every other run, standing, the block not dropped.

The share that arrived from the start is what the runs' reach rate measures (20 tries); the
other rows say how the options do where the agent picks them. In PointFall, "dropped it" counts
the arrivals that dropped the block into the chasm themselves with the robot still up: for the
bridge option, the arrivals that built the bridge.

    cd benchmarks && python point_picks.py ../runs/bridge-h64-60k-fall-picks/dco-3*_s0_* \
        --out ../docs/results/point_fall_picks.json --plot ../docs/results/point_fall_picks.png
    python point_picks.py ../docs/results/runs/point-offline/dco-3-* --agents dco-3-first-untrapped

`--plot` draws the first run's picks over PointFall, one panel per option: a line from where
each run started to where it ended, green where it arrived, red where it did not, grey where
the robot had already fallen in.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np
from common import report
from point_fall_f import DROPPED_BELOW

from covering.envs.point.layouts import LAYOUTS

GROUPS = ("fallen", "bridge built", "block moved", "at the start", "elsewhere")
MOVED_BEYOND = 1.0   # a cell is 4 wide
BLOCK_HOME = np.array(LAYOUTS["fall"].centre(*LAYOUTS["fall"].cells("B")[0]))


def group_of(pick: dict) -> str:
    if int(pick["start_fell"]):
        return "fallen"
    if "start_block_z" in pick and float(pick["start_block_z"]) < DROPPED_BELOW:
        return "bridge built"
    if "start_block_x" in pick and np.hypot(
            float(pick["start_block_x"]) - BLOCK_HOME[0],
            float(pick["start_block_y"]) - BLOCK_HOME[1]) > MOVED_BEYOND:
        return "block moved"
    if int(pick["at_step"]) == 0:
        return "at the start"
    return "elsewhere"


def dropped_it(pick: dict) -> bool:
    """The run arrived, dropping the block into the chasm on the way, the robot still up."""
    return ("end_block_z" in pick and int(pick["reached"]) and not int(pick["end_fell"])
            and float(pick["start_block_z"]) >= DROPPED_BELOW
            and float(pick["end_block_z"]) < DROPPED_BELOW)


def tally(picks: list[dict]) -> dict:
    """Per option and group: runs, arrivals, runs cut by the time limit or the goal, and the
    median duration; plus the share of the option's steps spent in each group."""
    out = {}
    for option in sorted({int(p["option"]) for p in picks}):
        mine = [p for p in picks if int(p["option"]) == option]
        steps = sum(int(p["steps"]) for p in mine)
        rows = {}
        for group in GROUPS:
            runs = [p for p in mine if group_of(p) == group]
            if not runs:
                continue
            durations = [int(p["steps"]) for p in runs]
            rows[group] = {
                "runs": len(runs),
                "reached": sum(int(p["reached"]) for p in runs),
                "cut": sum(int(p["cut"]) for p in runs),
                "median_steps": float(np.median(durations)),
                "share_of_steps": sum(durations) / steps,
                "fell_during": sum(int(p["end_fell"]) and not int(p["start_fell"])
                                   for p in runs),
                "dropped_it": sum(dropped_it(p) for p in runs),
            }
        out[str(option)] = rows
    return out


def plot_picks(picks: list[dict], title: str, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from covering.experiments.point_figures import draw_layout
    from covering.plots import save_figure

    options = sorted({int(p["option"]) for p in picks})
    fig, axes = plt.subplots(1, len(options), figsize=(3.2 * len(options), 4.4), squeeze=False)
    for ax, option in zip(axes[0], options, strict=True):
        draw_layout(LAYOUTS["fall"], ax)
        mine = [p for p in picks if int(p["option"]) == option]
        for p in mine:
            colour = ("0.6" if int(p["start_fell"]) else
                      "tab:green" if int(p["reached"]) else "tab:red")
            xs = [float(p["start_x"]), float(p["end_x"])]
            ys = [float(p["start_y"]), float(p["end_y"])]
            ax.plot(xs, ys, color=colour, alpha=0.35, lw=0.8, zorder=3)
            ax.plot(xs[1], ys[1], "o", color=colour, markersize=2, zorder=4)
        arrived = sum(int(p["reached"]) for p in mine)
        ax.set_title(f"option {option}: {arrived} of {len(mine)} arrived", fontsize=9)
    fig.suptitle(f"{title}\nstart -> end of each run: green arrived, red not, grey started "
                 "fallen in", fontsize=8)
    save_figure(fig, path)
    plt.close(fig)


def of_agents(runs: list[str], agents: list[str]) -> list[str]:
    """The runs whose agent label is one of `agents`, by agent in that order, then by seed."""
    labelled = []
    for run in runs:
        summary = json.loads((Path(run) / "summary.json").read_text())
        agent = summary.get("labels", {}).get("agent")
        if agent in agents:
            labelled.append((agents.index(agent), summary["seed"], run))
    return [run for *_, run in sorted(labelled)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", help="run directories holding picks.csv")
    parser.add_argument("--out")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--plot", help="draw the first run's picks over PointFall to this file")
    parser.add_argument("--agents", nargs="+",
                        help="only the runs of these agents (their labels), in this order")
    args = parser.parse_args()
    if args.agents:
        args.runs = of_agents(args.runs, args.agents)
    results, lines = {}, [
        "| run | option | started | runs | arrived | dropped it | cut | fell in during it "
        "| median steps | share of the option's steps |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|"]
    for run in args.runs:
        path = Path(run) / "picks.csv"
        if not path.is_file():
            parser.error(f"{run} holds no picks.csv: give run directories of point runs "
                         "made since picks.csv was added")
        with open(path) as f:
            picks = list(csv.DictReader(f))
        summary = json.loads((Path(run) / "summary.json").read_text())
        name = summary["run_id"]
        results[name] = {"mean_return": summary["metrics"]["mean_return"],
                         "options": tally(picks)}
        if args.plot and run == args.runs[0]:
            plot_picks(picks, name, args.plot)
        for option, rows in results[name]["options"].items():
            for group, row in rows.items():
                lines.append(
                    f"| {name} | {option} | {group} | {row['runs']} | {row['reached']} "
                    f"({row['reached'] / row['runs']:.0%}) | {row['dropped_it']} | {row['cut']} "
                    f"| {row['fell_during']} "
                    f"| {row['median_steps']:.0f} | {row['share_of_steps']:.0%} |")
    report(args.out, args.json, results, {"runs": args.runs}, "\n".join(lines))


if __name__ == "__main__":
    main()
