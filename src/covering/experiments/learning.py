"""What the domain tasks share once their agent exists: pretraining on the reward
(base-pretrained), then the episodes of learning the task, each recorded in metrics.csv."""

from __future__ import annotations

import time

import numpy as np


def learn_task(env, agent, rng: np.random.Generator, ctx, *, episodes: int, seed: int,
               pretraining: int, started: float) -> dict:
    """`pretraining` episodes on the reward (not recorded), then `episodes` recorded ones
    (episode, return, steps, goal). Returns the summary: pretraining and total seconds since
    `started`, mean and final (last 10) returns, the goal rate, and each option's record."""
    from covering.agent import run_episode

    for _ in range(pretraining):
        run_episode(env, agent, rng)
    if pretraining:
        ctx.log(f"pretrained on the reward for {pretraining} episodes")
    summary = {"pretraining_seconds": time.perf_counter() - started}
    returns, goals = [], []
    env.reset(seed=seed)
    for episode in range(episodes):
        result = run_episode(env, agent, rng)
        returns.append(result.episode_return)
        goals.append(result.terminated)
        ctx.record(episode=episode + 1, episode_return=result.episode_return,
                   steps=result.steps, goal=int(result.terminated))
        if (episode + 1) % 10 == 0:
            ctx.log(f"episode {episode + 1}: mean return of the last 10 "
                    f"{np.mean(returns[-10:]):.3f}, goal rate {np.mean(goals[-10:]):.1f}")
    summary.update({
        "mean_return": float(np.mean(returns)),
        "final_return": float(np.mean(returns[-10:])),
        "goal_rate": float(np.mean(goals)),
        "seconds": time.perf_counter() - started,
    })
    for i, record in enumerate(agent.option_summary()):
        summary.update({f"option{i + 1}_{k}": v for k, v in record.items()})
    return summary
