"""Uniform random play with and without deep covering options: how often it reaches the goal,
and where the options go (the diagnosis of `docs/results/sb3.md`: does random exploration
already find the goal, and do the options lead it there or elsewhere?).

Per seed: `covering.discover(ENV, 3, seed=seed)`, then --episodes episodes of uniform random
play over the primitives, and as many over the primitives and the options
(`covering.OptionsWrapper(..., unavailable="step")`), each episode to the environment's
time limit. Reported: the episodes that reached the goal (`terminated`), the primitive step
of the first, and for each option the share of its picks that reached its termination set.

    python benchmarks/random_play_options.py --env covering/Pinball-v0 --seeds 0 1 2 3 4 \
        --out docs/results/random_play_pinball.json
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def random_play(env, episodes: int, rng: np.random.Generator, n_primitives: int) -> dict:
    goals, first, steps = 0, None, 0
    picks = np.zeros(env.action_space.n)
    arrivals = np.zeros(env.action_space.n)
    for _ in range(episodes):
        env.reset(seed=int(rng.integers(2**31)))
        while True:
            action = int(rng.integers(env.action_space.n))
            _, _, terminated, truncated, info = env.step(action)
            steps += info.get("option_steps", 1)
            picks[action] += 1
            arrivals[action] += bool(info.get("option_reached", False))
            if terminated or truncated:
                break
        goals += int(terminated)
        if terminated and first is None:
            first = steps
    reached = arrivals[n_primitives:] / np.maximum(picks[n_primitives:], 1)
    return {"goal_episodes": goals, "episodes": episodes, "first_goal_step": first,
            "primitive_steps": steps, "option_arrival": reached.round(3).tolist()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="covering/Pinball-v0")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--options", type=int, default=3)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--out", default=None)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    import gymnasium as gym
    from common import report

    import covering

    rows = []
    for seed in args.seeds:
        options = covering.discover(args.env, args.options, seed=seed)
        plain = gym.make(args.env)
        n_primitives = int(plain.action_space.n)
        for label, env in (("primitives", plain), (f"primitives + {args.options} options",
                           covering.OptionsWrapper(gym.make(args.env), options,
                                                   unavailable="step"))):
            rng = np.random.default_rng([seed, 23])          # the same episodes' seeds
            rows.append({"seed": seed, "play": label,
                         **random_play(env, args.episodes, rng, n_primitives)})
            print(rows[-1], flush=True)
    lines = [f"Uniform random play on {args.env}, {args.episodes} episodes a seed", "",
             "| seed | play | episodes at the goal | first goal (primitive step) | "
             "options: share of picks that arrived |", "|---:|---|---:|---:|---|"]
    lines += [f"| {r['seed']} | {r['play']} | {r['goal_episodes']} of {r['episodes']} | "
              f"{r['first_goal_step'] or '-'} | "
              f"{', '.join(f'{a:.2f}' for a in r['option_arrival']) or '-'} |" for r in rows]
    report(args.out, args.json, {"runs": rows}, {"env": args.env, "seeds": args.seeds,
                                                 "episodes": args.episodes,
                                                 "options": args.options}, "\n".join(lines))


if __name__ == "__main__":
    main()
