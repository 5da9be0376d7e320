"""Welch tests of every agent against several baselines, over the seeds of a run folder.

`covering report` compares each agent with one baseline over the seeds its sweep.json lists.
This reads the finished runs in a folder directly (an archive that grew by narrowed sweeps),
keeps the seeds asked for, and tests each agent against each of `--against`, with the
`covering report` statistics (mean, sample std, Welch's two-sided p).

    .venv/bin/python benchmarks/pairwise_welch.py docs/results/runs/pinball-offline \
        --agents flat dco-1 dco-2 dco-3 diayn-1 diayn-2 diayn-3 \
        --against flat diayn-1 diayn-2 diayn-3 --seeds 0-19 --metric mean_return
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from common import report

from covering.experiments.report import describe, welch


def seed_range(text: str) -> list[int]:
    """'0-19' or '3' as a list of seeds."""
    first, _, last = text.partition("-")
    return list(range(int(first), int(last or first) + 1))


def per_seed(folder: Path, metric: str, seeds: set[int],
             task: str | None = None) -> dict[str, dict[int, float]]:
    """{agent label: {seed: metric}} over the finished runs (summary.json) in `folder`, of
    `task` alone where given (a run's `task` label). A folder with runs of several tasks needs
    `task`: otherwise one agent's seed would hold whichever task's run came last."""
    values: dict[str, dict[int, float]] = {}
    tasks = set()
    for path in sorted(folder.glob("*/summary.json")):
        summary = json.loads(path.read_text())
        labels = summary["labels"]
        if task is not None and labels.get("task") != task:
            continue
        if summary["seed"] in seeds and metric in summary.get("metrics", {}):
            tasks.add(labels.get("task"))
            values.setdefault(labels["agent"], {})[summary["seed"]] = float(
                summary["metrics"][metric])
    if len(tasks) > 1:
        raise ValueError(f"{folder} holds runs of the tasks {sorted(map(str, tasks))}: pick "
                         "one with --task")
    return values


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="a folder of finished runs")
    parser.add_argument("--agents", nargs="+", required=True)
    parser.add_argument("--against", nargs="+", required=True, help="baseline agents")
    parser.add_argument("--seeds", type=seed_range, nargs="+", required=True,
                        help="seeds or ranges, e.g. 0-19")
    parser.add_argument("--metric", default="mean_return")
    parser.add_argument("--task", help="the runs of this task alone (their `task` label), for "
                                       "a folder that holds several")
    parser.add_argument("--out")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    seeds = {s for block in args.seeds for s in block}
    try:
        values = per_seed(args.folder, args.metric, seeds, args.task)
    except ValueError as err:
        parser.error(str(err))
    missing = [f"{a} s{s}" for a in {*args.agents, *args.against} for s in sorted(seeds)
               if s not in values.get(a, {})]
    if missing:
        parser.error(f"no finished run for {', '.join(missing[:8])}"
                     + (" ..." if len(missing) > 8 else "") + ": run them or narrow --seeds")
    results, lines = {}, [
        f"| agent | {args.metric}, mean ± std | " + " | ".join(f"p vs {b}" for b in args.against)
        + " | seeds above " + args.against[0] + " |",
        "|---|---:|" + "---:|" * (len(args.against) + 1)]
    for agent in args.agents:
        own = [values[agent][s] for s in sorted(seeds)]
        tests = {b: welch(own, [values[b][s] for s in sorted(seeds)])[1]
                 for b in args.against if b != agent}
        above = sum(values[agent][s] > values[args.against[0]][s] for s in seeds)
        results[agent] = {**describe(own), "p": tests, "seeds_above_first": above}
        cells = [f"{tests[b]:.2g}" if b in tests else "-" for b in args.against]
        lines.append(f"| {agent} | {results[agent]['mean']:.3f} ± {results[agent]['std']:.3f} | "
                     + " | ".join(cells) + f" | {above} of {len(seeds)} |")
    report(args.out, args.json, results,
           {"folder": str(args.folder), "metric": args.metric, "seeds": sorted(seeds),
            "task": args.task},
           "\n".join(lines))


if __name__ == "__main__":
    main()
