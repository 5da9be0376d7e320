"""Offline option discovery in Pinball (Jinnai et al., ICLR 2020, Section 4.1, Appendix A.1).

Per option, in one readable loop (`discover_pinball_options`):
1. sample: trajectories from the fixed start, choosing uniformly at random among the primitive
   actions and the options found so far whose initiation set holds the state; a chosen option
   runs until its termination set or the end of the trajectory (`sample_pinball`, all
   trajectories stepped together in one physics call per step);
2. learn f on the sampled transitions (`covering.eigenfunction.train_eigenfunction`);
3. build the option (Algorithm 1, `covering.options.build_option`): k-th percentile
   termination set, complement initiation set, a Fourier Q-learning policy trained off-policy
   on the pseudo-reward f(s) - f(s');
4. add it and repeat.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from covering.config import EigenConfig, PinballDiscoveryConfig, QConfig
from covering.eigenfunction import Eigenfunction, train_eigenfunction
from covering.envs.pinball.config import PinballConfig, load_config
from covering.envs.pinball.env import observation_space
from covering.envs.pinball.physics import N_ACTIONS, step_batch
from covering.features import FourierBasis
from covering.learners.qlearning import FourierPolicyLearner
from covering.options import Option, build_option
from covering.types import Transitions


@dataclass(frozen=True)
class DiscoveredOption:
    option: Option
    eigenfunction: Eigenfunction   # oriented: the termination set is f < option.threshold
    data_size: int                 # transitions f and the policy were learned from
    seconds: float


def pinball_basis(config: PinballConfig, order: int) -> FourierBasis:
    space = observation_space(config)
    return FourierBasis(space.low, space.high, order)


def sample_pinball(config: PinballConfig, options: tuple[Option, ...], trajectories: int,
                   length: int, rng: np.random.Generator) -> tuple[Transitions, np.ndarray]:
    """Uniformly random behaviour over primitives and available options, from the start state.

    Returns the transitions (one segment per trajectory, cut at the goal) and the positions
    visited as a (trajectories, length + 1, 2) array, NaN after a trajectory ended."""
    geometry = config.geometry
    states = np.tile(config.start_state, (trajectories, 1))
    running = np.full(trajectories, -1)          # option being run, -1 for none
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
        for i, option in enumerate(options):
            mine = alive & (running == i)
            if mine.any():
                running[np.flatnonzero(mine)[option.termination(nxt[mine])]] = -1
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


def discover_pinball_options(n_options: int, *, config: PinballConfig | str = "pinball_medium_gp1",
                             discovery: PinballDiscoveryConfig = PinballDiscoveryConfig(),
                             eigen: EigenConfig = EigenConfig(eta=1.0),
                             q: QConfig = QConfig(), seed: int = 0, progress: bool = False,
                             log=None) -> list[DiscoveredOption]:
    """Discover `n_options` options one after another (the loop of the module docstring)."""
    config = load_config(config)
    rng = np.random.default_rng([seed, 7])
    basis = pinball_basis(config, q.order)
    learner = FourierPolicyLearner(basis, N_ACTIONS, dataclasses.replace(
        q, gamma=discovery.option_gamma), discovery.passes)
    found: list[DiscoveredOption] = []
    for i in tqdm(range(n_options), desc="discover options", unit="option",
                  disable=not progress):
        started = time.perf_counter()
        options = tuple(d.option for d in found)
        data, _ = sample_pinball(config, options, discovery.trajectories,
                                 discovery.trajectory_length, rng)
        f, stats = train_eigenfunction(data, eigen, seed=int(rng.integers(2**31)),
                                       progress=progress)
        option, f = build_option(data, f, discovery.k, learner, orient=discovery.orient,
                                 start_obs=config.start_state[None], rng=rng)
        found.append(DiscoveredOption(option, f, data.size, time.perf_counter() - started))
        if log is not None:
            log(f"option {i + 1}: {data.size} transitions, f in {stats['seconds']:.1f} s, "
                f"threshold {option.threshold:.4f}, {found[-1].seconds:.1f} s in all")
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
