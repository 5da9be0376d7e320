"""Eigenfunction quality benchmark: |cosine| with the exact Fiedler vector, objective x map.

Each run samples uniform random walks on a grid, learns f with one objective (default settings
of `EigenConfig`, (x, y) input) and compares it with the exact lambda_2 eigenspace of I - P.
Runs go to worker processes with one thread each, so two workers use two cores side by side.

    python benchmarks/eigen_quality.py                   # 6 maps x 3 objectives x 5 seeds
    python benchmarks/eigen_quality.py --quick           # 2 maps x 3 objectives x 1 seed
    python benchmarks/eigen_quality.py --out docs/results/eigen_benchmark.json
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from common import DEFAULT_WORKERS, run_jobs, write_results
from tqdm import tqdm

MAPS = ("GridRoom-16", "GridMaze-19", "GridMaze-26", "GridRoom-32", "GridRoom-64", "fourroom")
QUICK_MAPS = ("GridRoom-16", "GridMaze-19")
OBJECTIVES = ("gdo", "ggdo", "allo")


def one_run(map_name: str, objective: str, seed: int) -> dict:
    import torch

    torch.set_num_threads(1)
    from covering.commands import run_eigen
    from covering.config import EigenConfig
    from covering.envs import load_map

    return run_eigen(load_map(map_name), eigen=EigenConfig(objective=objective), seed=seed)


def table(records: list[dict], maps, objectives) -> str:
    lines = ["| map | states | " + " | ".join(f"{o} \\|cos\\|" for o in objectives)
             + " | " + " | ".join(f"{o} s" for o in objectives) + " |",
             "|---|---:|" + "---:|" * (2 * len(objectives))]
    for m in maps:
        rows = [r for r in records if r["map"] == Path(m).stem]   # a bundled name or a path
        if not rows:
            continue
        cells, secs = [], []
        for o in objectives:
            cos = np.array([r["cosine"] for r in rows if r["objective"] == o])
            sec = np.array([r["seconds"] for r in rows if r["objective"] == o])
            cells.append(f"{cos.mean():.4f} ± {cos.std():.4f} (min {cos.min():.4f})"
                         if cos.size else "-")
            secs.append(f"{sec.mean():.1f}" if sec.size else "-")
        lines.append(f"| {Path(m).stem} | {rows[0]['states']} | " + " | ".join(cells) + " | "
                     + " | ".join(secs) + " |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 maps, 1 seed")
    parser.add_argument("--maps", nargs="+", default=None)
    parser.add_argument("--objectives", nargs="+", default=list(OBJECTIVES))
    parser.add_argument("--seeds", type=int, default=None, help="seeds 0..N-1 (default 5)")
    parser.add_argument("--workers", type=int, default=DEFAULT_WORKERS)
    parser.add_argument("--out", help="write every run and the table as JSON here")
    args = parser.parse_args()
    maps = args.maps or (QUICK_MAPS if args.quick else MAPS)
    seeds = range(args.seeds if args.seeds is not None else (1 if args.quick else 5))
    jobs = [(m, o, s) for m in maps for o in args.objectives for s in seeds]

    started = time.perf_counter()
    records = []
    bar = tqdm(run_jobs(one_run, jobs, args.workers), total=len(jobs), unit="run",
               desc="eigen benchmark")
    for record in bar:
        records.append(record)
        bar.write(f"{record['map']:<12} {record['objective']:<5} seed {record['seed']}: "
                  f"|cos| {record['cosine']:.4f} in {record['seconds']:.1f} s")
    wall = time.perf_counter() - started
    text = table(records, maps, args.objectives)
    print(text)
    print(f"\n{len(jobs)} runs in {wall:.0f} s wall with {args.workers} workers")
    if args.out:
        write_results(args.out, workers=args.workers, wall_seconds=wall, table=text,
                      runs=sorted(records, key=lambda r: (r["map"], r["objective"], r["seed"])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
