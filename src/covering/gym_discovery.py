"""Deep covering options on any Gymnasium environment (Algorithm 1, as in the paper's domains).

Per option, in one loop (`discover_gym_options`):
1. sample: episodes of the uniform random behaviour over the primitive actions and the options
   found so far whose initiation set holds the observation (`sample_env`; each option runs
   until its termination set, its duration cap or the episode's end);
2. learn f on the sampled transitions (`covering.eigenfunction.train_eigenfunction`: an MLP
   over a vector observation, the paper's CNN over an image);
3. build the option (`covering.options.build_option`): the k-th percentile termination set, f
   oriented away from the start, and the option policy learned off-policy, by double DQN
   where the actions are discrete (over f's conv trunk for images) and by DDPG where they are
   continuous;
4. add it and repeat.

Option i draws from its own generators (seed, 7, i) and (seed, 8, i), so one seed gives one
set of options.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

from covering.types import Transitions


def uniform_primitive(space: gym.Space) -> Callable[[np.random.Generator], object]:
    """A uniformly random primitive action of `space`, from the caller's generator: an id of a
    Discrete space, a vector of a bounded Box."""
    if isinstance(space, gym.spaces.Discrete):
        n, start = int(space.n), int(space.start)
        return lambda rng: start + int(rng.integers(n))
    if isinstance(space, gym.spaces.Box) and space.is_bounded():
        low, high = space.low.astype(np.float64), space.high.astype(np.float64)
        return lambda rng: rng.uniform(low, high)
    raise ValueError(f"the random behaviour needs a Discrete or a bounded Box action space, "
                     f"got {space}")


def sample_env(env: gym.Env, episodes: int, steps: int, rng: np.random.Generator, *,
               options: tuple = (), primitive: Callable | None = None, action_repeat: int = 1,
               reset_options: Callable | None = None, clip: tuple | None = None,
               restart: Callable[[np.ndarray], np.ndarray] | None = None,
               opening: tuple = (), progress: bool = False, desc: str = "sample") -> Transitions:
    """`episodes` episodes of at most `steps` steps of the uniform random behaviour in `env`:
    at every decision a uniform choice among a primitive (`primitive(rng)`, held for
    `action_repeat` steps; by default uniform over the action space) and each option whose
    initiation set holds the observation (run until it stops: its set, its cap or a chance
    stop). An episode that terminates or is truncated ends there. `reset_options(rng)` gives
    each reset's options; `clip` = (low, high) bounds an option's continuous actions.

    With `restart` (a batch of observations -> bool, like `covering.traps.TrapRegion`) the
    budget is `episodes * steps` steps rather than `episodes` episodes: an episode also ends
    where it arrives in `restart`, and new episodes begin until the budget is spent, so
    that steps a trap would hold go to the rest of the state space instead.

    With `opening` (options) each episode first runs each of them in turn, one whose
    initiation set holds where the one before stopped, until it stops (an option whose set
    does not hold is passed over), and the random behaviour goes on from wherever they left
    the agent: the walk starts where those options lead, in the episode's own steps."""
    if episodes < 1 or steps < 1:
        raise ValueError(f"episodes and steps must be positive, got {episodes} and {steps}")
    if action_repeat < 1:
        raise ValueError(f"action_repeat must be at least 1, got {action_repeat}")
    primitive = primitive or uniform_primitive(env.action_space)
    obs, actions, next_obs, continues = [], [], [], []
    budget = episodes * steps
    bar = tqdm(total=episodes if restart is None else budget, desc=desc,
               unit="episode" if restart is None else "step", disable=not progress)
    sampled = 0   # episodes
    while (len(obs) < budget) if restart is not None else (sampled < episodes):
        sampled += 1
        start = None if reset_options is None else reset_options(rng)
        current, _ = env.reset(seed=int(rng.integers(2**31)), options=start)
        current = np.asarray(current)
        running, ran = None, 0   # the option being run, and its steps so far
        pending = list(opening)  # the opening options not yet run
        held = 0                 # steps the primitive's action has left
        length = steps if restart is None else min(steps, budget - len(obs))
        for t in range(length):
            while running is None and pending:
                first = pending.pop(0)
                if first.initiation(current[None])[0]:
                    running, ran = first, 0
            if running is None and held == 0:
                choices = [None, *(o for o in options if o.initiation(current[None])[0])]
                pick = int(rng.integers(len(choices))) if len(choices) > 1 else 0
                running, ran = choices[pick], 0
                if running is None:
                    action, held = primitive(rng), action_repeat
            if running is None:
                held -= 1
            else:
                action = running.policy(current[None])[0]
                action = np.clip(action, *clip) if clip is not None else action
            nxt, _, terminated, truncated, _ = env.step(
                np.asarray(action).item() if np.ndim(action) == 0 else action)
            nxt = np.asarray(nxt)
            ended = terminated or truncated or (restart is not None and restart(nxt[None])[0])
            obs.append(current)
            actions.append(action)
            next_obs.append(nxt)
            continues.append(not ended and t < length - 1)
            current, ran = nxt, ran + 1
            if running is not None and running.stops(nxt[None], ran, rng)[0]:
                running = None
            if ended:
                break
        bar.update(1 if restart is None else t + 1)
    bar.close()
    return Transitions(np.array(obs), np.array(actions), np.array(next_obs),
                       np.array(continues, dtype=bool))


def check_spaces(env: gym.Env) -> None:
    """A one-line error unless `env` has what discovery supports: a Box observation, a vector
    (D,) or an image (H, W, C), and a Discrete (from 0) or bounded Box action space."""
    obs, act = env.observation_space, env.action_space
    if not isinstance(obs, gym.spaces.Box) or len(obs.shape) not in (1, 3):
        raise ValueError(f"discovery needs a Box observation, a vector (D,) or an image "
                         f"(H, W, C); this environment observes {obs}")
    discrete = isinstance(act, gym.spaces.Discrete) and int(act.start) == 0
    if not (discrete or (isinstance(act, gym.spaces.Box) and act.is_bounded()
                         and len(act.shape) == 1)):
        raise ValueError(f"discovery needs a Discrete action space (from 0) or a bounded Box of "
                         f"vectors; this environment acts in {act}")


def option_learner(env: gym.Env, data: Transitions, f, config, dqn, ddpg):
    """The option policy's off-policy learner: double DQN over discrete actions (over f's
    conv trunk where f sees images, else over the observation scaled by the data's range),
    DDPG over continuous ones; targets clipped to [0, 1] on the goal reward."""
    from covering.atari_discovery import Trunk, TrunkDQNLearner
    from covering.learners.ddpg import DDPGPolicyLearner
    from covering.learners.dqn import DQNPolicyLearner

    bounds = (0.0, 1.0) if config.option_reward == "goal" else None
    space = env.action_space
    if isinstance(space, gym.spaces.Discrete) and f.net.is_image:
        return TrunkDQNLearner(Trunk(f), int(space.n), dqn, bounds)
    if f.net.is_image:
        raise ValueError("continuous actions from images are not supported: give the "
                         "environment a vector observation, or discrete actions")
    low, high = tuple(data.obs.min(axis=0)), tuple(data.obs.max(axis=0))
    if isinstance(space, gym.spaces.Discrete):
        return DQNPolicyLearner(int(space.n), low, high, dqn, bounds)
    return DDPGPolicyLearner(low, high, tuple(space.low), tuple(space.high), ddpg,
                             bounds=bounds)


def discover_gym_options(env: gym.Env, n_options: int, *, config, eigen, dqn, ddpg,
                         seed: int = 0, progress: bool = False, log=None) -> list:
    """`n_options` options, one after another (the loop of the module docstring), option i
    from its own generators (seed, 7, i) for sampling and f and (seed, 8, i) for its
    policy. Returns `covering.options.DiscoveredOption`s."""
    import time

    from covering.eigenfunction import train_eigenfunction
    from covering.options import DiscoveredOption, build_option, segment_starts

    if n_options < 1:
        raise ValueError(f"n_options must be at least 1, got {n_options}")
    check_spaces(env)
    found: list = []
    for i in range(n_options):
        started = time.perf_counter()
        rng = np.random.default_rng([seed, 7, i])
        data = sample_env(env, config.episodes, config.steps, rng,
                          options=tuple(d.option for d in found), progress=progress,
                          desc=f"sample for option {i + 1}")
        f, stats = train_eigenfunction(data, eigen, seed=int(rng.integers(2**31)))
        option, f = build_option(data, f, config.k, option_learner(env, data, f, config, dqn,
                                                                   ddpg),
                                 orient=config.orient, start_obs=data.obs[segment_starts(data)],
                                 rng=np.random.default_rng([seed, 8, i]),
                                 reward=config.option_reward,
                                 max_steps=config.max_option_steps or None)
        seconds = time.perf_counter() - started
        found.append(DiscoveredOption(option, f, data.size, seconds))
        if log is not None:
            log(f"option {i + 1}: {data.size} transitions, f in {stats['seconds']:.1f} s, "
                f"threshold {option.threshold:.4f}, policy {option.policy.info}, "
                f"{seconds:.1f} s")
    return found


def make_env(env) -> gym.Env:
    """`env` itself, or the environment registered under the id `env`, with a one-line error
    for an id that is not registered."""
    if not isinstance(env, str):
        return env
    import covering.envs  # noqa: F401  (registers covering/...)

    try:
        return gym.make(env)
    except gym.error.Error as err:
        raise ValueError(f"{env!r} is not a registered Gymnasium environment ({err}): give a "
                         "registered id, e.g. MountainCar-v0, or import the package that "
                         "registers it") from None


def grid_options(env: gym.Env, n_options: int, seed: int, progress: bool, eigen=None) -> list:
    """A grid's own path: tabular options (`covering.grid_discovery`, f by `eigen` or its
    default), as `Option`s over the environment's observations."""
    from covering.config import DiscoveryConfig, EigenConfig
    from covering.envs.grid import cell_observations
    from covering.grid_discovery import discover_grid_options
    from covering.learners.tabular import ObservationIndex
    from covering.options import Option

    grid, kind = env.unwrapped.grid, env.unwrapped.obs_kind
    index = ObservationIndex(cell_observations(grid, kind))
    found = discover_grid_options(grid, n_options, eigen=eigen or EigenConfig(),
                                  discovery=DiscoveryConfig(obs=kind), seed=seed,
                                  progress=progress)

    def as_option(tabular) -> Option:
        return Option(initiation=lambda o: tabular.initiation[index(o)],
                      termination=lambda o: tabular.termination[index(o)],
                      policy=lambda o: tabular.policy[index(o)])

    return [as_option(d.option) for d in found]


def discover(env, n_options: int = 3, *, seed: int = 0, config=None, eigen=None, dqn=None,
             ddpg=None, progress: bool = False, log=None) -> list:
    """Deep covering options for `env` (an environment, or its registered id): a list of
    `covering.options.Option`s, ready for `covering.OptionsWrapper`. Pinball and grids take
    their own faster paths with their own defaults; any other environment with a Box
    observation and Discrete or bounded Box actions takes `discover_gym_options`, with
    `config` (a `GymDiscoveryConfig`), `eigen`, `dqn` and `ddpg` defaulting to the small-env
    settings of `covering.config.gym` (a grid takes `eigen` too)."""
    from covering.config.gym import GYM_DDPG, GYM_DQN, GYM_EIGEN, GymDiscoveryConfig
    from covering.envs.grid import GridEnv
    from covering.envs.pinball.env import PinballEnv

    env = make_env(env)
    if n_options < 1:
        raise ValueError(f"n_options must be at least 1, got {n_options}")
    inner = env.unwrapped
    if isinstance(inner, PinballEnv):
        from covering.discovery import discover_pinball_options

        found = discover_pinball_options(n_options, config=inner.config, seed=seed,
                                         progress=progress, log=log)
        return [d.option for d in found]
    if isinstance(inner, GridEnv):
        return grid_options(env, n_options, seed, progress, eigen)
    found = discover_gym_options(env, n_options, config=config or GymDiscoveryConfig(),
                                 eigen=eigen or GYM_EIGEN, dqn=dqn or GYM_DQN,
                                 ddpg=ddpg or GYM_DDPG, seed=seed, progress=progress, log=log)
    return [d.option for d in found]


def reach_from_start(env: gym.Env, option, rng: np.random.Generator, tries: int = 20) -> dict:
    """`option` run from `tries` resets of `env` (`covering.agent.run_option`): the share of
    runs that reached its termination set, and their median length (None where none did)."""
    from covering.agent import run_option

    steps = []
    for _ in range(tries):
        obs, _ = env.reset(seed=int(rng.integers(2**31)))
        *_, tau, _, _, reached = run_option(env, option, np.asarray(obs), 1.0, rng)
        if reached:
            steps.append(tau)
    return {"reach_rate": len(steps) / tries,
            "reach_steps_median": float(np.median(steps)) if steps else None}
