"""Which end of f PointFall's online sets take, by orientation rule, on saved agent data.

Reads the data each option of an online agent was built from (`point_fall_online_data.py
--save-data DIR`), learns f on it as the run does (its eigen settings and f inputs), and
prints per file: f's median over the states with the block dropped, over those with the
robot in the chasm and the block on its platform (fallen), and at the trajectories' starts;
then what the k = 10 set holds when f is oriented "away" (by f's median, Algorithm 1's
default) and "distant" (by f's distance from the starts, `covering.options.distant_needs_flip`).

    cd benchmarks && python point_fall_orientation.py /tmp/falldata/*.npz \
        --out ../docs/results/point_fall_orientation.json
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402
from common import report  # noqa: E402
from point_fall_f import BLOCK_Z, DROPPED_BELOW, robot_in_chasm  # noqa: E402
from point_fall_online_data import fall_run, load_option_data  # noqa: E402

torch.set_num_threads(1)


def one_file(path: Path, eigen, f_inputs: str, k: float) -> dict:
    from covering.eigenfunction import train_eigenfunction
    from covering.options import (
        distant_needs_flip,
        needs_flip,
        percentile_threshold,
        segment_starts,
    )
    from covering.point_discovery import f_columns

    _, _, data = load_option_data(path)
    f, _ = train_eigenfunction(data, eigen, seed=1,
                               columns=f_columns(f_inputs, data.obs.shape[1]))
    values = f(data.obs)
    at_starts = values[segment_starts(data)]
    dropped = data.obs[:, BLOCK_Z] < DROPPED_BELOW
    fallen = robot_in_chasm(data.obs) & ~dropped
    row = {"transitions": data.size, "dropped_share": float(dropped.mean()),
           "fallen_share": float(fallen.mean()),
           "f_dropped": float(np.median(values[dropped])) if dropped.any() else None,
           "f_fallen": float(np.median(values[fallen])) if fallen.any() else None,
           "f_starts": float(np.mean(at_starts))}
    for rule, flip in (("away", needs_flip(values, at_starts)),
                       ("distant", distant_needs_flip(values, at_starts, k))):
        oriented = -values if flip else values
        in_set = oriented < percentile_threshold(oriented, k)
        row[f"{rule}_set_dropped"] = float(dropped[in_set].mean())
        row[f"{rule}_set_fallen"] = float(fallen[in_set].mean())
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="+", type=Path, help="npz files from --save-data")
    parser.add_argument("--spec", default="point-online-ablation")
    parser.add_argument("--agent", default="dco-online-3-bc-late")
    parser.add_argument("--out")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    config = fall_run(args.spec, args.agent).config
    k = config.discovery.k
    results, lines = {}, [
        "| data | block dropped | fallen | f: dropped, fallen (medians), starts (mean) | "
        "away set: dropped, fallen | distant set: dropped, fallen |",
        "|---|---:|---:|---|---|---|"]

    def fmt(x):
        return "-" if x is None else f"{x:.2f}"

    for path in args.files:
        r = results[path.stem] = one_file(path, config.eigen, config.discovery.f_inputs, k)
        lines.append(f"| {path.stem} | {r['dropped_share']:.3f} | {r['fallen_share']:.3f} | "
                     f"{fmt(r['f_dropped'])}, {fmt(r['f_fallen'])}, {fmt(r['f_starts'])} | "
                     f"{r['away_set_dropped']:.3f}, {r['away_set_fallen']:.3f} | "
                     f"{r['distant_set_dropped']:.3f}, {r['distant_set_fallen']:.3f} |")
    report(args.out, args.json, results, {"spec": args.spec, "agent": args.agent, "k": k,
                                          "f": "train_eigenfunction(seed=1)"}, "\n".join(lines))


if __name__ == "__main__":
    main()
