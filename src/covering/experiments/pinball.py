"""The `pinball` task: the paper's Pinball experiments offline (Section 4.1) and online
(Section 4.2), one run per seed.

    dco:              discover options offline (covering.discovery), then learn the task
                      with primitives plus options (covering.agent);
    flat:             learn the task with primitives only;
    base-pretrained:  flat, first trained on the task reward for as many episodes as
                      discovery sampled (options x trajectories), then evaluated the same way;
    dco-online:       learn the task from primitives alone while options are built from the
                      agent's own transitions (`covering.online`), then summarised as dco's;
    diayn:            pretrain DIAYN's skills without reward (`covering.diayn`; once per
                      seed, through the cache), then learn the task with primitives plus
                      the first `options` skills as options.

Every method learns for `episodes` episodes; metrics.csv holds each episode's return. A dco run
also saves its options (`options/`) and the Figure 4 data (`figure4/*.npy`), and summarises
them: per option, the reach rate and median steps of 20 noisy runs from the start; the share of
walks that come within 0.15 of the goal, 5 and 10 walks without options against as many with
the first option (Figure 4c); and the coverage of a 20 x 20 grid of free cells. Discovered
options are read from, and written to, the run's discovery cache (`ctx.cache`) when it has one.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

from covering.config import PinballRunConfig
from covering.experiments.learning import learn_task
from covering.experiments.registry import Task, register


def figure4_data(config, options, rng: np.random.Generator, directory, length: int = 1000,
                 cells: int = 20, tries: int = 20) -> dict:
    """The Figure 4a-d data, saved as .npy, and the numbers it gives: coverage, the shares near
    the goal without and with option 1, and each option's reach rate from the start."""
    from covering.discovery import sample_pinball, visited_fraction
    from covering.io import save_arrays
    from covering.option_diagnostics import near_goal_share, reach_trials

    without = sample_pinball(config, (), 10, length, rng)[1]
    with_first = sample_pinball(config, options[:1], 10, length, rng)[1]
    arrays = {"walks_without_options": without,
              "walks_with_first_option": np.concatenate([without[:5], with_first[:5]])}
    summary = {"coverage_without_options": visited_fraction(config, without, cells),
               "coverage_with_first_option": visited_fraction(
                   config, arrays["walks_with_first_option"], cells),
               "coverage_with_first_option_10": visited_fraction(config, with_first, cells),
               "near_goal_without_5": near_goal_share(config, without[:5]),
               "near_goal_with_5": near_goal_share(config, with_first[:5]),
               "near_goal_without_10": near_goal_share(config, without),
               "near_goal_with_10": near_goal_share(config, with_first)}
    for i, option in enumerate(options):
        trials = reach_trials(config, option, rng, tries=tries)
        arrays[f"option_{i}_tries"] = trials.positions
        arrays[f"option_{i}_reached"] = trials.reached
        summary[f"option{i + 1}_reach_rate"] = float(trials.reached.mean())
        summary[f"option{i + 1}_reach_steps_median"] = float(
            np.median(trials.steps[trials.reached])) if trials.reached.any() else None
    save_arrays(directory / "figure4", arrays)
    return summary


def pinball_task(config: PinballRunConfig, seed: int, ctx) -> dict:
    """Discover options (dco) or pretrain (base-pretrained), then learn Pinball's task; or
    learn it while discovering options from the agent's own transitions (dco-online)."""
    from covering.agent import HierarchicalAgent
    from covering.discovery import (
        discover_pinball_options,
        option_learner,
        pinball_basis,
        pinball_online_builder,
        policy_record,
    )
    from covering.envs.pinball.config import load_config
    from covering.envs.pinball.physics import N_ACTIONS
    from covering.online import OnlineDiscovery
    from covering.saved_options import save_options

    pinball = load_config(config.env)
    env = gym.make("covering/Pinball-v0", config=config.env, max_episode_steps=config.max_steps)
    rng = np.random.default_rng([seed, 11])
    basis = pinball_basis(pinball, config.q.order)
    summary: dict = {}
    options = ()
    started = time.perf_counter()
    if config.method == "dco":
        found = discover_pinball_options(config.options, config=pinball,
                                         discovery=config.discovery, eigen=config.eigen,
                                         q=config.q, seed=seed, log=ctx.log, cache=ctx.cache)
        options = tuple(d.option for d in found)
        if ctx.directory is not None:
            save_options(ctx.directory / "options", found, env=pinball.name, basis=basis,
                         policy=policy_record(config.discovery, config.q))
            summary.update(figure4_data(pinball, options, np.random.default_rng([seed, 13]),
                                        ctx.directory))
        summary["thresholds"] = [o.threshold for o in options]
    if config.method == "diayn":
        options, record = pinball_skill_options(pinball, config, seed, ctx)
        summary.update(record)
    agent = HierarchicalAgent.fourier(basis, N_ACTIONS, options, config.q)
    pretraining = (config.options * config.discovery.trajectories
                   if config.method == "base-pretrained" else 0)
    online = None
    if config.method == "dco-online":
        build = pinball_online_builder(pinball, config.discovery, config.eigen,
                                       option_learner(basis, config.discovery, config.q),
                                       seed, log=ctx.log)
        online = OnlineDiscovery(agent, build, config.options, config.online, started=started)
    summary.update(learn_task(env, agent, rng, ctx, episodes=config.episodes, seed=seed,
                              pretraining=pretraining, started=started, online=online))
    if online is not None and online.found:
        options = tuple(d.option for d in online.found)
        summary["thresholds"] = [o.threshold for o in options]
        if ctx.directory is not None:
            save_options(ctx.directory / "options", online.found, env=pinball.name,
                         basis=basis, policy=policy_record(config.discovery, config.q))
            summary.update(figure4_data(pinball, options, np.random.default_rng([seed, 13]),
                                        ctx.directory))
    return summary


def pinball_skill_options(pinball, config: PinballRunConfig, seed: int, ctx
                          ) -> tuple[tuple, dict]:
    """DIAYN's skills in `pinball`, pretrained (or read from the cache), as the first
    `config.options` options, and what the run reports of them."""
    from covering.diayn import pretrain_cached, skill_record
    from covering.discovery import env_identity
    from covering.envs.pinball.env import PinballEnv, observation_space

    space = observation_space(pinball)
    skills = pretrain_cached(lambda: PinballEnv(pinball), space.low, space.high, config.diayn,
                             seed, env_name=pinball.name, env_parts=env_identity(pinball),
                             cache=ctx.cache, log=ctx.log)
    envs = [PinballEnv(pinball) for _ in range(config.diayn.parallel)]
    return (skills.options(config.options, seed),
            skill_record(skills, envs, seed, ctx.directory))


def pinball_figures(root, folder) -> list:
    """Figure 4a-d from the first dco-3 run of a sweep (or the first run that saved options),
    and where DIAYN's skills go, from its first diayn run."""
    from covering.experiments.figures import figure4, first_skill_run, skill_walks_figure
    from covering.experiments.report import first_dco_run
    from covering.io import read_json
    from covering.plots import pinball_axes

    run_dir = first_dco_run(root)
    paths = [] if run_dir is None else figure4(run_dir, folder)
    skills_dir = first_skill_run(root)
    if skills_dir is not None:
        env = read_json(skills_dir / "config.json")["config"]["env"]
        paths += skill_walks_figure(skills_dir, folder, lambda ax: pinball_axes(env, ax))
    return paths


register(Task("pinball", PinballRunConfig, pinball_task,
              columns=("episode", "episode_return", "steps", "goal", "options"),
              key="mean_return",
              metrics=("mean_return", "final_return", "last100_return", "goal_rate",
                       "coverage_without_options", "coverage_with_first_option",
                       "diayn_accuracy",
                       *(f"option{i}_{k}" for i in (1, 2, 3)
                         for k in ("picked", "reached_fraction", "reached_fraction_uncut",
                                   "mean_duration"))),
              timing=("seconds", "pretraining_seconds", "discovery_seconds",
                      "option_seconds", "option_appeared_seconds", "diayn_seconds"),
              curves=(("episode", "episode_return"),), figures=pinball_figures))
