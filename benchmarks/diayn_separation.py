"""DIAYN learns what it should: at the full pretraining budget (300 episodes of 1000 steps), 3
skills' state distributions separate, so the discriminator tells them apart on fresh episodes
(held-out accuracy >= 0.9 against a chance of 1/3). Per seed: the accuracy, overall and per
skill, the updates and the seconds of pretraining (issue 12's budget: at most 5 minutes in
Pinball, 15 in a point task, on the 2-core machine). `--plot` draws the first seed's skills.

    python benchmarks/diayn_separation.py --env covering/PinballEmpty-v0 --seeds 0 1 2 \
        --out docs/results/diayn_separation.json --plot docs/results/diayn/separation.png
    python benchmarks/diayn_separation.py --env covering/PointMaze-v0 --seeds 0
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

torch.set_num_threads(1)


def draw_map(env_id: str):
    """A function drawing `env_id`'s map on an axis (Pinball or a point task)."""
    import gymnasium as gym

    from covering.envs.point.env import PointEnv

    env = gym.make(env_id).unwrapped
    if isinstance(env, PointEnv):
        from covering.experiments.point_figures import draw_layout

        return lambda ax: (draw_layout(env.layout, ax), ax.set_aspect("equal"))
    from covering.plots import pinball_axes

    return lambda ax: pinball_axes(env.config, ax)


def main() -> None:
    from covering.config import POINT_DIAYN, DIAYNConfig, to_dict
    from covering.diayn import gym_env_parts, pretrain, skill_walks

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="covering/PinballEmpty-v0")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--out", help="write the results here (JSON)")
    parser.add_argument("--plot", help="draw the first seed's skill walks here (PNG)")
    parser.add_argument("--target-entropy", type=float, default=None,
                        help="discrete SAC's target entropy, a fraction of log |A| "
                             "(default: the config's)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    config = POINT_DIAYN if args.env.startswith("covering/Point") else DIAYNConfig()
    if args.target_entropy is not None:
        config = dataclasses.replace(config, sac=dataclasses.replace(
            config.sac, target_entropy=args.target_entropy))
    make_env, low, high = gym_env_parts(args.env, config.steps)
    results, lines = {}, ["| seed | held-out accuracy | per skill | updates | seconds |",
                          "|---:|---:|---|---:|---:|"]
    first = None
    for seed in args.seeds:
        started = time.perf_counter()
        skills = pretrain(make_env, low, high, config, seed, env_name=args.env)
        training = {**skills.training, "wall_seconds": time.perf_counter() - started}
        results[str(seed)] = training
        lines.append(f"| {seed} | {training['discriminator_accuracy']:.3f} | "
                     + ", ".join(f"{a:.2f}" for a in training["skill_accuracy"])
                     + f" | {training['updates']} | {training['seconds']:.0f} |")
        first = first or skills
    accuracies = [r["discriminator_accuracy"] for r in results.values()]
    seconds = [r["seconds"] for r in results.values()]
    lines.append(f"\nmean accuracy {np.mean(accuracies):.3f} (chance {1 / config.skills:.3f}), "
                 f"{sum(a >= 0.9 for a in accuracies)} of {len(accuracies)} seeds >= 0.9; "
                 f"pretraining {np.mean(seconds):.0f} s a seed (max {np.max(seconds):.0f})")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        from matplotlib.figure import Figure

        from covering.plots import plot_skill_walks, save_figure

        walks, labels = skill_walks(first, [make_env() for _ in range(config.parallel)], 5,
                                    config.steps, np.random.default_rng([args.seeds[0], 41]))
        fig = Figure(figsize=(4.2, 4.4))
        ax = fig.add_subplot()
        plot_skill_walks(walks, labels, draw_map(args.env), ax)
        ax.set_title(f"{args.env}, seed {args.seeds[0]}: 5 walks per skill\nheld-out accuracy "
                     f"{accuracies[0]:.2f}", fontsize=9)
        save_figure(fig, args.plot)
    report(args.out, args.json, results, {"env": args.env, "config": to_dict(config)},
           "\n".join(lines))


if __name__ == "__main__":
    main()
