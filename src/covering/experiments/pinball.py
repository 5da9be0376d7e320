"""The `pinball` task: the paper's offline Pinball experiment (Section 4.1), one run per seed.

    dco:              discover options offline (covering.discovery), then learn the task
                      with primitives plus options (covering.agent);
    flat:             learn the task with primitives only;
    base-pretrained:  flat, first trained on the task reward for as many episodes as
                      discovery sampled (options x trajectories), then evaluated the same way.

Every method learns for `episodes` episodes; metrics.csv holds each episode's return. A dco run
also saves its options (`options/`), the Figure 4 trajectories (`figure4/*.npy`) and the
coverage of a 20 x 20 grid of free cells by 10 random walks without and with the first option.
"""

from __future__ import annotations

import io
import time

import gymnasium as gym
import numpy as np

from covering.config import PinballRunConfig


def figure4_data(config, options, rng: np.random.Generator, directory, length: int = 1000,
                 cells: int = 20) -> dict:
    """Trajectories for Figure 4a-d, saved as .npy, and the coverage they give."""
    from covering.discovery import sample_pinball, visited_fraction
    from covering.io import atomic_write_bytes

    without = sample_pinball(config, (), 10, length, rng)[1]
    with_first = sample_pinball(config, options[:1], 5, length, rng)[1]
    arrays = {"walks_without_options": without,
              "walks_with_first_option": np.concatenate([without[:5], with_first])}
    for i, option in enumerate(options):
        arrays[f"option_{i}_trajectory"] = option_trajectory(config, option, length)
    for name, array in arrays.items():
        buffer = io.BytesIO()
        np.save(buffer, array, allow_pickle=False)
        atomic_write_bytes(directory / "figure4" / f"{name}.npy", buffer.getvalue())
    return {"coverage_without_options": visited_fraction(config, without, cells),
            "coverage_with_first_option": visited_fraction(
                config, arrays["walks_with_first_option"], cells)}


def option_trajectory(config, option, length: int) -> np.ndarray:
    """Positions of the option run from the start state until its termination set (or the
    goal, or `length` steps): (steps + 1, 2)."""
    from covering.envs.pinball.physics import step

    state = config.start_state
    positions = [state[:2]]
    for _ in range(length):
        if option.termination(state[None])[0]:
            break
        state, terminated = step(state, int(option.policy(state[None])[0]), config)
        positions.append(state[:2])
        if terminated:
            break
    return np.array(positions)


def pinball_task(config: PinballRunConfig, seed: int, ctx) -> dict:
    """Discover options (dco) or pretrain (base-pretrained), then learn Pinball's task."""
    from covering.agent import HierarchicalAgent, run_episode
    from covering.discovery import discover_pinball_options, pinball_basis
    from covering.envs.pinball.config import load_config
    from covering.envs.pinball.physics import N_ACTIONS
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
                                         q=config.q, seed=seed, log=ctx.log)
        options = tuple(d.option for d in found)
        if ctx.directory is not None:
            save_options(ctx.directory / "options", found, env=pinball.name, basis=basis,
                         q=config.q)
            summary.update(figure4_data(pinball, options, np.random.default_rng([seed, 13]),
                                        ctx.directory))
        summary["thresholds"] = [o.threshold for o in options]
    agent = HierarchicalAgent(basis, N_ACTIONS, options, config.q)
    if config.method == "base-pretrained":
        pretraining = config.options * config.discovery.trajectories
        for _ in range(pretraining):
            run_episode(env, agent, rng)
        ctx.log(f"pretrained on the reward for {pretraining} episodes")
    summary["pretraining_seconds"] = time.perf_counter() - started

    returns, goals = [], []
    env.reset(seed=seed)
    for episode in range(config.episodes):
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


def pinball_figures(root, folder) -> list:
    """Figure 4a-d from the first dco-3 run of a sweep (or the first run that saved options)."""
    from covering.experiments.experiment import first_dco_run
    from covering.experiments.figures import figure4

    run_dir = first_dco_run(root)
    return [] if run_dir is None else figure4(run_dir, folder)
