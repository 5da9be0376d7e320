"""Offline option discovery in Pinball (Jinnai et al., ICLR 2020, Section 4.1, Appendix A.1).

Per option, in one readable loop (`discover_pinball_options`):
1. sample: trajectories from the fixed start, choosing uniformly at random among the primitive
   actions and the options found so far whose initiation set holds the state; a chosen option
   runs until its termination set, its duration cap or the end of the trajectory
   (`sample_pinball`, all trajectories stepped together in one physics call per step);
2. learn f on the sampled transitions (`covering.eigenfunction.train_eigenfunction`);
3. build the option (Algorithm 1, `covering.options.build_option`): k-th percentile
   termination set, complement initiation set, and a policy over the Fourier basis learned
   off-policy (`option_learner`: fitted Q-iteration on the goal reward by default, or the
   paper's pseudo-reward f(s) - f(s'));
4. add it and repeat.

Option i draws its randomness from its own generator (seed, i), so with a `DiscoveryCache` an
option, or the f it was built from, is computed once for every run that shares it, and a run
that reads it from the cache gets the same numbers, bit for bit, as one that computes it.
"""

from __future__ import annotations

import dataclasses
import functools
import time

import numpy as np
from tqdm import tqdm

from covering.cache import DiscoveryCache, option_key
from covering.config import EigenConfig, PinballDiscoveryConfig, QConfig, to_dict
from covering.eigenfunction import train_eigenfunction
from covering.envs.pinball.config import PinballConfig, load_config
from covering.envs.pinball.env import observation_space
from covering.envs.pinball.physics import N_ACTIONS, step_batch
from covering.features import FourierBasis
from covering.learners.aggregated_q import AggregatedQPolicyLearner, GridCells
from covering.learners.fitted_q import FittedQPolicyLearner
from covering.learners.qlearning import FourierPolicyLearner
from covering.options import DiscoveredOption, Option, PolicyLearner, build_option
from covering.types import Transitions

__all__ = ["DiscoveredOption", "discover_pinball_options", "pinball_online_builder",
           "sample_pinball"]


def pinball_basis(config: PinballConfig, order: int) -> FourierBasis:
    space = observation_space(config)
    return FourierBasis(space.low, space.high, order)


# cells of (x, y, xdot, ydot) for the "cells" option learner: 0.05 of the unit square in
# position, and slow / either way along each velocity axis
CELL_BINS = (20, 20, 3, 3)


def option_learner(basis: FourierBasis, discovery: PinballDiscoveryConfig,
                   q: QConfig) -> PolicyLearner:
    """The option policy learner the discovery config names. The goal reward's values lie in
    [0, 1], so the batch learners clip their targets there."""
    bounds = (0.0, 1.0) if discovery.option_reward == "goal" else None
    if discovery.option_learner == "fitted-q":
        return FittedQPolicyLearner(basis, N_ACTIONS, gamma=discovery.option_gamma,
                                    ridge=discovery.ridge, bounds=bounds)
    if discovery.option_learner == "cells":
        cells = GridCells(tuple(basis.low.tolist()), tuple(basis.high.tolist()), CELL_BINS)
        return AggregatedQPolicyLearner(cells, N_ACTIONS, gamma=discovery.option_gamma,
                                        bounds=bounds)
    return FourierPolicyLearner(basis, N_ACTIONS, dataclasses.replace(
        q, gamma=discovery.option_gamma), discovery.passes)


def policy_record(discovery: PinballDiscoveryConfig, q: QConfig) -> dict:
    """How option policies were learned, as saved options record it."""
    record = {"learner": discovery.option_learner, "reward": discovery.option_reward,
              "gamma": discovery.option_gamma, "order": q.order}
    if discovery.option_learner == "fitted-q":
        record["ridge"] = discovery.ridge
    elif discovery.option_learner == "cells":
        record["bins"] = list(CELL_BINS)
    else:
        record.update(alpha=q.alpha, passes=discovery.passes, normalised=q.normalised)
    return record


def env_identity(config: PinballConfig) -> dict:
    """Everything about a Pinball configuration that the physics reads, for cache keys."""
    return {"name": config.name, "ball_radius": config.ball_radius,
            "target": list(config.target), "starts": [list(s) for s in config.starts],
            "polygons": [p.tolist() for p in config.polygons]}


def sample_pinball(config: PinballConfig, options: tuple[Option, ...], trajectories: int,
                   length: int, rng: np.random.Generator) -> tuple[Transitions, np.ndarray]:
    """Uniformly random behaviour over primitives and available options, from the start state.

    Returns the transitions (one segment per trajectory, cut at the goal) and the positions
    visited as a (trajectories, length + 1, 2) array, NaN after a trajectory ended."""
    geometry = config.geometry
    states = np.tile(config.start_state, (trajectories, 1))
    running = np.full(trajectories, -1)          # option being run, -1 for none
    option_steps = np.zeros(trajectories, dtype=np.int64)   # steps of the run so far
    alive = np.ones(trajectories, dtype=bool)
    obs = np.full((trajectories, length, 4), np.nan)
    next_obs = np.full((trajectories, length, 4), np.nan)
    actions = np.zeros((trajectories, length), dtype=np.int64)
    valid = np.zeros((trajectories, length), dtype=bool)
    n_choices = N_ACTIONS + len(options)
    for t in range(length):
        idle = alive & (running < 0)
        if idle.any():
            available = np.ones((trajectories, n_choices), dtype=bool)
            for i, option in enumerate(options):
                available[idle, N_ACTIONS + i] = option.initiation(states[idle])
            scores = np.where(available, rng.random((trajectories, n_choices)), -1.0)
            choice = scores.argmax(axis=1)
            starts_option = idle & (choice >= N_ACTIONS)
            running[starts_option] = choice[starts_option] - N_ACTIONS
            option_steps[starts_option] = 0
            primitive = np.where(idle & ~starts_option, choice, 0)
        else:
            primitive = np.zeros(trajectories, dtype=np.int64)
        for i, option in enumerate(options):
            mine = alive & (running == i)
            if mine.any():
                primitive[mine] = option.policy(states[mine])
        nxt, terminated = step_batch(states, primitive.astype(np.int64), geometry)
        obs[alive, t], next_obs[alive, t] = states[alive], nxt[alive]
        actions[alive, t], valid[alive, t] = primitive[alive], True
        option_steps += 1
        for i, option in enumerate(options):
            mine = alive & (running == i)
            if mine.any():
                ended = option.stops(nxt[mine], option_steps[mine], rng)
                running[np.flatnonzero(mine)[ended]] = -1
        states = np.where(alive[:, None], nxt, states)
        alive &= ~terminated
        running[~alive] = -1
    flat = valid.reshape(-1)
    continues = valid.copy()
    continues[:, :-1] &= valid[:, 1:]
    continues[:, -1] = False
    positions = np.concatenate([obs[:, :1, :2], next_obs[:, :, :2]], axis=1)
    data = Transitions(obs=obs.reshape(-1, 4)[flat], action=actions.reshape(-1)[flat],
                       next_obs=next_obs.reshape(-1, 4)[flat],
                       continues=continues.reshape(-1)[flat])
    return data, positions


def eigenfunction_parts(config: PinballConfig, discovery: PinballDiscoveryConfig,
                        eigen: EigenConfig, seed: int, index: int, previous: str | None) -> dict:
    """What the f of option `index` depends on: its cache key's parts. `previous` is the cache
    key of the option before it (None for the first)."""
    return {"env": env_identity(config), "trajectories": discovery.trajectories,
            "trajectory_length": discovery.trajectory_length, "f_inputs": discovery.f_inputs,
            "eigen": to_dict(eigen),
            "seed": seed, "index": index, "previous": previous}


def option_parts(config: PinballConfig, discovery: PinballDiscoveryConfig, eigen: EigenConfig,
                 q: QConfig, seed: int, index: int, previous: str | None) -> dict:
    """What option `index` depends on: its f's parts and its own settings."""
    return {"f": eigenfunction_parts(config, discovery, eigen, seed, index, previous),
            "discovery": to_dict(discovery), "q": to_dict(q)}


def sample_and_learn_f(config: PinballConfig, options: tuple[Option, ...],
                       discovery: PinballDiscoveryConfig, eigen: EigenConfig, seed: int,
                       index: int, *, cache: DiscoveryCache | None = None,
                       f_parts: dict | None = None, log=None, progress: bool = False):
    """Steps 1 and 2 for option `index`, from its own generator: the behaviour's transitions
    and f learned on them (read from `cache` under `f_parts` where it is there)."""
    rng = np.random.default_rng([seed, 7, index])
    data, _ = sample_pinball(config, options, discovery.trajectories,
                             discovery.trajectory_length, rng)
    f_seed = int(rng.integers(2**31))

    def learn_f():
        f, stats = train_eigenfunction(data, eigen, seed=f_seed, progress=progress,
                                       columns=discovery.f_columns)
        if log is not None:
            log(f"option {index + 1}: f learned in {stats['seconds']:.1f} s")
        return f

    return data, learn_f() if cache is None else cache.eigenfunction(f_parts, learn_f)


def build_pinball_option(config: PinballConfig, options: tuple[Option, ...],
                         discovery: PinballDiscoveryConfig, eigen: EigenConfig,
                         learner: PolicyLearner, seed: int, index: int, *,
                         cache: DiscoveryCache | None = None, f_parts: dict | None = None,
                         log=None, progress: bool = False) -> DiscoveredOption:
    """Steps 1-3 for option `index`: sample, learn f (or read it from `cache`), build the
    option (Algorithm 1)."""
    started = time.perf_counter()
    data, f = sample_and_learn_f(config, options, discovery, eigen, seed, index, cache=cache,
                                 f_parts=f_parts, log=log, progress=progress)
    reference = None
    if discovery.orient == "farthest-primitive":   # the first option's walks: primitives alone
        reference = data if index == 0 else sample_pinball(
            config, (), discovery.trajectories, discovery.trajectory_length,
            np.random.default_rng([seed, 7, 0]))[0]
    return pinball_option(config, data, f, discovery, learner, np.random.default_rng(
        [seed, 8, index]), index, started, reference=reference, log=log)


def pinball_option(config: PinballConfig, data: Transitions, f, discovery: PinballDiscoveryConfig,
                   learner: PolicyLearner, rng: np.random.Generator, index: int,
                   started: float, *, reference: Transitions | None = None,
                   log=None) -> DiscoveredOption:
    """Step 3 for option `index` (Algorithm 1 on `data` and its f, with the discovery
    settings), offline and online alike; `started` is when its work began."""
    option, f = build_option(data, f, discovery.k, learner, orient=discovery.orient,
                             start_obs=config.start_state[None], rng=rng,
                             reward=discovery.option_reward, max_steps=discovery.option_cap,
                             reference=reference)
    if log is not None:
        fit = getattr(option.policy, "info", None) or {}
        log(f"option {index + 1}: {data.size} transitions, threshold {option.threshold:.4f}, "
            f"policy {fit}, {time.perf_counter() - started:.1f} s in all")
    return DiscoveredOption(option, f, data.size, time.perf_counter() - started)


def pinball_online_builder(config: PinballConfig, discovery: PinballDiscoveryConfig,
                           eigen: EigenConfig, learner: PolicyLearner, seed: int, *, log=None):
    """Online discovery's `build` for Pinball (`covering.online`): option `index` learns f on
    the agent's transitions from its own generator (seed, 17, index), then is built as
    offline (`pinball_option`)."""

    def build(data: Transitions, options: tuple[Option, ...], index: int) -> DiscoveredOption:
        started = time.perf_counter()
        rng = np.random.default_rng([seed, 17, index])
        f, stats = train_eigenfunction(data, eigen, seed=int(rng.integers(2**31)),
                                       columns=discovery.f_columns)
        if log is not None:
            log(f"option {index + 1}: f learned in {stats['seconds']:.1f} s")
        return pinball_option(config, data, f, discovery, learner, rng, index, started, log=log)

    return build


def discover_pinball_options(n_options: int, *, config: PinballConfig | str = "pinball_medium_gp1",
                             discovery: PinballDiscoveryConfig = PinballDiscoveryConfig(),
                             eigen: EigenConfig = EigenConfig(eta=1.0),
                             q: QConfig = QConfig(), seed: int = 0, progress: bool = False,
                             log=None, cache: DiscoveryCache | None = None
                             ) -> list[DiscoveredOption]:
    """Discover `n_options` options one after another (the loop of the module docstring),
    reading each from `cache`, and the f it needs, where an earlier run computed them."""
    config = load_config(config)
    log = log or (lambda message: None)
    basis = pinball_basis(config, q.order)
    learner = option_learner(basis, discovery, q)
    save_kwargs = {"basis": basis, "policy": policy_record(discovery, q)}
    found: list[DiscoveredOption] = []
    previous = None   # the cache key of the option before this one: keys pin the whole chain
    for i in tqdm(range(n_options), desc="discover options", unit="option",
                  disable=not progress):
        options = tuple(d.option for d in found)
        parts = option_parts(config, discovery, eigen, q, seed, i, previous)
        build = functools.partial(build_pinball_option, config, options, discovery, eigen,
                                  learner, seed, i, cache=cache, f_parts=parts["f"], log=log,
                                  progress=progress)
        if cache is None:
            found.append(build())
        else:
            misses = cache.misses
            found.append(cache.option(parts, config.name, build, save_kwargs))
            if cache.misses == misses:
                log(f"option {i + 1}: read from the cache")
        previous = option_key(parts)
    return found


def coverage_cells(config: PinballConfig, cells: int = 20) -> np.ndarray:
    """(cells, cells) bool: grid cells over the unit square whose centre is free of obstacles."""
    centres = (np.arange(cells) + 0.5) / cells
    xx, yy = np.meshgrid(centres, centres, indexing="ij")
    return ~config.inside_obstacle(np.stack([xx.ravel(), yy.ravel()], axis=1)).reshape(
        cells, cells)


def visited_fraction(config: PinballConfig, positions: np.ndarray, cells: int = 20) -> float:
    """Fraction of the free cells of a cells x cells grid that the positions pass through."""
    free = coverage_cells(config, cells)
    points = positions.reshape(-1, 2)
    points = points[np.isfinite(points).all(axis=1)]
    index = np.clip((points * cells).astype(int), 0, cells - 1)
    visited = np.zeros_like(free)
    visited[index[:, 0], index[:, 1]] = True
    return float((visited & free).sum() / free.sum())
