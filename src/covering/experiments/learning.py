"""What the domain tasks share once their agent exists: pretraining on the reward
(base-pretrained), then the episodes of learning the task, each recorded in metrics.csv, with
online discovery adding options on the way (dco-online)."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from covering.io import atomic_write_csv

OPTION_COLUMNS = ("episode", "option", "picked", "reached", "cut", "steps")
"""options.csv: per episode and option, its picks, arrivals in its termination set, runs cut
short by the goal or the time limit, and primitive steps run."""


def learn_task(env, agent, rng: np.random.Generator, ctx, *, episodes: int, seed: int,
               pretraining: int, started: float, online=None, pick_row=None) -> dict:
    """`pretraining` episodes on the reward (not recorded), then `episodes` recorded ones
    (episode, return, steps, goal, options held), while `online` (a
    `covering.online.OnlineDiscovery`, or None) builds options between decisions. Writes each
    episode's option records to options.csv where the run has a directory, and with
    `pick_row` (a `covering.agent.Pick` -> dict of columns) one row per option run to
    picks.csv, beginning with the episode. Returns the
    summary: pretraining and total seconds since `started`, pretraining's mean return and goal
    rate, the recorded episodes' mean and final (last 10) returns,
    the goal rate, each option's record, and online discovery's."""
    from covering.agent import run_episode

    pretrained = [run_episode(env, agent, rng, seed=seed if i == 0 else None)
                  for i in range(pretraining)]   # seeded, as the recorded episodes are below
    summary = {"pretraining_seconds": time.perf_counter() - started}
    if pretrained:
        ctx.log(f"pretrained on the reward for {pretraining} episodes")
        summary.update(
            pretraining_return=float(np.mean([r.episode_return for r in pretrained])),
            pretraining_goal_rate=float(np.mean([r.terminated for r in pretrained])))
    between = None
    if online is not None:
        env, between = online.wrap(env), online.between
    returns, goals, option_rows, pick_rows = [], [], [], []
    if pick_row is not None:
        agent.picks = []
    env.reset(seed=seed)
    for episode in range(episodes):
        before = [dataclasses.astuple(r) for r in agent.records]
        result = run_episode(env, agent, rng, between=between)
        returns.append(result.episode_return)
        goals.append(result.terminated)
        ctx.record(episode=episode + 1, episode_return=result.episode_return,
                   steps=result.steps, goal=int(result.terminated), options=len(agent.options))
        for i, record in enumerate(agent.records):
            now = dataclasses.astuple(record)
            old = before[i] if i < len(before) else (0,) * len(now)
            option_rows.append((episode + 1, i + 1,
                                *(a - b for a, b in zip(now, old, strict=True))))
        if pick_row is not None:
            pick_rows += [{"episode": episode + 1, **pick_row(p)} for p in agent.picks]
            agent.picks.clear()
        if (episode + 1) % 10 == 0:
            ctx.log(f"episode {episode + 1}: mean return of the last 10 "
                    f"{np.mean(returns[-10:]):.3f}, goal rate {np.mean(goals[-10:]):.1f}")
    summary.update({
        "mean_return": float(np.mean(returns)),
        "final_return": float(np.mean(returns[-10:])),
        "last100_return": float(np.mean(returns[-100:])),
        "goal_rate": float(np.mean(goals)),
        "seconds": time.perf_counter() - started,
    })
    for i, record in enumerate(agent.option_summary()):
        summary.update({f"option{i + 1}_{k}": v for k, v in record.items()})
    if online is not None:
        summary.update(online.summary())
    if ctx.directory is not None and option_rows:
        write_option_rows(ctx.directory / "options.csv", option_rows)
    if ctx.directory is not None and pick_rows:
        atomic_write_csv(ctx.directory / "picks.csv", tuple(pick_rows[0]),
                         [tuple(r.values()) for r in pick_rows])
    if pick_row is not None:
        agent.picks = None
    return summary


def write_option_rows(path, rows) -> None:
    """options.csv (`OPTION_COLUMNS`), written atomically."""
    atomic_write_csv(path, OPTION_COLUMNS, rows)
