"""Ablation of the eigenfunction defaults: the paper's Eq. 5 (d = 2) and fixed eta, against the
defaults (d = 3 with Rayleigh-Ritz, eta relative to the Rayleigh quotient), objective gdo.

    python benchmarks/eigen_ablation.py --out docs/results/eigen_ablation.json
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from common import DEFAULT_WORKERS, run_jobs, write_results

VARIANTS = {
    "default (d=3, eta 2 x Rayleigh)": {},
    "Eq. 5 (d=2), eta 2 x Rayleigh": {"d": 2},
    "Eq. 5 (d=2), fixed eta = 1 (paper)": {"d": 2, "eta_scale": "fixed", "eta": 1.0},
    "Eq. 5 (d=2), fixed eta = 0.02": {"d": 2, "eta_scale": "fixed", "eta": 0.02},
}
MAPS = ("fourroom", "GridRoom-16", "GridRoom-64")


def one_run(map_name: str, variant: str, seed: int) -> dict:
    import torch

    torch.set_num_threads(1)
    from covering.commands import run_eigen
    from covering.config import EigenConfig
    from covering.envs import load_map

    result = run_eigen(load_map(map_name), eigen=EigenConfig(**VARIANTS[variant]), seed=seed)
    return {**result, "variant": variant}


def table(records: list[dict]) -> str:
    lines = ["| variant | " + " | ".join(MAPS) + " |", "|---|" + "---|" * len(MAPS)]
    for variant in VARIANTS:
        cells = []
        for m in MAPS:
            cos = np.array([r["cosine"] for r in records
                            if r["variant"] == variant and r["map"] == m])
            cells.append(f"{cos.mean():.4f} (min {cos.min():.4f}, n={cos.size})"
                         if cos.size else "-")
        lines.append(f"| {variant} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--workers", type=int, default=DEFAULT_WORKERS)
    parser.add_argument("--out")
    args = parser.parse_args()
    jobs = [(m, v, s) for m in MAPS for v in VARIANTS for s in range(args.seeds)
            if m != "GridRoom-64" or "fixed" not in v]   # the fixed-eta rows: small maps only
    started = time.perf_counter()
    records = []
    for record in run_jobs(one_run, jobs, args.workers):
        records.append(record)
        print(f"{record['map']:<12} {record['variant']:<36} seed {record['seed']}: "
              f"|cos| {record['cosine']:.4f}", flush=True)
    wall = time.perf_counter() - started
    text = table(records)
    print(text)
    if args.out:
        write_results(args.out, workers=args.workers, wall_seconds=wall, table=text,
                      runs=sorted(records, key=lambda r: (r["map"], r["variant"], r["seed"])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
