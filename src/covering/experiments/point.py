"""The `point` task: the paper's point-task experiments offline (Section 4.1, Figure 3f-h) and
online (Section 4.2, Figure 3j-l), one run per seed and task.

    dco:              discover options offline (`covering.point_discovery`: Algorithm 1 with
                      DDPG option policies), then learn the task with primitives plus options;
    flat:             learn the task with primitives only;
    base-pretrained:  flat, first trained on the task reward for as many episodes as discovery
                      sampled (options x discovery episodes), then evaluated the same way;
    dco-online:       learn the task from primitives alone while options are built from the
                      agent's own transitions (`covering.online`);
    diayn:            pretrain DIAYN's skills without reward (`covering.diayn`, continuous
                      SAC; once per seed and task, through the cache), then learn the task
                      with primitives plus the first `options` skills as options.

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


def point_figure4_data(task: str, options, rng: np.random.Generator, directory, *,
                       observe_block: bool, steps: int = 2000, tries: int = 20) -> dict:
    """The Figure 4e-g data, saved as .npy, and the numbers it gives: 10 walks of the uniform
    random behaviour without options, 5 more with option 1 (beside the first 5 without), how
    far along the corridor each set gets (path distance from the start; not in PointFall,
    whose chasm cuts the free space), and each option's runs from the start."""
    from covering.envs.point.layouts import LAYOUTS
    from covering.io import save_arrays
    from covering.point_discovery import (
        farthest_along,
        point_reach_trials,
        sample_point,
        walk_positions,
    )

    def walks(with_options, n):
        data = sample_point(task, n, steps, rng, options=with_options,
                            observe_block=observe_block)
        return walk_positions(data, steps)

    without, with_first = walks((), 10), walks(options[:1], 5)
    arrays = {"walks_without_options": without,
              "walks_with_first_option": np.concatenate([without[:5], with_first])}
    summary: dict = {}
    layout = LAYOUTS[task]
    if "C" not in "".join(layout.rows):
        summary["corridor_without_5"] = float(farthest_along(layout, without[:5]).mean())
        summary["corridor_with_5"] = float(farthest_along(layout, with_first).mean())
        summary["corridor_without_10"] = float(farthest_along(layout, without).mean())
    for i, option in enumerate(options):
        trials = point_reach_trials(task, option, rng, tries=tries, observe_block=observe_block)
        arrays[f"option_{i}_tries"] = trials.positions
        arrays[f"option_{i}_reached"] = trials.reached
        reached = trials.steps[trials.reached]
        summary[f"option{i + 1}_reach_rate"] = float(trials.reached.mean())
        summary[f"option{i + 1}_reach_steps_median"] = (
            float(np.median(reached)) if len(reached) else None)
    if directory is not None:
        save_arrays(directory / "figure4", arrays)
    return summary


def point_task(config: PointRunConfig, seed: int, ctx) -> dict:
    """Discover options (dco) or pretrain (base-pretrained), then learn the point task; or
    learn it while discovering options from the agent's own transitions (dco-online)."""
    from covering.agent import HierarchicalAgent
    from covering.envs.point.env import observation_bounds
    from covering.envs.point.layouts import LAYOUTS
    from covering.learners.dqn import DQNHighLevel
    from covering.online import OnlineDiscovery
    from covering.options import capped
    from covering.point_discovery import (
        discover_point_options,
        point_env_name,
        point_online_builder,
        point_policy_record,
    )
    from covering.saved_options import save_options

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
                                       observe_block=observe_block, log=ctx.log,
                                       cache=ctx.cache)
        options = tuple(d.option for d in found)
        if ctx.directory is not None:
            save_options(ctx.directory / "options", found,
                         env=point_env_name(config.task, observe_block), basis=None,
                         policy=point_policy_record(config.discovery, config.ddpg))
        summary.update(point_figure4_data(config.task, options,
                                          np.random.default_rng([seed, 13]), ctx.directory,
                                          observe_block=observe_block,
                                          steps=config.discovery.steps))
        summary["thresholds"] = [o.threshold for o in options]
        if config.option_steps:
            options = tuple(capped(o, config.option_steps) for o in options)
    if config.method == "diayn":
        options, record = point_skill_options(config, observe_block, seed, ctx)
        summary.update(record)
    low, high = observation_bounds(layout, observe_block, config.max_steps)
    agent = HierarchicalAgent(DQNHighLevel(low, high, len(PRIMITIVES) + len(options), config.dqn,
                                           seed=int(rng.integers(2**31)),
                                           capacity=config.replay),
                              [np.array(p) for p in PRIMITIVES], options)
    pretraining = (config.options * config.discovery.episodes
                   if config.method == "base-pretrained" else 0)
    online = None
    if config.method == "dco-online":
        build = point_online_builder(config.discovery, config.eigen, config.ddpg, seed,
                                     log=ctx.log)
        if config.option_steps:
            build = capped_builder(build, config.option_steps)
        online = OnlineDiscovery(agent, build, config.options, config.online, started=started)
    summary.update(learn_task(env, agent, rng, ctx, episodes=config.episodes, seed=seed,
                              pretraining=pretraining, started=started, online=online,
                              pick_row=point_pick_row))
    if online is not None and online.found:
        summary["thresholds"] = [d.option.threshold for d in online.found]
        if ctx.directory is not None:
            save_options(ctx.directory / "options", online.found,
                         env=point_env_name(config.task, observe_block), basis=None,
                         policy=point_policy_record(config.discovery, config.ddpg))
            summary.update(point_figure4_data(config.task, tuple(d.option for d in online.found),
                                              np.random.default_rng([seed, 13]), ctx.directory,
                                              observe_block=observe_block,
                                              steps=config.discovery.steps))
    return summary


def point_skill_options(config: PointRunConfig, observe_block: bool, seed: int, ctx
                        ) -> tuple[tuple, dict]:
    """DIAYN's skills in the point task, pretrained (or read from the cache), as the first
    `config.options` options (cut at `option_steps` where set), and what the run reports of
    them."""
    from covering.diayn import pretrain_cached, skill_record
    from covering.envs.point.env import PointEnv, observation_bounds
    from covering.options import capped
    from covering.point_discovery import point_env_name

    def make_env():
        return PointEnv(config.task, observe_block=observe_block)

    low, high = observation_bounds(make_env().layout, observe_block, config.diayn.steps)
    skills = pretrain_cached(make_env, low, high, config.diayn, seed,
                             env_name=point_env_name(config.task, observe_block),
                             env_parts={"task": config.task, "observe_block": observe_block},
                             cache=ctx.cache, log=ctx.log)
    options = skills.options(config.options, seed)
    if config.option_steps:
        options = tuple(capped(o, config.option_steps) for o in options)
    envs = [make_env() for _ in range(config.diayn.parallel)]
    return options, skill_record(skills, envs, seed, ctx.directory)


def point_pick_row(pick) -> dict:
    """picks.csv's row for one option run (`covering.agent.Pick`): where the robot (and the
    block, x y z, where it is observed) stood when the option started and ended, and whether the
    robot had fallen into the chasm by then (PointFall; always 0 elsewhere)."""
    from covering.envs.point.env import OBS_SIZE

    row = {"option": pick.option, "at_step": pick.at_step, "steps": pick.steps,
           "reached": int(pick.reached), "cut": int(pick.cut)}
    for when, obs, info in (("start", pick.start_obs, pick.start_info),
                            ("end", pick.end_obs, pick.end_info)):
        row[f"{when}_x"], row[f"{when}_y"] = (round(float(v), 4) for v in obs[:2])
        for axis, value in zip("xyz", obs[OBS_SIZE:], strict=False):
            row[f"{when}_block_{axis}"] = round(float(value), 4)
        row[f"{when}_fell"] = int(bool(info.get("fell", False)))
    return row


def capped_builder(build, steps: int):
    """`build` with each option it makes cut at `steps` when the agent runs it
    (`PointRunConfig.option_steps`)."""
    import dataclasses

    from covering.options import capped

    def build_capped(data, options, index):
        found = build(data, options, index)
        return dataclasses.replace(found, option=capped(found.option, steps))

    return build_capped


def point_figures(root, folder) -> list:
    """Figure 4e-g from the first PointMaze dco-3 run of a sweep (or its first PointMaze run
    that saved options), and where DIAYN's skills go in each task, from its first diayn
    run there."""
    from covering.envs.point.layouts import LAYOUTS
    from covering.experiments.figures import first_skill_run, skill_walks_figure
    from covering.experiments.point_figures import draw_layout, point_figure4
    from covering.experiments.report import first_dco_run
    from covering.io import read_json

    def task_of(run_dir):
        return read_json(run_dir / "config.json")["config"]["task"]

    run_dir = first_dco_run(root, keep=lambda d: task_of(d) == "maze")
    paths = [] if run_dir is None else point_figure4(run_dir, folder)
    for task, layout in LAYOUTS.items():
        skills_dir = first_skill_run(root, keep=lambda d, t=task: task_of(d) == t)
        if skills_dir is not None:
            paths += skill_walks_figure(skills_dir, folder,
                                        lambda ax, layout=layout: draw_layout(layout, ax),
                                        name=f"diayn_skills_{task}.png")
    return paths


register(Task("point", PointRunConfig, point_task,
              columns=("episode", "episode_return", "steps", "goal", "options"),
              key="mean_return",
              metrics=("mean_return", "final_return", "last100_return", "goal_rate",
                       "corridor_without_5", "corridor_with_5", "diayn_accuracy",
                       *(f"option{i}_{k}" for i in (1, 2, 3)
                         for k in ("reach_rate", "picked", "reached_fraction",
                                   "mean_duration"))),
              timing=("seconds", "pretraining_seconds", "discovery_seconds",
                      "option_seconds", "option_appeared_seconds", "diayn_seconds"),
              curves=(("episode", "episode_return"),), figures=point_figures))
