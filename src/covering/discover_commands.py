"""The `covering` commands that discover options and save them: `discover` (Pinball's own
path, or any registered Gymnasium id), `diayn` (DIAYN's skills) and `atari` (options from
pixels and where they terminate). `covering.cli` parses their arguments."""

from __future__ import annotations

import argparse
import json
import sys
import time

from covering.cliargs import build
from covering.config import (
    POINT_DIAYN,
    DIAYNConfig,
    DQNConfig,
    EigenConfig,
    PinballDiscoveryConfig,
    QConfig,
    SACConfig,
    to_dict,
)


def run_discover(args: argparse.Namespace) -> int:
    if args.options < 1:
        raise ValueError(f"--options must be at least 1, got {args.options}")
    config = pinball_configuration(args.env)
    if config is None:
        return run_gym_discover(args)
    import numpy as np

    from covering.discovery import discover_pinball_options, pinball_basis, policy_record
    from covering.option_diagnostics import option_diagnostics
    from covering.saved_options import save_options

    q = build(QConfig, args)
    discovery = build(PinballDiscoveryConfig, args, PinballDiscoveryConfig())
    eigen = build(EigenConfig, args, EigenConfig(eta=1.0))
    started = time.perf_counter()
    log = (lambda message: print(message, file=sys.stderr)) if args.json else print
    found = discover_pinball_options(
        args.options, config=config, discovery=discovery, eigen=eigen, q=q, seed=args.seed,
        progress=sys.stderr.isatty() if args.progress is None else args.progress, log=log)
    save_options(args.out, found, env=config.name, basis=pinball_basis(config, q.order),
                 policy=policy_record(discovery, q),
                 extra={"seed": args.seed, "discovery": to_dict(discovery),
                        "eigen": to_dict(eigen)})
    log(f"{len(found)} options saved to {args.out}")
    if args.json:
        result = option_diagnostics(config, tuple(d.option for d in found),
                                    np.random.default_rng([args.seed, 17]))
        result["seconds"] = time.perf_counter() - started
        print(json.dumps(result))
    return 0


def pinball_configuration(env: str):
    """The Pinball configuration `env` names (a bundled name, a .cfg path, or the id of a
    registered Pinball environment), or None where it names none."""
    from covering.envs.pinball.config import load_config

    if "/" in env and not env.endswith(".cfg"):   # a Gymnasium id
        import gymnasium as gym

        import covering.envs  # noqa: F401  (registers covering/...)
        from covering.envs.pinball.env import PinballEnv

        spec = gym.registry.get(env)
        if spec is None or spec.entry_point != f"{PinballEnv.__module__}:PinballEnv":
            return None
        return load_config(spec.kwargs.get("config", "pinball_medium_gp1"))
    try:
        return load_config(env)
    except (ValueError, OSError):
        return None


def run_gym_discover(args: argparse.Namespace) -> int:
    """`covering discover --env ID` for a Gymnasium id (`covering.gym_discovery`)."""
    import numpy as np

    from covering.config.gym import GYM_DDPG, GYM_DQN, GYM_EIGEN, GymDiscoveryConfig
    from covering.gym_discovery import discover_gym_options, make_env, reach_from_start
    from covering.saved_options import save_options, saved_env_name

    env = make_env(args.env)
    shared = ("k", "orient", "option_reward", "max_option_steps")
    given = {name: getattr(args, f"PinballDiscoveryConfig.{name}") for name in shared}
    given.update(episodes=args.episodes, steps=args.steps)
    discovery = GymDiscoveryConfig(**{k: v for k, v in given.items() if v is not None})
    eigen, dqn = build(EigenConfig, args, GYM_EIGEN), build(DQNConfig, args, GYM_DQN)
    started = time.perf_counter()
    log = (lambda message: print(message, file=sys.stderr)) if args.json else print
    found = discover_gym_options(
        env, args.options, config=discovery, eigen=eigen, dqn=dqn, ddpg=GYM_DDPG,
        seed=args.seed, log=log,
        progress=sys.stderr.isatty() if args.progress is None else args.progress)
    import gymnasium as gym

    discrete = isinstance(env.action_space, gym.spaces.Discrete)
    learner = ("dqn", dqn) if discrete else ("ddpg", GYM_DDPG)
    save_options(args.out, found, env=saved_env_name(env), basis=None,
                 policy={"learner": learner[0], "reward": discovery.option_reward,
                         "gamma": learner[1].gamma, learner[0]: to_dict(learner[1])},
                 extra={"seed": args.seed, "discovery": to_dict(discovery),
                        "eigen": to_dict(eigen)})
    log(f"{len(found)} options saved to {args.out}")
    if args.json:
        reach = [reach_from_start(env, d.option, np.random.default_rng([args.seed, 17, i]))
                 for i, d in enumerate(found)]
        print(json.dumps({"env": args.env, "options": len(found),
                          "transitions": [d.data_size for d in found],
                          "thresholds": [d.option.threshold for d in found],
                          "reach_rate": [r["reach_rate"] for r in reach],
                          "reach_steps_median": [r["reach_steps_median"] for r in reach],
                          "seconds": time.perf_counter() - started}))
    return 0


def run_diayn(args: argparse.Namespace) -> int:
    from covering.diayn import gym_env_parts, pretrain

    base = POINT_DIAYN if args.env.startswith("covering/Point") else DIAYNConfig()
    config = build(DIAYNConfig, args, base, sac=build(SACConfig, args, base.sac))
    make_env, low, high = gym_env_parts(args.env, config.steps)
    log = (lambda message: print(message, file=sys.stderr)) if args.json else print
    skills = pretrain(make_env, low, high, config, args.seed, env_name=args.env,
                      progress=sys.stderr.isatty() if args.progress is None else args.progress,
                      log=log)
    if args.out:
        skills.save(args.out)
        log(f"{config.skills} skills saved to {args.out}")
    training = skills.training
    log(f"held-out discriminator accuracy {training['discriminator_accuracy']:.3f} (chance "
        f"{1 / config.skills:.3f}), {training['seconds']:.0f} s")
    if args.json:
        print(json.dumps({"env": args.env, "seed": args.seed, "skills": config.skills,
                          **training}))
    return 0


def run_atari(args: argparse.Namespace) -> int:
    from pathlib import Path

    from covering.config.atari import ATARI_DQN, ATARI_EIGEN, AtariDiscoveryConfig, AtariRunConfig
    from covering.experiments.atari import SUMMARY_PER_OPTION, atari_figure, atari_task
    from covering.experiments.registry import RunContext
    from covering.io import atomic_write_json

    config = AtariRunConfig(game=args.game, options=args.options,
                            discovery=build(AtariDiscoveryConfig, args),
                            eigen=build(EigenConfig, args, ATARI_EIGEN),
                            dqn=build(DQNConfig, args, ATARI_DQN))
    out = Path(args.out)
    ctx = RunContext(("option", *SUMMARY_PER_OPTION), log_handle=sys.stderr, directory=out)
    summary = atari_task(config, args.seed, ctx)
    atomic_write_json(out / "config.json", {"config": to_dict(config), "seed": args.seed})
    atomic_write_json(out / "summary.json", summary)
    figure = atari_figure({config.game: out}, out / "atari_terminations.png")
    print(f"figure written to {figure}", file=sys.stderr)
    if args.json:
        print(json.dumps({"game": config.game, "seed": args.seed, "options": config.options,
                          **{key: summary[key] for key in (
                              "below_median_share", "terminated_share", "random_below_median",
                              "start_distance", "separation_ratio", "seconds")}}))
    return 0
