"""Options from pixels in Atari (the paper's Section 4.3): random play, f from single frames,
the k-th percentile termination set, and a double-DQN option policy over f's trunk; then where
each option terminates, against where random play goes.

- `sample_atari`: frames of the uniform random behaviour over the primitives and the options
  so far, as single 84 x 84 frames (uint8, channels last: f's input), with the player's screen
  position after every step.
- `TrunkDQNLearner`: the option policy. The paper's Q-network is f's network (two conv layers,
  400 units, one output per action); here the option shares f's trained conv layers, frozen,
  and learns the 400 units and the outputs by offline double DQN on their features.
- `discover_atari_options`: Algorithm 1 once per option.
- `option_ends`, `random_ends`: each option run from the start until it terminates, and random
  play for as many steps, the ends of both (the paper's Figure 4h-j).
- `below_median_share`, `separation`: the numbers that say whether the options go where random
  play does not, and to different places.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch
from tqdm.auto import tqdm

from covering.envs.atari import make_atari
from covering.types import Transitions


@dataclass(frozen=True)
class AtariData:
    """Random play: the transitions (frames (N, 84, 84, 1) uint8), and after each step the
    player's screen position (N, 2), in Montezuma the room (N,) (0 elsewhere), the lives left
    (N,), and the step of the episode it was (N,; 1 for the first)."""

    transitions: Transitions
    xy: np.ndarray
    room: np.ndarray
    lives: np.ndarray
    t: np.ndarray


def frame(obs: np.ndarray, rows: slice = slice(None)) -> np.ndarray:
    """The single frame of a `make_atari(frame_stack=1)` observation, channels last, cut to
    `rows`."""
    return np.moveaxis(np.asarray(obs), 0, -1)[rows]


def view_rows(game: str, field_only: bool) -> slice:
    """The rows of a frame f sees: the playing field alone (`field_only`: the score and the
    lives left, clocks that random play only ever moves one way, cut off, as DQN cut its
    frames to the playing area) or the whole frame."""
    from covering.envs.atari import GAMES

    return GAMES[game].field_rows() if field_only else slice(None)


def life_lost(info: dict, lives: int) -> bool:
    """Whether the step that gave `info` cost a life (`lives`: those left before it)."""
    return int(info["lives"]) < lives


def choose(options: tuple, current: np.ndarray, n_actions: int,
           rng: np.random.Generator):
    """The uniform random behaviour's pick: a primitive action (an int) or one of the
    options whose initiation set holds the frame, all alike likely."""
    available = [o for o in options if o.initiation(current[None])[0]]
    pick = int(rng.integers(n_actions + len(available)))
    return pick if pick < n_actions else available[pick - n_actions]


def option_action(option, current: np.ndarray, n_actions: int, epsilon: float,
                  rng: np.random.Generator) -> int:
    """The option policy's action, or with probability `epsilon` a uniformly random one."""
    if rng.random() < epsilon:
        return int(rng.integers(n_actions))
    return int(option.policy(current[None])[0])


def sample_atari(game: str, frames: int, steps: int, rng: np.random.Generator, *,
                 options: tuple = (), max_option_steps: int = 300, epsilon: float = 0.05,
                 life_loss_ends: bool = False, field_only: bool = False,
                 progress: bool = False) -> AtariData:
    """`frames` agent steps of the uniform random behaviour, in episodes of at most `steps`
    (the last cut at the budget): at every decision a uniform choice among the primitive
    actions and the options that initiate (each run until its termination set, its cap or
    the episode's end). With `life_loss_ends` an episode ends at its first life lost;
    `field_only` cuts the frames to the playing field (`view_rows`)."""
    if frames < 1 or steps < 1:
        raise ValueError(f"frames and steps must be positive, got {frames} and {steps}")
    env = make_atari(game, frame_stack=1)
    rows = view_rows(game, field_only)
    n_actions = int(env.action_space.n)
    obs, actions, next_obs, continues, xy, room, lives, times = [], [], [], [], [], [], [], []
    bar = tqdm(total=frames, desc=f"random play ({game})", unit="frame", disable=not progress)
    while len(obs) < frames:
        observation, info = env.reset(seed=int(rng.integers(2**31)))
        current, running, ran, left = frame(observation, rows), None, 0, int(info["lives"])
        for t in range(steps):
            if running is None:
                running, ran = choose(options, current, n_actions, rng), 0
            if isinstance(running, int):
                action, running = running, None
            else:
                action = option_action(running, current, n_actions, epsilon, rng)
            observation, _, terminated, truncated, info = env.step(action)
            nxt = frame(observation, rows)
            ended = (terminated or truncated or t == steps - 1 or len(obs) == frames - 1
                     or (life_loss_ends and life_lost(info, left)))
            obs.append(current)
            actions.append(action)
            next_obs.append(nxt)
            continues.append(not ended)
            xy.append(info["xy"])
            room.append(info.get("room", 0))
            lives.append(info["lives"])
            times.append(t + 1)
            current, ran = nxt, ran + 1
            if running is not None and (running.termination(nxt[None])[0]
                                        or ran >= max_option_steps):
                running = None
            bar.update()
            if ended:
                break
    bar.close()
    env.close()
    data = Transitions(np.array(obs), np.array(actions, dtype=np.int64), np.array(next_obs),
                       np.array(continues, dtype=bool))
    return AtariData(data, np.array(xy, dtype=np.float64), np.array(room, dtype=np.int64),
                     np.array(lives, dtype=np.int64), np.array(times, dtype=np.int64))


# --- the option policy: double DQN over f's conv trunk ---------------------------------------

class Trunk:
    """f's conv layers (frozen) as a feature map: frames (N, H, W, C) uint8 -> (N, F)
    float32, with f's own input scaling. A copy of them runs in channels-last memory format,
    1.36x faster than f's own (`benchmarks/atari_cnn_speed.py`)."""

    def __init__(self, eigenfunction, batch_size: int = 1024):
        import copy

        net = eigenfunction.net
        if not net.is_image:
            raise ValueError("the trunk is f's conv layers: f must be learned from frames")
        self.net, self.batch_size = net, batch_size
        self.torso = copy.deepcopy(net.body[0]).to(memory_format=torch.channels_last)

    def __call__(self, frames: np.ndarray) -> np.ndarray:
        out = []
        with torch.no_grad():
            for start in range(0, len(frames), self.batch_size):
                x = torch.as_tensor(np.asarray(frames[start:start + self.batch_size]))
                x = ((x.float() - self.net.obs_mean) / self.net.obs_std).permute(0, 3, 1, 2)
                out.append(self.torso(x.contiguous(memory_format=torch.channels_last)).numpy())
        return np.concatenate(out) if out else np.zeros((0, 0), dtype=np.float32)


@dataclass(frozen=True)
class TrunkPolicy:
    """The greedy policy of a double DQN over the trunk's features of a batch of frames."""

    trunk: Trunk
    head: object    # covering.learners.dqn.NetworkGreedyPolicy over the features

    @property
    def info(self) -> dict:
        """How the fit went, for logs (the head's)."""
        return self.head.info

    def __call__(self, frames: np.ndarray) -> np.ndarray:
        return self.head(self.trunk(frames))


@dataclass(frozen=True)
class TrunkDQNLearner:
    """A `PolicyLearner` for `covering.options.build_option`: offline double DQN (`config`)
    over `trunk`'s features, inputs scaled by the largest feature in the data, targets clipped
    to `bounds` (the goal reward's [0, 1])."""

    trunk: Trunk
    n_actions: int
    config: object
    bounds: tuple[float, float] | None = None

    def fit(self, data: Transitions, reward: np.ndarray, terminal: np.ndarray,
            rng: np.random.Generator) -> TrunkPolicy:
        from covering.learners.dqn import DQNPolicyLearner

        features, next_features = self.trunk(data.obs), self.trunk(data.next_obs)
        width = features.shape[1]
        top = float(max(features.max(), next_features.max(), 1e-6))
        head = DQNPolicyLearner(self.n_actions, (0.0,) * width, (top,) * width, self.config,
                                self.bounds).fit(
            data._replace(obs=features, next_obs=next_features), reward, terminal, rng)
        return TrunkPolicy(self.trunk, head)


def atari_option(data: AtariData, n_actions: int, discovery, eigen, dqn,
                 f_rng: np.random.Generator, policy_rng: np.random.Generator, index: int, *,
                 log=None):
    """Learn f on the frames of `data` and build option `index` from it (Algorithm 1)."""
    from covering.eigenfunction import train_eigenfunction
    from covering.options import DiscoveredOption, build_option, segment_starts

    started = time.perf_counter()
    transitions = data.transitions
    f, stats = train_eigenfunction(transitions, eigen, seed=int(f_rng.integers(2**31)))
    learner = TrunkDQNLearner(Trunk(f), n_actions, dqn,
                              (0.0, 1.0) if discovery.option_reward == "goal" else None)
    option, f = build_option(transitions, f, discovery.k, learner, orient="away",
                             start_obs=transitions.obs[segment_starts(transitions)],
                             rng=policy_rng, reward=discovery.option_reward,
                             max_steps=discovery.max_option_steps)
    seconds = time.perf_counter() - started
    if log is not None:
        log(f"option {index + 1}: {transitions.size} frames, f in {stats['seconds']:.0f} s, "
            f"threshold {option.threshold:.4f}, policy {option.policy.info}, {seconds:.0f} s")
    return DiscoveredOption(option, f, transitions.size, seconds), stats


def discover_atari_options(config, seed: int, *, log=None, progress: bool = False):
    """Algorithm 1, `config.options` times, each option's random play including the ones
    before it, each from its own generators (seed, 7, index) and (seed, 8, index). Returns
    the `DiscoveredOption`s, the random play each was learned from, and f's training
    statistics."""
    discovery = config.discovery
    env = make_atari(config.game, frame_stack=1)
    n_actions = int(env.action_space.n)
    env.close()
    found, plays, stats = [], [], []
    for i in range(config.options):
        rng = np.random.default_rng([seed, 7, i])
        play = sample_atari(config.game, discovery.frames, discovery.steps, rng,
                            options=tuple(d.option for d in found),
                            max_option_steps=discovery.max_option_steps,
                            epsilon=discovery.epsilon, life_loss_ends=discovery.life_loss_ends,
                            field_only=discovery.field_only, progress=progress)
        option, trained = atari_option(play, n_actions, discovery, config.eigen, config.dqn,
                                       rng, np.random.default_rng([seed, 8, i]), i, log=log)
        found.append(option)
        plays.append(play)
        stats.append(trained)
    return found, plays, stats


# --- where the options go -------------------------------------------------------------------

@dataclass(frozen=True)
class Ends:
    """Runs from the start: where each ended (xy (R, 2), room (R,)), after how many steps,
    and whether it ended in the option's termination set (all False for random play)."""

    xy: np.ndarray
    room: np.ndarray
    steps: np.ndarray
    terminated: np.ndarray


def option_ends(game: str, option, runs: int, rng: np.random.Generator, *, epsilon: float,
                max_steps: int, life_loss_ends: bool = False, field_only: bool = False) -> Ends:
    """`option` run from the start `runs` times (epsilon-greedy), each until it terminates,
    reaches `max_steps` or the episode ends (or a life is lost, with `life_loss_ends`)."""
    env = make_atari(game, frame_stack=1)
    n_actions, rows = int(env.action_space.n), view_rows(game, field_only)
    xy, room, steps, terminated = [], [], [], []
    for _ in range(runs):
        observation, info = env.reset(seed=int(rng.integers(2**31)))
        current, done, ran, left = frame(observation, rows), False, 0, int(info["lives"])
        while not done:
            observation, _, over, cut, info = env.step(
                option_action(option, current, n_actions, epsilon, rng))
            current, ran = frame(observation, rows), ran + 1
            done = bool(option.termination(current[None])[0])
            if (done or over or cut or ran >= max_steps
                    or (life_loss_ends and life_lost(info, left))):
                break
        xy.append(info["xy"])
        room.append(info.get("room", 0))
        steps.append(ran)
        terminated.append(done)
    env.close()
    return Ends(np.array(xy), np.array(room), np.array(steps), np.array(terminated))


def random_ends(game: str, lengths: np.ndarray, rng: np.random.Generator, *,
                life_loss_ends: bool = False) -> Ends:
    """Random play from the start for each of `lengths` steps (or until the episode ends, or
    a life is lost with `life_loss_ends`): where it is then."""
    env = make_atari(game, frame_stack=1)
    n_actions = int(env.action_space.n)
    xy, room, steps = [], [], []
    for length in lengths:
        _, info = env.reset(seed=int(rng.integers(2**31)))
        ran, left = 0, int(info["lives"])
        while ran < length:
            _, _, over, cut, info = env.step(int(rng.integers(n_actions)))
            ran += 1
            if over or cut or (life_loss_ends and life_lost(info, left)):
                break
        xy.append(info["xy"])
        room.append(info.get("room", 0))
        steps.append(ran)
    env.close()
    return Ends(np.array(xy), np.array(room), np.array(steps), np.zeros(len(lengths), bool))


CELL = 8
"""Side of the square cells (screen pixels) random play's visitation density is counted in."""


def visitation(xy: np.ndarray, room: np.ndarray):
    """Random play's visitation density as a function of (xy, room): the share of positions
    in the same room and `CELL`-pixel cell (0 in a room or cell it never visited)."""
    keys = np.c_[room, np.floor(np.asarray(xy) / CELL)].astype(np.int64)
    cells, counts = np.unique(keys, axis=0, return_counts=True)
    table = {tuple(c): n / len(keys) for c, n in zip(cells, counts, strict=True)}

    def density(points: np.ndarray, rooms: np.ndarray) -> np.ndarray:
        at = np.c_[rooms, np.floor(np.asarray(points) / CELL)].astype(np.int64)
        return np.array([table.get(tuple(a), 0.0) for a in at])

    return density


def below_median_share(points: np.ndarray, rooms: np.ndarray, play_xy: np.ndarray,
                       play_room: np.ndarray) -> float | None:
    """The share of `points` where random play's visitation density is below its median: the
    density at each point against the density at random play's own positions (half of
    random play's positions are below that median, by definition, up to ties). None without
    points."""
    if len(points) == 0:
        return None
    density = visitation(play_xy, play_room)
    median = float(np.median(density(play_xy, play_room)))
    return float(np.mean(density(points, rooms) < median))


def separation(groups: list[np.ndarray]) -> dict:
    """How far apart the groups of points lie: the mean distance between their centroids,
    against the mean distance of a point to its own group's centroid (the spread)."""
    groups = [np.asarray(g, dtype=np.float64) for g in groups if len(g)]
    if len(groups) < 2:
        return {"centroid_distance": None, "spread": None, "ratio": None}
    centroids = np.array([g.mean(axis=0) for g in groups])
    apart = [np.linalg.norm(a - b) for i, a in enumerate(centroids) for b in centroids[i + 1:]]
    spread = float(np.mean(np.concatenate([np.linalg.norm(g - c, axis=1)
                                           for g, c in zip(groups, centroids, strict=True)])))
    distance = float(np.mean(apart))
    return {"centroid_distance": distance, "spread": spread,
            "ratio": distance / spread if spread > 0 else None}
