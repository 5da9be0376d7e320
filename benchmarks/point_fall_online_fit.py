"""Can PointFall's online bridge option be reached with more policy updates? Option 1 rebuilt
from saved agent data, as the online run builds it, at several TD3+BC update counts.

Reads the data an online agent built its option 1 from (`point_fall_online_data.py
--save-data DIR`: the agent's first 20 000 steps, which hold no options and so are the same
for every late agent of one seed), builds option 1 with the run's own settings and generator
(`covering.point_discovery.point_option`, generator (seed, 17, 0); `--agent` picks the
orientation and learner) and `ddpg.train_steps` set to each of `--updates`, and runs it 20
times from the start: how many arrive, how many of those with the block dropped into the
chasm (the bridge built), how many fell in.

    cd benchmarks && python point_fall_online_fit.py /tmp/falldata/seed1-option1.npz \
        /tmp/falldata/seed2-option1.npz --updates 5000 20000 \
        --out ../docs/results/point_fall_online_fit.json
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402
from common import report  # noqa: E402
from point_fall_f import BLOCK_Z, DROPPED_BELOW  # noqa: E402
from point_fall_online_data import fall_run, load_option_data  # noqa: E402

torch.set_num_threads(1)


def one_fit(path: Path, config, updates: int) -> dict:
    from covering.point_discovery import point_option, point_reach_trials

    seed, data = load_option_data(path)
    ddpg = dataclasses.replace(config.ddpg, train_steps=updates)
    rng = np.random.default_rng([seed, 17, 0])
    started = time.perf_counter()
    found = point_option(data, config.discovery, config.eigen, ddpg, rng, rng, 0, started)
    seconds = time.perf_counter() - started
    option = found.option
    dropped = data.obs[:, BLOCK_Z] < DROPPED_BELOW
    in_set = np.asarray(option.termination(data.obs), dtype=bool)
    trials = point_reach_trials("fall", option, np.random.default_rng([seed, 13, 0]),
                                observe_block=True)
    bridge = trials.final_obs[:, BLOCK_Z] < DROPPED_BELOW
    return {"seed": seed, "updates": updates, "seconds": seconds,
            "set_dropped_share": float(dropped[in_set].mean()) if in_set.any() else None,
            "reach_rate": float(trials.reached.mean()),
            "arrived_block_dropped": int((trials.reached & bridge).sum()),
            "runs_fell": int(trials.fell.sum())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="+", type=Path, help="option-1 npz files (--save-data)")
    parser.add_argument("--spec", default="point-online-ablation")
    parser.add_argument("--agent", default="dco-online-3-bc-late-distant")
    parser.add_argument("--updates", type=int, nargs="+", default=[5000, 20000])
    parser.add_argument("--out")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    config = fall_run(args.spec, args.agent).config
    results, lines = {}, [
        "| data | TD3+BC updates | set: block dropped | 20 runs from the start: reached | "
        "arrived with the block dropped | runs fallen | seconds |",
        "|---|---:|---:|---:|---:|---:|---:|"]
    for path in args.files:
        for updates in args.updates:
            r = results[f"{path.stem}-{updates}"] = one_fit(path, config, updates)
            share = "-" if r["set_dropped_share"] is None else f"{r['set_dropped_share']:.3f}"
            lines.append(f"| {path.stem} | {updates} | {share} | {r['reach_rate']:.2f} | "
                         f"{r['arrived_block_dropped']} | {r['runs_fell']} | "
                         f"{r['seconds']:.0f} |")
    report(args.out, args.json, results, {"spec": args.spec, "agent": args.agent},
           "\n".join(lines))


if __name__ == "__main__":
    main()
