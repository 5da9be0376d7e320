"""Iterated offline discovery of deep covering options on grid worlds, and what they do there.

One loop per phase, as the paper runs it (Section 4.1), on a grid:
  sample H with a uniformly random behaviour over primitives plus the options found so far,
  learn f on H, build the option (Algorithm 1) with a tabular off-policy Q-learner, repeat.
Then two measurements: the Figure 4 coverage protocol and the random-walk cover time.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy import stats
from tqdm.auto import tqdm

from covering.config import DiscoveryConfig, EigenConfig, OptionConfig
from covering.cover_time import TabularOption
from covering.eigenfunction import Eigenfunction, train_eigenfunction
from covering.envs.grid import cell_observations
from covering.envs.gridmap import GridMap
from covering.learners.tabular import ObservationIndex, TabularQLearner
from covering.options import Option, build_option
from covering.sampling import random_walk_cells, sample_grid_transitions


@dataclass
class DiscoveredOption:
    """One option found on a grid, with what it was built from."""

    option: TabularOption
    eigenfunction: Eigenfunction
    threshold: float
    train_stats: dict = field(default_factory=dict)


def tabulate(option: Option, grid: GridMap, obs_kind: str) -> TabularOption:
    """An `Option` evaluated on every free cell: the array form walks and cover time use."""
    obs = cell_observations(grid, obs_kind)
    return TabularOption(initiation=np.asarray(option.initiation(obs), dtype=bool),
                         termination=np.asarray(option.termination(obs), dtype=bool),
                         policy=np.asarray(option.policy(obs), dtype=np.int64))


def discover_grid_options(grid: GridMap, n_options: int, *, eigen: EigenConfig = EigenConfig(),
                          option: OptionConfig = OptionConfig(),
                          discovery: DiscoveryConfig = DiscoveryConfig(), seed: int = 0,
                          progress: bool = False) -> list[DiscoveredOption]:
    """Build `n_options` deep covering options one after another (offline discovery)."""
    rng = np.random.default_rng(seed)
    index = ObservationIndex(cell_observations(grid, discovery.obs))
    learner = TabularQLearner(index, alpha=option.alpha, gamma=option.gamma, sweeps=option.sweeps)
    found: list[DiscoveredOption] = []
    for _ in tqdm(range(n_options), desc="discover options", disable=not progress, unit="option"):
        options_so_far = tuple(d.option for d in found)
        data = sample_grid_transitions(
            grid, discovery.trajectories * discovery.trajectory_length,
            discovery.trajectory_length, rng, obs_kind=discovery.obs, start=discovery.start,
            options=options_so_far)
        f, train_stats = train_eigenfunction(data, eigen, seed=int(rng.integers(2**31)))
        built, f = build_option(data, f, option.k, learner, orient=option.orient, rng=rng)
        found.append(DiscoveredOption(tabulate(built, grid, discovery.obs), f, built.threshold,
                                      train_stats))
    return found


def grid_online_builder(grid: GridMap, *, eigen: EigenConfig = EigenConfig(),
                        option: OptionConfig = OptionConfig(), obs_kind: str = "xy",
                        seed: int = 0):
    """Online discovery's `build` on a grid (`covering.online`): option `index` learns f on
    the agent's transitions (their cells looked up from the observations) from its own
    generator (seed, 17, index), then Algorithm 1 with the tabular off-policy learner, as
    offline."""
    from covering.options import DiscoveredOption as Discovered

    index = ObservationIndex(cell_observations(grid, obs_kind))
    learner = TabularQLearner(index, alpha=option.alpha, gamma=option.gamma, sweeps=option.sweeps)

    def build(data, options, i: int) -> Discovered:
        started = time.perf_counter()
        data = data._replace(state=index(data.obs), next_state=index(data.next_obs))
        rng = np.random.default_rng([seed, 17, i])
        f, _ = train_eigenfunction(data, eigen, seed=int(rng.integers(2**31)))
        built, f = build_option(data, f, option.k, learner, orient=option.orient, rng=rng)
        return Discovered(built, f, data.size, time.perf_counter() - started)

    return build


def visited_fraction(grid: GridMap, *walk_cells: np.ndarray) -> float:
    """Fraction of free cells visited by the union of the given walks (W, T + 1)."""
    visited = np.zeros(grid.n_states, dtype=bool)
    for cells in walk_cells:
        visited[cells.reshape(-1)] = True
    return float(visited.mean())


def coverage_pair(grid: GridMap, options: tuple[TabularOption, ...], steps: int,
                  rng: np.random.Generator, walks: int = 10) -> tuple[float, float]:
    """The Figure 4 protocol from the map's start cell: the fraction of free cells visited by
    `walks` walks over primitives, and by walks/2 such walks plus walks/2 with the options."""
    start = np.full(walks, grid.starts[0], dtype=np.int64)
    without, _ = random_walk_cells(grid, start, steps, rng)
    half = walks // 2
    plain, _ = random_walk_cells(grid, start[:walks - half], steps, rng)
    with_options, _ = random_walk_cells(grid, start[:half], steps, rng, options)
    return visited_fraction(grid, without), visited_fraction(grid, plain, with_options)


def mean_ci95(values) -> tuple[float, tuple[float, float]]:
    """Mean and a 95% Student-t confidence interval (the mean itself for one value)."""
    values = np.asarray(values, dtype=np.float64)
    mean = float(values.mean())
    if values.size < 2:
        return mean, (mean, mean)
    half = float(stats.t.ppf(0.975, values.size - 1) * values.std(ddof=1) / np.sqrt(values.size))
    return mean, (mean - half, mean + half)
