"""The paper's Figure 4 protocol on grids, for each orientation of f (away, toward, none).

For each map and seed: discover options from trajectories that start at the map's start cell
(20 x 500 steps by default), then compare the fraction of free cells visited by 10 walks over
primitives with that of 5 such walks plus 5 with the options. Same as `covering coverage`, run
for the three orientations side by side: away (the default: termination set away from the
start), toward (the opposite sign) and none (whatever sign training gave).

    python benchmarks/grid_coverage.py --out docs/results/grid_coverage.json
"""

from __future__ import annotations

import argparse
import sys
import time

from common import DEFAULT_WORKERS, run_jobs, write_results

SETTINGS = (("fourroom", 100), ("GridRoom-16", 300))
ORIENTATIONS = ("away", "toward", "none")


def one(map_name: str, steps: int, orient: str, seeds: int, n_options: int) -> dict:
    import torch

    torch.set_num_threads(1)
    from covering.commands import run_coverage
    from covering.config import OptionConfig
    from covering.envs import load_map

    return run_coverage(load_map(map_name), n_options=n_options, steps=steps, seeds=seeds,
                        option=OptionConfig(orient=orient))


def table(rows: list[dict]) -> str:
    lines = ["| map | steps | options | orient | coverage without (95% CI) | "
             "coverage with (95% CI) | with - without | seeds |",
             "|---|---:|---:|---|---|---|---:|---:|"]
    for r in rows:
        lo, hi = r["coverage_without_ci95"]
        lo2, hi2 = r["coverage_with_ci95"]
        lines.append(f"| {r['map']} | {r['steps']} | {r['options']} | {r['orient']} | "
                     f"{r['coverage_without']:.3f} [{lo:.3f}, {hi:.3f}] | "
                     f"{r['coverage_with']:.3f} [{lo2:.3f}, {hi2:.3f}] | "
                     f"{r['coverage_with'] - r['coverage_without']:+.3f} | {len(r['seeds'])} |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--options", type=int, default=1)
    parser.add_argument("--workers", type=int, default=DEFAULT_WORKERS)
    parser.add_argument("--out")
    args = parser.parse_args()
    jobs = [(m, steps, orient, args.seeds, args.options) for m, steps in SETTINGS
            for orient in ORIENTATIONS]
    started = time.perf_counter()
    rows = sorted(run_jobs(one, jobs, args.workers),
                  key=lambda r: (r["map"] != "fourroom", ORIENTATIONS.index(r["orient"])))
    wall = time.perf_counter() - started
    text = table(rows)
    print(text)
    print(f"\n{wall:.0f} s wall with {args.workers} workers")
    if args.out:
        write_results(args.out, workers=args.workers, wall_seconds=wall, table=text, rows=rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
