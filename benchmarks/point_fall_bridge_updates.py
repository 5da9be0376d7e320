"""Does PointFall's offline bridge option reach its set more often with more TD3+BC updates?
Option 1 of a `point-offline` agent (default `dco-3-bridge-h64`) rebuilt exactly as its run
builds it: the same data (generator (seed, 7, 0)), the same f, and, as fit 0, the same policy
generator (seed, 8, 0), so fit 0 at the agent's own update count is the run's option. Fits
1, 2, ... draw the policy from (seed, 8, 0, fit). Each fit's option runs 20 times from the
start (5% random actions, as the run's own trials, from a generator of their own, (seed,
13)): how many arrive, how many of those with the block dropped into the chasm (the bridge
built), how many fell in.

    cd benchmarks && python point_fall_bridge_updates.py --seeds 2 3 --updates 20000 60000 \
        --fits 2 --out ../docs/results/point_fall_bridge_updates.json
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402
from common import report  # noqa: E402
from point_fall_f import BLOCK_Z, DROPPED_BELOW  # noqa: E402
from point_fall_online_data import fall_run  # noqa: E402

torch.set_num_threads(1)


def fits(seed: int, spec: str, agent: str, updates: list[int], n_fits: int) -> list[dict]:
    from covering.eigenfunction import train_eigenfunction
    from covering.options import build_option, segment_starts
    from covering.point_discovery import (
        f_columns,
        option_learner,
        point_reach_trials,
        sample_point,
    )

    config = fall_run(spec, agent, seed).config
    discovery = config.discovery
    started = time.perf_counter()
    rng = np.random.default_rng([seed, 7, 0])            # build_point_option's, index 0
    data = sample_point("fall", discovery.episodes, discovery.steps, rng, observe_block=True,
                        action_repeat=discovery.action_repeat)
    f, _ = train_eigenfunction(data, config.eigen, seed=int(rng.integers(2**31)),
                               columns=f_columns(discovery.f_inputs, data.obs.shape[1]))
    prepared = time.perf_counter() - started
    rows = []
    for count in updates:
        ddpg = dataclasses.replace(config.ddpg, train_steps=count)
        for fit in range(n_fits):
            policy_rng = np.random.default_rng([seed, 8, 0] if fit == 0 else [seed, 8, 0, fit])
            started = time.perf_counter()
            option, _ = build_option(data, f, discovery.k, option_learner(data, discovery, ddpg),
                                     orient=discovery.orient,
                                     start_obs=data.obs[segment_starts(data)], rng=policy_rng,
                                     reward=discovery.option_reward,
                                     max_steps=discovery.max_option_steps or None)
            seconds = time.perf_counter() - started
            trials = point_reach_trials("fall", option, np.random.default_rng([seed, 13]),
                                        observe_block=True)
            bridge = trials.final_obs[:, BLOCK_Z] < DROPPED_BELOW
            rows.append({"seed": seed, "updates": count, "fit": fit,
                         "reach_rate": float(trials.reached.mean()),
                         "arrived_bridge_built": int((trials.reached & bridge).sum()),
                         "runs_fell": int(trials.fell.sum()), "seconds": seconds,
                         "data_and_f_seconds": prepared})
            print(rows[-1], flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[3])
    parser.add_argument("--spec", default="point-offline")
    parser.add_argument("--agent", default="dco-3-bridge-h64")
    parser.add_argument("--updates", type=int, nargs="+", default=[20000, 60000])
    parser.add_argument("--fits", type=int, default=2, help="policy fits per update count")
    parser.add_argument("--out")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = [row for seed in args.seeds
            for row in fits(seed, args.spec, args.agent, args.updates, args.fits)]
    lines = ["| seed | TD3+BC updates | fit | 20 runs from the start: reached | of them with the "
             "bridge built | runs that fell | seconds |", "|---:|---:|---:|---:|---:|---:|---:|"]
    lines += [f"| {r['seed']} | {r['updates']} | {r['fit']} | {r['reach_rate']:.2f} | "
              f"{r['arrived_bridge_built']} | {r['runs_fell']} | {r['seconds']:.0f} |"
              for r in rows]
    report(args.out, args.json, {"rows": rows},
           {"spec": args.spec, "agent": args.agent, "fits": args.fits}, "\n".join(lines))


if __name__ == "__main__":
    main()
