"""The `point` task: the paper's point-task experiment offline (Section 4.1, Figure 3f-h), one
run per seed and task.

    dco:              discover options offline (`covering.point_discovery`: Algorithm 1 with
                      DDPG option policies), then learn the task with primitives plus options;
    flat:             learn the task with primitives only;
    base-pretrained:  flat, first trained on the task reward for as many episodes as discovery
                      sampled (options x discovery episodes), then evaluated the same way.

The high level is a double DQN (the paper's Appendix A.2) over `PRIMITIVES`, a fixed set of
the robot's actions, plus the options. The paper does not say how a DQN picks a continuous
primitive; these six are HIRO's extremes: full speed ahead, ahead while turning either way at
the largest turn, turning on the spot either way, and full speed back. The flat agent uses the
same six. metrics.csv holds each episode's return; the summary adds, per option, how often it
reached its termination set from the start (20 tries) and in the agent's own runs.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

from covering.config import PointRunConfig
from covering.experiments.learning import learn_task
from covering.experiments.registry import Task, register

PRIMITIVES = ((1.0, 0.0), (1.0, 0.25), (1.0, -0.25), (0.0, 0.25), (0.0, -0.25), (-1.0, 0.0))
ENV_IDS = {"maze": "covering/PointMaze-v0", "push": "covering/PointPush-v0",
           "fall": "covering/PointFall-v0"}


def point_task(config: PointRunConfig, seed: int, ctx) -> dict:
    """Discover options (dco) or pretrain (base-pretrained), then learn the point task."""
    from covering.agent import HierarchicalAgent
    from covering.envs.point.env import observation_bounds
    from covering.envs.point.layouts import LAYOUTS
    from covering.learners.dqn import DQNHighLevel
    from covering.point_discovery import discover_point_options, point_reach_trials

    layout = LAYOUTS[config.task]
    observe_block = config.observe_block and bool(layout.block_axes)
    env = gym.make(ENV_IDS[config.task], max_episode_steps=config.max_steps,
                   **({"observe_block": True} if observe_block else {}))
    rng = np.random.default_rng([seed, 11])
    summary: dict = {}
    options = ()
    started = time.perf_counter()
    if config.method == "dco":
        found = discover_point_options(config.options, config.task, discovery=config.discovery,
                                       eigen=config.eigen, ddpg=config.ddpg, seed=seed,
                                       observe_block=observe_block, log=ctx.log)
        options = tuple(d.option for d in found)
        for i, option in enumerate(options):
            trials = point_reach_trials(config.task, option, np.random.default_rng([seed, 13, i]),
                                        observe_block=observe_block)
            reached = trials.steps[trials.reached]
            summary[f"option{i + 1}_reach_rate"] = float(trials.reached.mean())
            summary[f"option{i + 1}_reach_steps_median"] = (
                float(np.median(reached)) if len(reached) else None)
        summary["thresholds"] = [o.threshold for o in options]
    low, high = observation_bounds(layout, observe_block, config.max_steps)
    agent = HierarchicalAgent(DQNHighLevel(low, high, len(PRIMITIVES) + len(options), config.dqn,
                                           seed=int(rng.integers(2**31)),
                                           capacity=config.replay),
                              [np.array(p) for p in PRIMITIVES], options)
    pretraining = (config.options * config.discovery.episodes
                   if config.method == "base-pretrained" else 0)
    summary.update(learn_task(env, agent, rng, ctx, episodes=config.episodes, seed=seed,
                              pretraining=pretraining, started=started))
    return summary


register(Task("point", PointRunConfig, point_task,
              columns=("episode", "episode_return", "steps", "goal"), key="mean_return",
              metrics=("mean_return", "final_return", "goal_rate",
                       *(f"option{i}_{k}" for i in (1, 2, 3)
                         for k in ("reach_rate", "picked", "reached_fraction",
                                   "mean_duration"))),
              timing=("seconds", "pretraining_seconds"),
              curves=(("episode", "episode_return"),)))
