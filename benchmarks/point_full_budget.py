"""What `covering experiment point-offline --full` costs, from the wall seconds of finished runs.

Expands the bundled sweep (`point-offline` by default) into its run ids, looks each one up in
the folders given (the first that holds it wins: an archive, then older draws of the same id),
and sums `timing.wall_seconds` from the runs' summaries. A run found nowhere is counted at the
mean of the found runs of its agent and task, and listed. The hours on `--workers` workers are
a longest-first schedule of those per-run times: a good schedule, not the runner's (it takes
runs in the spec's order, so its finish can be later).

    .venv/bin/python benchmarks/point_full_budget.py docs/results/runs/point-offline \
        docs/results/runs/point-offline-unseeded --workers 2 \
        --out docs/results/point_full_budget.json

The times are what each run took on the day it ran (its summary's `finished` date), beside
whatever else ran then, and with the discovery cache as that day's sweep had it. A fresh
machine computes each seed's shared first options once, as the paper's dco agents here did;
an agent whose options an agent outside the spec made first (in the cache) is undercounted.
"""

from __future__ import annotations

import argparse
import heapq
import json
from collections import defaultdict
from pathlib import Path

from common import report

from covering.experiments.spec import expand, load_sweep


def run_times(run_ids: list[str], folders: list[Path]) -> dict[str, tuple[float, str]]:
    """{run id: (wall seconds, finished date)} for the runs finished in one of `folders`."""
    found = {}
    for rid in run_ids:
        for folder in folders:
            path = folder / rid / "summary.json"
            if path.is_file():
                summary = json.loads(path.read_text())
                found[rid] = (float(summary["timing"]["wall_seconds"]),
                              str(summary.get("finished", ""))[:10])
                break
    return found


def makespan(seconds: list[float], workers: int) -> float:
    """The finish time of the longest-first schedule of jobs of these lengths on `workers`."""
    loads = [0.0] * workers
    for length in sorted(seconds, reverse=True):
        heapq.heappush(loads, heapq.heappop(loads) + length)
    return max(loads)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", type=Path, nargs="+", help="folders of finished runs")
    parser.add_argument("--spec", default="point-offline", help="a bundled spec or a file")
    parser.add_argument("--agents", nargs="+", help="count these agents' runs alone")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.workers < 1:
        parser.error(f"--workers must be at least 1, got {args.workers}")
    runs = expand(load_sweep(args.spec))
    unknown = set(args.agents or ()) - {r.labels["agent"] for r in runs}
    if unknown:
        parser.error(f"{args.spec} has no agent {', '.join(sorted(unknown))}: check the labels")
    runs = [r for r in runs if args.agents is None or r.labels["agent"] in args.agents]
    found = run_times([r.run_id for r in runs], args.folders)
    groups: dict[tuple[str, str], list] = defaultdict(list)
    for r in runs:
        groups[(r.labels["agent"], r.labels["task"])].append(r.run_id)

    results, per_run, estimated, untimed, lines = {}, [], [], [], [
        "| agent | task | runs found | minutes a run, mean (min-max) | worker-hours | dates |",
        "|---|---|---:|---:|---:|---|"]
    for (agent, task), ids in groups.items():
        times = [found[i][0] for i in ids if i in found]
        if not times:
            untimed.extend(ids)
            lines.append(f"| {agent} | {task} | 0 of {len(ids)} | - | - | - |")
            continue
        mean = sum(times) / len(times)
        group = times + [mean] * (len(ids) - len(times))
        estimated.extend(i for i in ids if i not in found)
        per_run.extend(group)
        dates = sorted({found[i][1] for i in ids if i in found})
        results[f"{agent}/{task}"] = {"found": len(times), "runs": len(ids),
                                      "mean_minutes": mean / 60,
                                      "worker_hours": sum(group) / 3600, "dates": dates}
        lines.append(f"| {agent} | {task} | {len(times)} of {len(ids)} | {mean / 60:.1f} "
                     f"({min(times) / 60:.1f}-{max(times) / 60:.1f}) | "
                     f"{sum(group) / 3600:.2f} | {', '.join(dates)} |")
    total, span = sum(per_run) / 3600, makespan(per_run, args.workers) / 3600
    lines.append(f"\n{len(runs)} runs, {len(found)} found; "
                 f"{total:.1f} worker-hours; {span:.1f} hours on {args.workers} workers"
                 + (f"; {len(untimed)} runs of agents never timed, left out" if untimed else ""))
    report(args.out, args.json, results,
           {"spec": args.spec, "agents": args.agents, "folders": [str(f) for f in args.folders],
            "workers": args.workers, "runs": len(runs), "found": len(found),
            "estimated": sorted(estimated), "left_out": sorted(untimed),
            "worker_hours": total, "makespan_hours": span},
           "\n".join(lines))


if __name__ == "__main__":
    main()
