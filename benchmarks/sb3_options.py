"""Stable-Baselines3's DQN with deep covering options against without, at one budget of
primitive steps (issue 14's proof that the options work outside this package).

Per seed: `covering.discover(ENV, 3, seed=seed)` (the generic path and its defaults), then
SB3's DQN (rl-baselines3-zoo's MountainCar-v0 settings, or PINBALL_DQN) learns on the plain
environment and on `covering.OptionsWrapper(env, options, unavailable="step")` for the same
--steps primitive steps (an option's run counts all its steps; the wrapper's episodes keep the
inner time limit). The agents (--agents):

    flat        DQN on the plain environment
    dco         DQN on the wrapper as SB3 has it: its schedules (epsilon) run on decisions, so
                over the same primitive steps epsilon decays later, and every transition
                bootstraps by gamma, an option's k steps too (the wrapper's own gamma, 0.99,
                discounts within the option)
    dco-clock   the schedules on the primitive-step clock (`PrimitiveClockDQN`), the
                wrapper's gamma the learner's
    dco-smdp    dco-clock, and each transition bootstrapped by gamma^k
                (`covering.sb3.SMDPReplayBuffer`): SMDP Q-learning

learning_starts, train_freq and target_update_interval count decisions in every agent (one
transition, one decision): with options, the first updates come after more primitive steps,
and there are fewer updates per primitive step, as many per transition.

For flat, PrimitiveClockDQN is SB3's DQN exactly (one decision, one primitive step). Reported
per run: the primitive step at which an episode first reached the goal (the environment's
`terminated`), the training episodes that reached it, and the greedy policy's goal rate over
10 episodes after training.

    pip install 'covering-options[sb3]'
    python benchmarks/sb3_options.py --env MountainCar-v0 --seeds 0 1 2 3 4 --steps 50000 \
        --out docs/results/sb3_mountaincar.json
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

# rl-baselines3-zoo, hyperparams/dqn.yml, MountainCar-v0
ZOO_DQN = {"learning_rate": 4e-3, "batch_size": 128, "buffer_size": 10000,
           "learning_starts": 1000, "gamma": 0.98, "target_update_interval": 600,
           "train_freq": 16, "gradient_steps": 8, "exploration_fraction": 0.2,
           "exploration_final_eps": 0.07, "policy_kwargs": {"net_arch": [256, 256]}}
# Pinball has no zoo entry: SB3's DQN defaults for a small vector task (no Atari-sized buffer
# or target period), the paper's gamma, and the exploration schedule of the zoo's above
PINBALL_DQN = {"learning_rate": 5e-4, "batch_size": 64, "buffer_size": 100000,
               "learning_starts": 1000, "gamma": 0.99, "target_update_interval": 1000,
               "train_freq": 4, "gradient_steps": 1, "exploration_fraction": 0.2,
               "exploration_final_eps": 0.05, "policy_kwargs": {"net_arch": [256, 256]}}
DQN_SETTINGS = {"MountainCar-v0": ZOO_DQN, "covering/Pinball-v0": PINBALL_DQN}


AGENTS = ("flat", "dco", "dco-clock", "dco-smdp")


def primitive_clock_dqn():
    """SB3's DQN whose schedules (epsilon, the learning rate) advance with primitive steps,
    which the tracker counts, instead of decisions."""
    from stable_baselines3 import DQN

    class PrimitiveClockDQN(DQN):
        primitive_steps = 0

        def _update_current_progress_remaining(self, num_timesteps, total_timesteps):
            super()._update_current_progress_remaining(self.primitive_steps, total_timesteps)

    return PrimitiveClockDQN


def goal_tracker(budget: int):
    """An SB3 callback counting primitive steps (an option's `option_steps`) and episodes
    that reached the goal; it stops training at `budget` primitive steps."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Tracker(BaseCallback):
        def __init__(self):
            super().__init__()
            self.primitive_steps, self.first_goal, self.goals, self.episodes = 0, None, 0, 0

        def _on_step(self) -> bool:
            assert self.model.n_envs == 1, "the tracker counts one environment's steps"
            info = self.locals["infos"][0]
            self.primitive_steps += int(info.get("option_steps", 1))
            self.model.primitive_steps = self.primitive_steps
            if self.locals["dones"][0]:
                self.episodes += 1
                if not info.get("TimeLimit.truncated", False):
                    self.goals += 1
                    if self.first_goal is None:
                        self.first_goal = self.primitive_steps
            return self.primitive_steps < budget

    return Tracker()


def greedy_goal_rate(model, env, episodes: int, seed: int) -> float:
    reached = 0
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode)
        while True:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, _ = env.step(int(action))
            if terminated or truncated:
                reached += int(terminated)
                break
    return reached / episodes


def run(env_id: str, agent: str, options, seed: int, budget: int, settings: dict) -> dict:
    import gymnasium as gym
    import torch
    from stable_baselines3 import DQN

    import covering
    from covering.sb3 import SMDPReplayBuffer

    torch.set_num_threads(1)
    gamma = settings["gamma"] if agent in ("dco-clock", "dco-smdp") else 0.99

    def make():
        env = gym.make(env_id)
        return env if agent == "flat" else covering.OptionsWrapper(
            env, options, gamma=gamma, unavailable="step")

    started = time.perf_counter()
    learner = DQN if agent == "dco" else primitive_clock_dqn()
    extra = ({"replay_buffer_class": SMDPReplayBuffer,
              "replay_buffer_kwargs": {"gamma": settings["gamma"]}} if agent == "dco-smdp"
             else {})
    model = learner("MlpPolicy", make(), seed=seed, verbose=0, device="cpu", **settings,
                    **extra)
    tracker = goal_tracker(budget)
    model.learn(total_timesteps=budget, callback=tracker)
    return {"first_goal_step": tracker.first_goal, "goal_episodes": tracker.goals,
            "episodes": tracker.episodes, "primitive_steps": tracker.primitive_steps,
            "decisions": int(model.num_timesteps),
            "greedy_goal_rate": greedy_goal_rate(model, make(), 10, 10_000 + seed),
            "seconds": time.perf_counter() - started}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="MountainCar-v0")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--steps", type=int, default=50000, help="primitive steps per run")
    parser.add_argument("--options", type=int, default=3)
    parser.add_argument("--agents", nargs="+", choices=AGENTS, default=list(AGENTS))
    parser.add_argument("--epsilon", type=float, default=None,
                        help="a constant exploration rate instead of the settings' decay "
                             "from 1 (the paper's agents: 0.05)")
    parser.add_argument("--out", default=None)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    from common import report

    import covering

    if args.env not in DQN_SETTINGS:
        parser.error(f"no DQN settings for {args.env}: the benchmark has "
                     f"{', '.join(DQN_SETTINGS)}")
    settings = dict(DQN_SETTINGS[args.env])
    if args.epsilon is not None:
        if not 0 <= args.epsilon <= 1:
            parser.error(f"--epsilon must be in [0, 1], got {args.epsilon}")
        settings.update(exploration_initial_eps=args.epsilon,
                        exploration_final_eps=args.epsilon)

    rows = []
    for seed in args.seeds:
        started = time.perf_counter()
        options = covering.discover(args.env, args.options, seed=seed)
        discovery = time.perf_counter() - started
        for agent in args.agents:
            row = {"seed": seed, "agent": agent, **run(args.env, agent, options, seed, args.steps,
                                                       settings)}
            row["discovery_seconds"] = discovery if agent != "flat" else None
            rows.append(row)
            print(row, flush=True)

    def summary(label: str) -> dict:
        mine = [r for r in rows if r["agent"] == label]
        firsts = [r["first_goal_step"] for r in mine if r["first_goal_step"] is not None]
        return {"seeds_reaching_goal": len(firsts), "seeds": len(mine),
                "first_goal_step_median": float(np.median(firsts)) if firsts else None,
                "greedy_goal_rate_mean": float(np.mean([r["greedy_goal_rate"] for r in mine]))}

    labels = args.agents
    results = {"runs": rows, "summary": {label: summary(label) for label in labels}}
    lines = [f"SB3 DQN on {args.env}, {args.steps} primitive steps per run, seeds "
             f"{args.seeds}", "",
             "| seed | agent | first goal (primitive step) | training episodes at the goal | "
             "greedy goal rate (10) | decisions | seconds |", "|---:|---|---:|---:|---:|---:|---:|"]
    lines += [f"| {r['seed']} | {r['agent']} | {r['first_goal_step'] or '-'} | "
              f"{r['goal_episodes']} of {r['episodes']} | {r['greedy_goal_rate']:.1f} | "
              f"{r['decisions']} | {r['seconds']:.0f} |" for r in rows]
    lines += ["", "| agent | seeds that reached the goal | median first goal | mean greedy "
                  "goal rate |", "|---|---:|---:|---:|"]
    for label in labels:
        s = results["summary"][label]
        median = s["first_goal_step_median"]
        lines.append(f"| {label} | {s['seeds_reaching_goal']} of {s['seeds']} | "
                     f"{'-' if median is None else f'{median:.0f}'} | "
                     f"{s['greedy_goal_rate_mean']:.2f} |")
    report(args.out, args.json, results, {"env": args.env, "steps": args.steps,
                                          "seeds": args.seeds, "options": args.options,
                                          "agents": args.agents, "dqn": settings}, "\n".join(lines))


if __name__ == "__main__":
    main()
