"""OptionsWrapper's own cost per primitive step on Pinball, side by side with the inner env.

Five loops over the same primitive steps of `covering/PinballMedium-v0` (no time limit; a
reset where an episode ends), taking turns in one process, the best of --repeats each:

    env               the inner environment's step, uniformly random actions drawn in advance
    wrapper primitive the same actions through OptionsWrapper (3 options appended)
    option by hand    an option's steps with no wrapper: its policy (the next action drawn),
                      env.step, its termination (never; a cap of 100), nothing recorded
    wrapper option    the same option run by the wrapper, its primitive steps recorded
    ... and read      the same, with info["transitions"] read (stacked into arrays) each time

The wrapper's overhead per primitive step is what it adds to the inner env's step: (wrapper
primitive - env) / env for primitive actions, and (wrapper option - option by hand) / env for
an option's steps, whose policy and termination calls are the option's own cost (the issue's
target: at most 20%). Reading the transitions is the cost an intra-option learner pays on
top, reported apart.

    python benchmarks/wrapper_overhead.py --out docs/results/wrapper_overhead.json
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def timed(loop, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        started = time.perf_counter()
        loop()
        best = min(best, time.perf_counter() - started)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", default=None)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    import gymnasium as gym
    from common import report

    import covering
    from covering.options import Option

    actions = np.random.default_rng(0).integers(5, size=args.steps)
    cursor = {"i": 0}

    def drawn(obs: np.ndarray) -> np.ndarray:      # the policy: the next action drawn
        cursor["i"] += 1
        return actions[cursor["i"] % args.steps: cursor["i"] % args.steps + 1]

    def never(obs: np.ndarray) -> np.ndarray:
        return np.zeros(len(obs), dtype=bool)

    def always(obs: np.ndarray) -> np.ndarray:
        return np.ones(len(obs), dtype=bool)

    option = Option(initiation=always, termination=never, policy=drawn, max_steps=100)
    env = gym.make("covering/PinballMedium-v0").unwrapped   # no time limit: steps alike
    wrapped = covering.OptionsWrapper(env, [option] * 3)
    plain = [int(a) for a in actions]

    def run_env():
        env.reset(seed=0)
        for a in plain:
            if env.step(a)[2]:
                env.reset()

    def run_wrapper_primitive():
        wrapped.reset(seed=0)
        for a in plain:
            if wrapped.step(a)[2]:
                wrapped.reset()

    def run_option_by_hand():
        obs, _ = env.reset(seed=0)
        cursor["i"], steps = 0, 0
        while steps < args.steps:
            for _ in range(100):
                action = option.policy(obs[None])[0]
                obs, _, terminated, _, _ = env.step(action.item())
                steps += 1
                if option.termination(obs[None])[0] or terminated:
                    break
            if terminated:
                obs, _ = env.reset()

    def run_wrapper_option(read: bool = False):
        wrapped.reset(seed=0)
        cursor["i"], steps = 0, 0
        while steps < args.steps:
            _, _, terminated, _, info = wrapped.step(5)
            steps += info["option_steps"]
            if read:
                info["transitions"]["obs"]
            if terminated:
                wrapped.reset()

    loops = {"env": run_env, "wrapper primitive": run_wrapper_primitive,
             "option by hand": run_option_by_hand, "wrapper option": run_wrapper_option,
             "wrapper option, transitions read": lambda: run_wrapper_option(read=True)}
    seconds = {name: [] for name in loops}
    for _ in range(args.repeats):          # take turns, so drift hits all alike
        for name, loop in loops.items():
            seconds[name].append(timed(loop, 1))
    per_step = {k: min(v) / args.steps * 1e6 for k, v in seconds.items()}
    env_step = per_step["env"]
    results = {"us_per_primitive_step": per_step,
               "overhead_primitive": (per_step["wrapper primitive"] - env_step) / env_step,
               "overhead_option": (per_step["wrapper option"] - per_step["option by hand"])
               / env_step,
               "overhead_option_transitions_read":
               (per_step["wrapper option, transitions read"] - per_step["option by hand"])
               / env_step}
    table = "\n".join([
        f"OptionsWrapper on covering/PinballMedium-v0, {args.steps} primitive steps, best of "
        f"{args.repeats}",
        "| loop | us per primitive step |", "|---|---:|",
        *(f"| {k} | {v:.2f} |" for k, v in per_step.items()), "",
        f"wrapper's overhead per primitive step, over the env's step: primitive actions "
        f"{results['overhead_primitive']:+.0%}, an option's steps "
        f"{results['overhead_option']:+.0%} (transitions read: "
        f"{results['overhead_option_transitions_read']:+.0%})"])
    report(args.out, args.json, results, {"steps": args.steps, "repeats": args.repeats}, table)


if __name__ == "__main__":
    main()
