"""Option 1 in a point task (Algorithm 1 with DDPG): sample the paper's data (200 episodes of
2000 uniformly random steps from the start), learn f (eta 1), build the option at k = 10 and
train its DDPG policy off-policy, then run it 20 times from the start with 5% random actions.
The issue asks that it reach its termination set in >= 80% of those tries.

    python benchmarks/point_option.py --task maze [--reward goal|pseudo] [--target-noise 0.2]
        [--episodes 200] [--steps 2000] [--train-steps 20000] [--seed 0] [--out FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from covering.config import DDPGConfig, EigenConfig, PointDiscoveryConfig  # noqa: E402
from covering.eigenfunction import train_eigenfunction  # noqa: E402
from covering.options import build_option  # noqa: E402
from covering.point_discovery import (  # noqa: E402
    TIME_COLUMN,
    f_columns,
    option_learner,
    point_reach_trials,
    sample_point,
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="maze", choices=("maze", "push", "fall"))
    parser.add_argument("--reward", default="goal", choices=("goal", "pseudo"))
    parser.add_argument("--target-noise", type=float, default=0.0)
    parser.add_argument("--k", type=float, default=10.0)
    parser.add_argument("--f-inputs", default="without-time",
                        choices=("without-time", "observation", "position"))
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--train-steps", type=int, default=20000)
    parser.add_argument("--cap", type=int, default=500, help="option duration cap")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="also write the results (JSON) here")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    observe_block = args.task != "maze"
    rng = np.random.default_rng(args.seed)
    started = time.perf_counter()
    data = sample_point(args.task, args.episodes, args.steps, rng, observe_block=observe_block)
    sample_s = time.perf_counter() - started
    f, stats = train_eigenfunction(data, EigenConfig(eta=1.0), seed=args.seed,
                                   columns=f_columns(args.f_inputs, data.obs.shape[1]))
    values = f(data.obs)   # as learned, before the orientation: what f follows
    correlations = {f"corr_f_{name}": float(np.corrcoef(values, column)[0, 1])
                    for name, column in (("time", data.obs[:, TIME_COLUMN]),
                                         ("x", data.obs[:, 0]))}
    config = dataclasses.replace(DDPGConfig(), target_noise=args.target_noise,
                                 train_steps=args.train_steps)
    learner = option_learner(data, PointDiscoveryConfig(option_reward=args.reward), config)
    started = time.perf_counter()
    option, f = build_option(data, f, args.k, learner, start_obs=data.obs[:1], rng=rng,
                             reward=args.reward, max_steps=args.cap)
    fit_s = time.perf_counter() - started
    in_set = option.termination(data.obs)
    trials = point_reach_trials(args.task, option, np.random.default_rng(args.seed + 1),
                                observe_block=observe_block)
    reached_steps = trials.steps[trials.reached]
    result = {
        "task": args.task, "reward": args.reward, "target_noise": args.target_noise,
        "f_inputs": args.f_inputs,
        "transitions": data.size, "sample_seconds": sample_s, "f_seconds": stats["seconds"],
        "fit_seconds": fit_s, "final_loss": option.policy.info["final_loss"],
        "set_centre": data.obs[in_set, :2].mean(axis=0).tolist(),
        "reach_rate": float(trials.reached.mean()),
        "reach_steps_median": float(np.median(reached_steps)) if len(reached_steps) else None,
        "data_max_y": float(data.obs[:, 1].max()), "data_max_x": float(data.obs[:, 0].max()),
        **correlations}
    print(" ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}"
                   for k, v in result.items()))
    if args.out:
        from common import write_results  # benchmarks/ is on sys.path when run as a script

        write_results(args.out, results=result, meta=vars(args))
    return 0


if __name__ == "__main__":
    sys.exit(main())
