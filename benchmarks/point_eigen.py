"""f on PointMaze against ground truth: the |cosine| between the learned f, averaged per square
of the free space (over heading, velocity and time), and the Fiedler vector of that free space
cut into squares (`covering.point_discovery`).

The data are episodes of uniformly random actions, started uniformly over the free space (from
the fixed start alone, a random walk covers only the start's end of the maze: Figure 4e), with
the paper's budget by default (200 episodes of 2000 steps). f is learned with the project's
GDO default at eta 1 (the paper's) over three inputs: the whole observation (x, y, heading,
vx, vy, vheading, 0.001 t), the observation without its time feature, and (x, y) alone.

    python benchmarks/point_eigen.py [--episodes 200] [--steps 2000] [--seed 0] [--out FILE]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from covering.config import EigenConfig  # noqa: E402
from covering.eigenfunction import train_eigenfunction  # noqa: E402
from covering.envs.point.layouts import LAYOUTS  # noqa: E402
from covering.point_discovery import (  # noqa: E402
    cell_means,
    free_space_grid,
    sample_point,
    square_of,
)
from covering.spectral import eigenspace_cosine, fiedler_of_map  # noqa: E402

INPUTS = {"observation": None, "without time": (0, 1, 2, 3, 4, 5), "position": (0, 1)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--per-cell", type=int, default=4, help="squares per cell side")
    parser.add_argument("--min-count", type=int, default=20,
                        help="squares with fewer states are left out of the cosine")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="also write the results (JSON) here")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    layout = LAYOUTS["maze"]
    rng = np.random.default_rng(args.seed)
    started = time.perf_counter()
    data = sample_point("maze", args.episodes, args.steps, rng, starts="uniform", progress=True)
    sample_seconds = time.perf_counter() - started
    grid = free_space_grid(layout, args.per_cell)
    fiedler = fiedler_of_map(grid)
    squares = square_of(layout, grid, data.obs[:, :2], args.per_cell)
    _, counts = cell_means(np.zeros(len(squares)), squares, grid.n_states)
    kept = counts >= args.min_count
    lines = [f"PointMaze, {data.size} transitions ({args.episodes} x {args.steps}, uniform "
             f"starts, seed {args.seed}) sampled in {sample_seconds:.0f} s; {grid.n_states} "
             f"squares of {layout.cell_size / args.per_cell:g}, {kept.sum()} with >= "
             f"{args.min_count} states",
             f"{'f learned over':<16}{'|cos| with the Fiedler vector':>32}{'train s':>10}"]
    results = {}
    for name, columns in INPUTS.items():
        f, stats = train_eigenfunction(data, EigenConfig(eta=1.0), seed=args.seed,
                                       columns=columns)
        means, _ = cell_means(f(data.obs), squares, grid.n_states)
        cosine = eigenspace_cosine(means[kept], fiedler.eigenspace[kept])
        results[name] = {"cosine": cosine, "seconds": stats["seconds"]}
        lines.append(f"{name:<16}{cosine:>32.3f}{stats['seconds']:>10.0f}")
    print("\n".join(lines))
    if args.out:
        from common import write_results  # benchmarks/ is on sys.path when run as a script

        write_results(args.out, results=results, table="\n".join(lines),
                      meta={"episodes": args.episodes, "steps": args.steps,
                            "per_cell": args.per_cell, "min_count": args.min_count,
                            "seed": args.seed, "transitions": data.size,
                            "squares": grid.n_states, "squares_kept": int(kept.sum())})
    return 0


if __name__ == "__main__":
    sys.exit(main())
