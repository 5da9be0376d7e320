"""The point tasks' data and ground truth: transitions sampled by a uniform random policy, and
the Fiedler vector of the maze's free space to check a learned f against.

- `sample_point`: episodes of uniformly random primitive actions (the paper: 200 episodes of
  2000 steps per option), from the layout's start or from starts drawn uniformly over free
  space (for checking f over the whole maze).
- `free_space_grid`: the layout's free cells, each cut into `per_cell` x `per_cell` squares, as
  a `GridMap`; its random walk is a discretised Brownian motion reflected by the walls, the
  continuous limit of the robot's random walk, so its Fiedler vector is the f to expect.
- `cell_means`: a function of observations averaged over the states that fall in each square
  (over heading, velocity and time), the learned f put on that grid.
- `discover_point_options`: Algorithm 1 once per option, with DDPG option policies.
- `point_reach_trials`: whether an option reaches its termination set from the start.
"""

from __future__ import annotations

import time

import numpy as np
from tqdm.auto import tqdm

from covering.envs.gridmap import GridMap, parse_map
from covering.envs.point.env import ACTION_HIGH, ACTION_LOW, PointEnv, point_env_name
from covering.envs.point.layouts import Layout
from covering.envs.point.model import ROBOT_RADIUS
from covering.gym_discovery import sample_env
from covering.types import Transitions


def sample_point(task: str, episodes: int, steps: int, rng: np.random.Generator, *,
                 options: tuple = (), starts: str = "fixed", observe_block: bool = False,
                 action_repeat: int = 1, restart=None, opening: tuple = (),
                 progress: bool = False) -> Transitions:
    """`episodes` episodes of `steps` steps of the uniform random behaviour in `task`
    (`covering.gym_discovery.sample_env`): at every decision a uniform choice among a
    primitive (one uniformly random action, held for `action_repeat` steps) and each option
    whose initiation set holds the state (run until its termination set or its cap). An
    episode that reaches the goal ends there. `starts="uniform"` starts each episode at a
    uniformly random free position. Actions are (N, 2) floats, the primitive ones taken
    inside options too. `restart` (a `covering.traps.TrapRegion`) spends the same steps over
    more episodes, each ending where it arrives in the region (`sample_env`); `opening`
    (options) are run first in each episode, in turn (`sample_env`)."""
    if starts not in ("fixed", "uniform"):
        raise ValueError(f"starts must be fixed or uniform, got {starts!r}")
    env = PointEnv(task, observe_block=observe_block)

    def uniform_start(rng: np.random.Generator) -> dict:
        return {"xy": env.layout.sample_free(rng, 1, margin=ROBOT_RADIUS + 0.05)[0]}

    return sample_env(env, episodes, steps, rng, options=options,
                      primitive=lambda rng: rng.uniform(ACTION_LOW, ACTION_HIGH),
                      action_repeat=action_repeat,
                      reset_options=uniform_start if starts == "uniform" else None,
                      clip=(ACTION_LOW, ACTION_HIGH), restart=restart, opening=opening,
                      progress=progress,
                      desc=f"sample Point{task.capitalize()}")


def free_space_grid(layout: Layout, per_cell: int = 4) -> GridMap:
    """The layout's free cells (all but walls; the block's cell too, as the block can be
    pushed out of it) cut into `per_cell` x `per_cell` squares. Map row r is world y from the
    bottom up (row 0 = layout row 0), column c world x. A chasm cuts the free space in two,
    so PointFall has no such ground truth: refused."""
    if "C" in "".join(layout.rows):
        raise ValueError(f"Point{layout.name.capitalize()}'s chasm cuts its free space in "
                         "two: there is no one random walk to take a Fiedler vector of")
    rows = []
    for row in layout.rows:
        line = "".join((" " if c in "0rB" else "X") * per_cell for c in row)
        rows.extend([line] * per_cell)
    return parse_map("\n".join(rows), name=f"point-{layout.name}-{per_cell}")


def square_of(layout: Layout, grid: GridMap, xy: np.ndarray, per_cell: int) -> np.ndarray:
    """(N,) the free-square index of each world point (-1 where it is not in a free square)."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    x0, y0 = layout.centre(0, 0)
    size = layout.cell_size / per_cell
    col = np.floor((xy[:, 0] - (x0 - layout.cell_size / 2)) / size).astype(np.int64)
    row = np.floor((xy[:, 1] - (y0 - layout.cell_size / 2)) / size).astype(np.int64)
    inside = (row >= 0) & (row < grid.height) & (col >= 0) & (col < grid.width)
    index = np.full(len(xy), -1, dtype=np.int64)
    index[inside] = grid.index_grid[row[inside], col[inside]]
    return index


def cell_means(values: np.ndarray, squares: np.ndarray, n_squares: int) -> tuple[np.ndarray,
                                                                                   np.ndarray]:
    """The mean of `values` over the states in each square, and how many states each holds
    (a square no state fell in has mean NaN)."""
    valid = squares >= 0
    counts = np.bincount(squares[valid], minlength=n_squares)
    sums = np.bincount(squares[valid], weights=np.asarray(values)[valid], minlength=n_squares)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, sums / counts, np.nan), counts


def point_reach_trials(task: str, option, rng: np.random.Generator, *, tries: int = 20,
                       epsilon: float = 0.05, max_steps: int | None = None,
                       observe_block: bool = False, on_arrival=None):
    """Run `option` `tries` times from the task's start (a random heading each time), each
    step a uniformly random action with probability `epsilon`, until its termination set, the
    goal or `max_steps` (default: the option's cap, else 1000). Returns
    `option_diagnostics.ReachTrials`: reached, steps, (x, y) positions with NaN padding, the
    observation each run ended in and whether it ended in the chasm. `on_arrival(env, obs,
    info)`, where given, is called in each run that arrives, with the env as it arrived (it may
    go on stepping it), and its results are `after`."""
    from covering.option_diagnostics import ReachTrials

    if tries < 1 or not 0 <= epsilon <= 1:
        raise ValueError(f"need tries >= 1 and epsilon in [0, 1], got {tries}, {epsilon}")
    limit = int(max_steps or option.max_steps or 1000)
    env = PointEnv(task, observe_block=observe_block)
    low, high = ACTION_LOW, ACTION_HIGH
    reached = np.zeros(tries, dtype=bool)
    steps = np.zeros(tries, dtype=np.int64)
    positions = np.full((tries, limit + 1, 2), np.nan)
    final_obs, fell = [], np.zeros(tries, dtype=bool)
    after = [None] * tries
    for i in range(tries):
        obs, _ = env.reset(seed=int(rng.integers(2**31)))
        info = {"fell": False, "goal_reached": False}
        positions[i, 0] = obs[:2]
        reached[i] = bool(option.termination(obs[None])[0])
        while not reached[i] and steps[i] < limit:
            action = option.policy(obs[None])[0]
            if rng.random() < epsilon:
                action = rng.uniform(low, high)
            obs, _, terminated, _, info = env.step(np.clip(action, low, high))
            steps[i] += 1
            positions[i, steps[i]] = obs[:2]
            reached[i] = bool(option.termination(obs[None])[0])
            fell[i] = info["fell"]
            if terminated:
                break
        final_obs.append(obs)
        if on_arrival is not None and reached[i]:
            after[i] = on_arrival(env, obs, info)
    return ReachTrials(reached, steps, positions, np.array(final_obs), fell,
                       after if on_arrival is not None else None)


def walk_positions(data: Transitions, steps: int) -> np.ndarray:
    """(episodes, steps + 1, 2) the (x, y) of each episode of `sample_point` data, NaN after an
    episode that ended early (at the goal)."""
    from covering.options import segment_starts

    starts = segment_starts(data)
    ends = np.append(starts[1:], data.size)
    positions = np.full((len(starts), steps + 1, 2), np.nan)
    for i, (a, b) in enumerate(zip(starts, ends, strict=True)):
        positions[i, 0] = data.obs[a, :2]
        positions[i, 1:b - a + 1] = data.next_obs[a:b, :2]
    return positions


def corridor_distance(layout: Layout, xy: np.ndarray, per_cell: int = 4) -> np.ndarray:
    """(N,) path distance from the start to each world point through the free space (the
    shortest 4-neighbour path over squares of side cell_size / per_cell, start square to the
    point's square); NaN for points in no free square, inf for a square the start cannot
    reach. A layout with a chasm has no such distance (`free_space_grid` refuses it)."""
    from scipy.sparse.csgraph import shortest_path

    grid = free_space_grid(layout, per_cell)
    start = square_of(layout, grid, np.zeros((1, 2)), per_cell)[0]
    hops = shortest_path(grid.adjacency() > 0, unweighted=True, indices=start)
    squares = square_of(layout, grid, xy, per_cell)
    distance = np.full(len(squares), np.nan)
    inside = squares >= 0
    distance[inside] = hops[squares[inside]] * layout.cell_size / per_cell
    return distance


def farthest_along(layout: Layout, walks: np.ndarray) -> np.ndarray:
    """(walks,) the largest `corridor_distance` each walk (walks, T, 2; NaN padded) reaches."""
    flat = walks.reshape(-1, 2)
    known = ~np.isnan(flat[:, 0])
    distance = np.full(len(flat), np.nan)
    distance[known] = corridor_distance(layout, flat[known])
    return np.nanmax(distance.reshape(walks.shape[:2]), axis=1)


TIME_COLUMN = 6
"""The observation's 0.001 t (`covering.envs.point.env`)."""


def f_columns(f_inputs: str, obs_dim: int) -> tuple[int, ...] | None:
    """The observation columns f is learned over for `PointDiscoveryConfig.f_inputs`."""
    if f_inputs == "observation":
        return None
    if f_inputs == "position":
        return (0, 1)
    if f_inputs == "positions":   # the robot's x, y and the block's x, y, z after the time
        return (0, 1, *range(TIME_COLUMN + 1, obs_dim))
    return tuple(c for c in range(obs_dim) if c != TIME_COLUMN)


def option_learner(data: Transitions, discovery, ddpg):
    """The DDPG option learner for `data`: over the observation columns
    `discovery.policy_inputs` names, inputs scaled by the data's range, outputs by the robot's
    action space, targets clipped to [0, 1] on the goal reward."""
    from covering.learners.ddpg import DDPGPolicyLearner

    columns = f_columns(discovery.policy_inputs, data.obs.shape[1])
    obs = data.obs if columns is None else data.obs[:, columns]
    return DDPGPolicyLearner(tuple(obs.min(axis=0)), tuple(obs.max(axis=0)),
                             tuple(ACTION_LOW), tuple(ACTION_HIGH), ddpg,
                             bounds=(0.0, 1.0) if discovery.option_reward == "goal" else None,
                             columns=columns)


def point_policy_record(discovery, ddpg) -> dict:
    """How the point options' policies were learned, as saved options record it."""
    return {"learner": "ddpg", "reward": discovery.option_reward, "gamma": ddpg.gamma,
            "max_steps": discovery.max_option_steps or None}


def build_point_option(task: str, options: tuple, *, discovery, eigen, ddpg, seed: int,
                       index: int, observe_block: bool = False, log=None, previous=None):
    """Algorithm 1 for option `index`, from its own generators: sample with `options`
    (`option_data`), learn f, build the option with a DDPG policy. An option that is the other
    end of the one before (`discovery.other_end`) is built from that one's data, sampled
    again from its generators, its traps found as it found them, and its f (`previous`, a
    `DiscoveredOption`) flipped."""
    started = time.perf_counter()
    if discovery.other_end(index):
        rng = np.random.default_rng([seed, 7, index - 1])
        data = option_data(task, options[:-1], discovery, rng, seed=seed, index=index - 1,
                           observe_block=observe_block)
        draw = np.random.default_rng([seed, 8, index - 1]).integers(2**31)
        trapped = (discovery_traps(data, discovery, np.random.default_rng(draw))
                   if discovery.finds_traps(index) else None)
        return point_option(data, discovery, eigen, ddpg, rng,
                            np.random.default_rng([seed, 8, index]), index, started, log=log,
                            trapped=trapped, f=previous.eigenfunction.flipped())
    rng = np.random.default_rng([seed, 7, index])
    data = option_data(task, options, discovery, rng, seed=seed, index=index,
                       observe_block=observe_block, log=log)

    def arrivals(option) -> int:   # tries from the start that arrive without falling
        trials = point_reach_trials(task, option, np.random.default_rng([seed, 10, index]),
                                    observe_block=observe_block)
        return int((trials.reached & ~trials.fell).sum())

    return point_option(data, discovery, eigen, ddpg, rng, np.random.default_rng([seed, 8, index]),
                        index, started, log=log,
                        fits=discovery.first_policy_fits if index == 0 else 1, score=arrivals)


def option_data(task: str, options: tuple, discovery, rng: np.random.Generator, *, seed: int,
                index: int, observe_block: bool = False, log=None) -> Transitions:
    """The transitions option `index` is made from, drawn from `rng`: the uniform random
    behaviour with `options`. With `discovery.later_restart` "traps" an option after the first
    samples twice: the traps of the first sample (`find_trap_region`, drawn from (seed, 9,
    index)) end the episodes of the second, which is returned. With `discovery.later_opening`
    "previous" every episode of an option after the first opens with the option before it,
    with "all" with each option so far in turn; with `discovery.later_walk` "primitives" the
    random behaviour of an option after the first picks among primitives alone."""
    opening = discovery.opening(options) if index else ()
    walk = options if not index or discovery.later_walk == "options" else ()

    def sample(restart=None):
        return sample_point(task, discovery.episodes, discovery.steps, rng, options=walk,
                            observe_block=observe_block, action_repeat=discovery.action_repeat,
                            restart=restart, opening=opening)

    data = sample()
    if index and discovery.later_restart == "traps":
        _, region = discovery_trap_region(data, discovery, np.random.default_rng([seed, 9, index]))
        episodes = int((~data.continues).sum())
        data = sample(region)
        if log is not None:
            log(f"option {index + 1}: {int(region.trapped.sum())} trap clusters in the first "
                f"sample ({episodes} episodes); the second, restarted there: "
                f"{int((~data.continues).sum())} episodes")
    return data


def discovery_traps(data: Transitions, discovery, rng: np.random.Generator) -> np.ndarray:
    """`covering.traps.find_traps` on `data` with the trap settings of `discovery`."""
    return discovery_trap_region(data, discovery, rng)[0]


def discovery_trap_region(data: Transitions, discovery, rng: np.random.Generator):
    """`covering.traps.find_trap_region` on `data` with the trap settings of `discovery`:
    (marks, region)."""
    from covering.traps import find_trap_region

    return find_trap_region(data, clusters=discovery.trap_clusters, dwell=discovery.trap_dwell,
                            tolerance=discovery.trap_tolerance,
                            columns=f_columns(discovery.trap_inputs, data.obs.shape[1]),
                            rng=rng)


def point_option(data: Transitions, discovery, eigen, ddpg, f_rng: np.random.Generator,
                 policy_rng: np.random.Generator, index: int, started: float, *, log=None,
                 trapped: np.ndarray | None = None, fits: int = 1, score=None, f=None):
    """Learn f on `data` (its seed from `f_rng`) and build option `index` from them with a
    DDPG policy (Algorithm 1), offline and online alike; `started` is when its work began.
    `discovery.for_option(index)` says what f is learned over and from, its sign and k.
    `trapped` marks the transitions that end in a trap (`build_option`); by default
    `covering.traps.find_traps` finds them where `discovery.traps` is not "kept" or the
    option is made from the data outside traps. `discovery.initiation` "outside-traps" finds
    them as a region too (one draw of `policy_rng` either way), and the option does not
    start there. With `fits` > 1 the policy is fitted that many times (the first from
    `policy_rng`, the others from generators drawn from it after) and the option kept is the
    first of those with the highest `score(option)`. A given (oriented) `f` is used as it
    is: not learned, not flipped."""
    from covering.eigenfunction import train_eigenfunction
    from covering.options import DiscoveredOption, build_option, segment_starts, trapped_states
    from covering.types import kept_rows

    if fits > 1 and score is None:
        raise ValueError(f"{fits} policy fits need a score to choose among them: pass score=")
    settings = discovery.for_option(index)
    avoid = marks = None
    if discovery.initiation == "outside-traps":
        marks, avoid = discovery_trap_region(
            data, discovery, np.random.default_rng(policy_rng.integers(2**31)))
    if trapped is None and discovery.finds_traps(index):
        trapped = marks if marks is not None else discovery_traps(
            data, discovery, np.random.default_rng(policy_rng.integers(2**31)))
    f_data, handling = data, "unrewarded" if discovery.traps == "unrewarded" else "excluded"
    if settings.data == "outside-traps":   # f, beta' and the goal reward outside the traps
        f_data = kept_rows(data, ~trapped & ~trapped_states(trapped, data.continues))
        handling = "excluded"
    stats, orient = {"seconds": 0.0}, "none" if f is not None else settings.orient
    if f is None:
        f, stats = train_eigenfunction(f_data, eigen, seed=int(f_rng.integers(2**31)),
                                       columns=f_columns(settings.f_inputs, data.obs.shape[1]))

    def fit(rng: np.random.Generator):
        return build_option(data, f, settings.k, option_learner(data, discovery, ddpg),
                            orient=orient, start_obs=data.obs[segment_starts(data)],
                            rng=rng, reward=discovery.option_reward,
                            max_steps=discovery.max_option_steps or None,
                            trapped=trapped, trap_handling=handling, avoid=avoid)

    option, oriented = fit(policy_rng)
    if fits > 1:
        fit_seeds = policy_rng.integers(2**31, size=fits - 1)
        candidates = [option] + [fit(np.random.default_rng(int(s)))[0] for s in fit_seeds]
        scores = [score(candidate) for candidate in candidates]
        option = candidates[int(np.argmax(scores))]
        if log is not None:
            log(f"option {index + 1}: {fits} policy fits score {scores}, "
                f"fit {int(np.argmax(scores)) + 1} kept")
    seconds = time.perf_counter() - started
    if log is not None:
        log(f"option {index + 1}: {data.size} transitions"
            + ("" if f_data is data else f", f from the {f_data.size} outside traps")
            + f", f in {stats['seconds']:.0f} s, "
            f"threshold {option.threshold:.4f}, policy {option.policy.info}, {seconds:.0f} s"
            + ("" if trapped is None else f", {int(trapped.sum())} transitions into traps")
            + ("" if avoid is None else
               f", not started in {int(avoid.trapped.sum())} of {len(avoid.trapped)} clusters"))
    return DiscoveredOption(option, oriented, data.size, seconds)


def point_online_builder(discovery, eigen, ddpg, seed: int, *, log=None):
    """Online discovery's `build` for the point tasks (`covering.online`): option `index`
    learns f and its DDPG policy on the agent's transitions from its own generator (seed, 17,
    index), as offline (`point_option`)."""

    def build(data: Transitions, options: tuple, index: int):
        rng = np.random.default_rng([seed, 17, index])
        return point_option(data, discovery, eigen, ddpg, rng, rng, index, time.perf_counter(),
                            log=log)

    return build


def discover_point_options(n_options: int, task: str, *, discovery, eigen, ddpg, seed: int,
                           observe_block: bool = False, log=None, progress: bool = False,
                           cache=None):
    """Algorithm 1, `n_options` times, each option's data sampled with the ones before it:
    `DiscoveredOption`s with their (oriented) f. Each option draws from its own generators,
    so one seed gives one list, and dco-1's option is dco-3's first: with a `cache`
    (`covering.cache.DiscoveryCache`) each option is computed once and read back after. A
    cache key pins the task, every setting the option reads (the first reads none of the
    later_ ones), the seed and the chain of options before."""
    import functools

    from covering.cache import option_key
    from covering.config import settled, to_dict

    log = log or (lambda message: None)
    env = point_env_name(task, observe_block)
    policy = point_policy_record(discovery, ddpg)
    found, previous = [], None
    for i in tqdm(range(n_options), desc="discover options", unit="option",
                  disable=not progress):
        build = functools.partial(build_point_option, task, tuple(d.option for d in found),
                                  discovery=discovery, eigen=eigen, ddpg=ddpg, seed=seed,
                                  index=i, observe_block=observe_block, log=log,
                                  previous=found[-1] if found else None)
        if cache is None:
            found.append(build())
            continue
        read = discovery if i else discovery.without_later()   # what option i depends on
        parts = {"env": env, "discovery": settled(to_dict(read), "discovery."),
                 "eigen": to_dict(eigen), "ddpg": settled(to_dict(ddpg), "ddpg."),
                 "seed": seed, "index": i, "previous": previous}
        misses = cache.misses
        found.append(cache.option(parts, env, build, {"basis": None, "policy": policy}))
        if cache.misses == misses:
            log(f"option {i + 1}: read from the cache")
        previous = option_key(parts)
    return found
