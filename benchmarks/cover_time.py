"""Cover time of a uniformly random walk over primitives plus options: none, exact covering
options (point options along shortest paths) and deep covering options (dco), on grid maps.

Convention (specs/algorithm.md, "Cover time", as an agent): uniform start cell; each decision
is uniform over the 4 moves plus the options whose initiation set holds the current state; an
option runs to termination; every primitive step counts. Walks are capped at --max-steps and
censored walks are counted (their time is the cap, so the mean is then a lower bound).

dco options are discovered once per (map, k, seed) with the largest option count, iteratively
(after each option, resample with the options available, then relearn f), and the cover time
is measured with the first m of them for each m.

    python benchmarks/cover_time.py --out docs/results/cover_time.json
"""

from __future__ import annotations

import argparse
import sys
import time

from common import DEFAULT_WORKERS, run_jobs, write_results

MAPS = ("fourroom", "GridRoom-16")
OPTION_COUNTS = (1, 2, 4, 8)


def measure(map_name: str, k: float, seed: int, counts: tuple[int, ...], walks: int,
            max_steps: int) -> list[dict]:
    import torch

    torch.set_num_threads(1)
    from covering.config import DiscoveryConfig, OptionConfig
    from covering.cover_time import cover_time
    from covering.envs import load_map
    from covering.grid_discovery import discover_grid_options

    grid = load_map(map_name)
    started = time.perf_counter()
    found = discover_grid_options(grid, max(counts), option=OptionConfig(k=k),
                                  discovery=DiscoveryConfig(start="uniform"), seed=seed)
    discover_seconds = time.perf_counter() - started
    rows = []
    for m in counts:
        options = tuple(d.option for d in found[:m])
        ct = cover_time(grid, options, n_walks=walks, max_steps=max_steps, seed=seed)
        rows.append({"map": map_name, "method": "dco", "k": k, "seed": seed, "options": m,
                     "cover_time_mean": ct.mean, "ci95": list(ct.ci95),
                     "censored": ct.n_censored, "walks": ct.n_walks,
                     "termination_fraction": [float(d.option.termination.mean())
                                              for d in found[:m]],
                     "discover_seconds": discover_seconds})
    return rows


def exact_rows(map_name: str, counts: tuple[int, ...], walks: int, max_steps: int) -> list[dict]:
    from covering.cover_time import cover_time
    from covering.envs import load_map
    from covering.spectral import augmented_lambda2, cover_time_bound, covering_options

    grid = load_map(map_name)
    rows = []
    for m in (0, *[c for c in counts if c % 2 == 0]):
        options = covering_options(grid, m).options if m else ()
        ct = cover_time(grid, options, n_walks=walks, max_steps=max_steps, seed=0)
        lam = augmented_lambda2(grid, options)
        rows.append({"map": map_name, "method": "covering" if m else "none", "k": None,
                     "seed": 0, "options": m, "cover_time_mean": ct.mean,
                     "ci95": list(ct.ci95), "censored": ct.n_censored, "walks": ct.n_walks,
                     "lambda2": lam, "eq1_bound": cover_time_bound(grid.n_states, lam)})
    return rows


def table(rows: list[dict]) -> str:
    lines = ["| map | method | k | seed | options | cover time | 95% CI | censored | lambda_2 |"
             " termination fraction |",
             "|---|---|---:|---:|---:|---:|---|---:|---:|---|"]
    for r in rows:
        lam = f"{r['lambda2']:.4f}" if r.get("lambda2") is not None else "-"
        term = ", ".join(f"{t:.2f}" for t in r.get("termination_fraction", [])) or "-"
        lines.append(f"| {r['map']} | {r['method']} | {r['k'] if r['k'] is not None else '-'} | "
                     f"{r['seed']} | {r['options']} | {r['cover_time_mean']:.0f} | "
                     f"[{r['ci95'][0]:.0f}, {r['ci95'][1]:.0f}] | {r['censored']}/{r['walks']} "
                     f"| {lam} | {term} |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maps", nargs="+", default=list(MAPS))
    parser.add_argument("--ks", nargs="+", type=float, default=[5, 10, 30, 50])
    parser.add_argument("--seeds", type=int, default=2, help="dco discovery seeds for k = 30")
    parser.add_argument("--walks", type=int, default=1000)
    parser.add_argument("--max-steps", type=int, default=60_000)
    parser.add_argument("--workers", type=int, default=DEFAULT_WORKERS)
    parser.add_argument("--out", help="write the rows and the table as JSON here")
    args = parser.parse_args()

    started = time.perf_counter()
    rows = []
    for m in args.maps:
        rows += exact_rows(m, OPTION_COUNTS, args.walks, args.max_steps)
    jobs = []
    for m in args.maps:
        for k in args.ks:
            # the full 1..8 curve at the paper's k = 30; 1, 2, 4 for the k sweep
            counts = OPTION_COUNTS if k == 30 else (1, 2, 4)
            for seed in range(args.seeds if k == 30 else 1):
                jobs.append((m, k, seed, counts, args.walks, args.max_steps))
    for result in run_jobs(measure, jobs, args.workers):
        rows += result
        print("\n".join(table(result).splitlines()[2:]), flush=True)
    rows.sort(key=lambda r: (r["map"], r["method"] != "none", r["method"], r["k"] or 0,
                             r["seed"], r["options"]))
    text = table(rows)
    wall = time.perf_counter() - started
    print(text)
    print(f"\n{wall:.0f} s wall with {args.workers} workers")
    if args.out:
        write_results(args.out, workers=args.workers, wall_seconds=wall, table=text, rows=rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
