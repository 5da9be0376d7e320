"""Deep covering options: Algorithm 1 of Jinnai et al. (ICLR 2020), lines 3-7.

Given transitions H and a learned eigenfunction f:
  beta' = k-th percentile of f over the states of H          (line 3)
  termination set: f(s) < beta'; initiation set: its complement (lines 4-5)
  the option policy maximises the pseudo-reward r_o = f(s) - f(s'), learned off-policy on H
  (line 6): positive when f decreases, so the option heads for the termination set.

The sign of f is arbitrary and the paper never says which end becomes the termination set. By
default f is oriented so that the termination set lies away from the behaviour's start states
(f at those starts above the median): see specs/algorithm.md, "Errata". `orient="farthest"`
asks more of it: of the two candidate sets (the k-th percentile of f and of -f), the one the
behaviour's trajectories enter later, by the median first-entry step. When the behaviour runs
earlier options, their termination sets are entered early, so a new set there loses.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from covering.config import BUILD_ORIENTATIONS, ConfigError
from covering.types import Transitions

Policy = Callable[[np.ndarray], np.ndarray]
"""Maps a batch of observations (N, *obs_shape) to primitive actions (N,)."""


class PolicyLearner(Protocol):
    """Learns an option policy off-policy from a dataset and a pseudo-reward."""

    def fit(self, data: Transitions, reward: np.ndarray, terminal: np.ndarray,
            rng: np.random.Generator) -> Policy:
        """`reward[i]` is r_o of transition i; `terminal[i]` is True when its next state lies in
        the termination set (the option ends there: no bootstrap)."""
        ...


@dataclass(frozen=True)
class Option:
    """An option (I, pi, beta) with a deterministic termination set."""

    initiation: Callable[[np.ndarray], np.ndarray]
    """Batch of observations -> bool array, True where the option may start."""
    termination: Callable[[np.ndarray], np.ndarray]
    """Batch of observations -> bool array, True where the option stops."""
    policy: Policy
    """Batch of observations -> primitive actions."""
    threshold: float = float("nan")
    """beta': the option terminates where f(s) < threshold."""
    k: float = float("nan")
    """The percentile beta' was taken at."""
    inclusive: bool = False
    """True when the termination set is f <= beta' (ties at the minimum of f, see
    `build_option`)."""
    max_steps: int | None = None
    """Cap on one run's duration in primitive steps (None: no cap). An option that cannot
    reach its termination set would otherwise hold the agent for the rest of the episode."""
    stop_probability: float = 0.0
    """beta(s) beyond the termination set: the probability that a run ends after any step
    (DIAYN's skills as options: 0.1, and an empty termination set)."""
    avoid: Callable[[np.ndarray], np.ndarray] | None = None
    """Where the option does not start beyond its termination set, kept to be saved with it:
    the data's traps (`covering.traps.TrapRegion`, `threshold_option(avoid=)`), or None."""

    def __post_init__(self):
        if not 0 <= self.stop_probability <= 1:
            raise ConfigError("an option's stop_probability must be a probability in [0, 1], "
                              f"got {self.stop_probability}")

    def stops(self, next_obs: np.ndarray, steps: np.ndarray | int,
              rng: np.random.Generator | None = None) -> np.ndarray:
        """Where a run that has taken `steps` primitive steps and arrived in `next_obs` ends:
        in the termination set, at the duration cap, or by chance (`stop_probability`, drawn
        from `rng`, which an option that stops by chance needs)."""
        ended = np.asarray(self.termination(next_obs), dtype=bool)
        if self.max_steps is not None:
            ended = ended | (np.asarray(steps) >= self.max_steps)
        if self.stop_probability > 0:
            if rng is None:
                raise ValueError("this option stops by chance: pass rng= to stops()")
            ended = ended | (rng.random(ended.shape) < self.stop_probability)
        return ended


def capped(option: Option, steps: int) -> Option:
    """`option` with each run cut at `steps` primitive steps, or at its own cap where that is
    shorter."""
    if steps < 1:
        raise ConfigError(f"an option's cap must be at least 1 step, got {steps}")
    cap = steps if option.max_steps is None else min(int(steps), option.max_steps)
    return dataclasses.replace(option, max_steps=cap)


@dataclass(frozen=True)
class DiscoveredOption:
    """An option with what it was built from."""

    option: Option
    eigenfunction: object          # oriented: the termination set is f < option.threshold
    data_size: int                 # transitions f and the policy were learned from
    seconds: float


def percentile_threshold(values: np.ndarray, k: float) -> float:
    """beta' = the k-th percentile of f over the dataset's states (Algorithm 1, line 3)."""
    if not 0 <= k <= 100:
        raise ConfigError(f"percentile k must be in [0, 100], got {k}")
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0:
        raise ValueError("no values of f to take a percentile of: the dataset is empty")
    if not np.isfinite(values).all():
        raise ValueError("f holds NaN or infinite values on the dataset: relearn f")
    return float(np.percentile(values, k))


def pseudo_reward(f_s: np.ndarray, f_next: np.ndarray) -> np.ndarray:
    """r_o = f(s) - f(s') (Algorithm 1, line 6)."""
    return np.asarray(f_s, dtype=np.float64) - np.asarray(f_next, dtype=np.float64)


def segment_starts(data: Transitions) -> np.ndarray:
    """Rows that begin a trajectory segment: the behaviour's start states."""
    first = np.ones(data.continues.shape[0], dtype=bool)
    first[1:] = ~data.continues[:-1]
    return np.flatnonzero(first)


def needs_flip(f_values: np.ndarray, f_at_starts: np.ndarray) -> bool:
    """True when the start states lie below the median of f, i.e. where the termination set
    (f < beta') would be: flip f so that the option leads away from the starts."""
    return float(np.mean(f_at_starts)) < float(np.median(f_values))


def distant_needs_flip(f_values: np.ndarray, f_at_starts: np.ndarray, k: float) -> bool:
    """True when f's high end (its (100 - k)-th percentile) lies farther in f from the start
    states than its low end (the k-th percentile, where the set f < beta' would be): flip f so
    that the set is the end f puts farther from the starts.

    f's differences are diffusion distances, so this is "away" measured by f itself. It
    differs from `needs_flip` when the data crowds one end: an agent's data with a trap it
    falls into and cannot leave (PointFall's chasm) puts the median inside the trap, and
    `needs_flip` then points the set into the trap even when the starts lie next to it."""
    start = float(np.mean(f_at_starts))
    low, high = np.percentile(f_values, [k, 100.0 - k])
    return abs(float(high) - start) > abs(start - float(low))


def first_entry_steps(in_set: np.ndarray, continues: np.ndarray) -> np.ndarray:
    """Per trajectory segment, the step at which its states first lie in the set; the
    segment's length where they never do."""
    first = np.ones(continues.shape[0], dtype=bool)
    first[1:] = ~continues[:-1]
    starts = np.flatnonzero(first)
    ends = np.append(starts[1:], continues.shape[0])
    steps = []
    for start, end in zip(starts, ends, strict=True):
        hits = np.flatnonzero(in_set[start:end])
        steps.append(hits[0] if hits.size else end - start)
    return np.asarray(steps, dtype=np.int64)


def candidate_entry_steps(f_values: np.ndarray, continues: np.ndarray, k: float,
                          reference: tuple[np.ndarray, np.ndarray] | None = None,
                          statistic=np.median, among: np.ndarray | None = None
                          ) -> tuple[float, float]:
    """Median (or `statistic`) first-entry steps of the two candidate sets, the k-th
    percentile sets of f and of -f (percentiles of `f_values`), over the trajectories of
    `f_values` and `continues`, or of `reference` (f over other trajectories, and their
    `continues`). With `among` ((N,) bool over `f_values`' states; not with `reference`) each
    candidate set is the k-th percentile set over those states, and only they enter it."""
    if among is not None and reference is not None:
        raise ConfigError("candidate sets among some states are timed on their own "
                          "trajectories: pass among= or reference=, not both")
    kept = np.ones(f_values.shape[0], dtype=bool) if among is None else among
    low_below, high_below = np.percentile(f_values[kept], k), np.percentile(-f_values[kept], k)
    timed, timed_continues, inside = ((f_values, continues, kept) if reference is None
                                      else (*reference, True))
    low = statistic(first_entry_steps((timed < low_below) & inside, timed_continues))
    high = statistic(first_entry_steps((-timed < high_below) & inside, timed_continues))
    return float(low), float(high)


def farther_needs_flip(f_values: np.ndarray, continues: np.ndarray, k: float,
                       reference: tuple[np.ndarray, np.ndarray] | None = None,
                       statistic=np.median, among: np.ndarray | None = None) -> bool | None:
    """True when the trajectories (see `candidate_entry_steps`) enter the set of -f later than
    that of f, False when earlier, None on a tie. The median ("farthest") ties where most
    trajectories enter neither set; the mean ("latest") counts how many do."""
    kept, flipped = candidate_entry_steps(f_values, continues, k, reference, statistic, among)
    return None if kept == flipped else bool(flipped > kept)


def trapped_states(trapped_next: np.ndarray, continues: np.ndarray) -> np.ndarray:
    """Which rows' states (obs) lie in a trap, from which rows' next states do: obs[i] is
    next_obs[i - 1] where row i - 1 continues; a segment's first state is never trapped."""
    trapped = np.zeros(trapped_next.shape[0], dtype=bool)
    trapped[1:] = trapped_next[:-1] & continues[:-1]
    return trapped


def goal_reward(terminal: np.ndarray) -> np.ndarray:
    """+1 on the transition that enters the termination set, 0 elsewhere: with the option
    ending there, Q(s, a) = gamma^(steps to the set), so the greedy policy takes the shortest
    way in. Our alternative to line 6 (docs/results/option_learner.md)."""
    return np.asarray(terminal, dtype=np.float64)


TRAP_HANDLINGS = ("excluded", "unrewarded")
"""What `build_option(trapped=)` does with the data's traps: leave them out of beta' and of the
goal reward, or out of the goal reward alone."""

OPTION_REWARDS = {"pseudo": "f(s) - f(s'), Algorithm 1 line 6", "goal": "+1 on entering the set"}


def build_option(transitions: Transitions, eigenfunction, k: float,
                 policy_learner: PolicyLearner, *, orient: str = "away",
                 start_obs: np.ndarray | None = None,
                 rng: np.random.Generator | None = None, reward: str = "pseudo",
                 max_steps: int | None = None,
                 reference: Transitions | None = None,
                 trapped: np.ndarray | None = None, trap_handling: str = "excluded",
                 avoid: Callable[[np.ndarray], np.ndarray] | None = None
                 ) -> tuple[Option, object]:
    """Algorithm 1, lines 3-7. Returns the option and the (possibly flipped) eigenfunction.

    `eigenfunction` maps observations to f values and has `flipped()` (see
    `covering.eigenfunction.Eigenfunction`). `orient` is "away" (termination set away from
    the behaviour's start states, the default), "toward" (the opposite) or "none" (the sign
    training gave), or "farthest" (the candidate set the trajectories of `transitions` enter
    later; "away" on a tie), or "farthest-primitive" (the one that the trajectories of
    `reference`, walks over primitives alone, enter later), or "distant" (the candidate set
    whose f values lie farther from the starts', `distant_needs_flip`), or "latest" (as
    "farthest" by the mean first-entry step, a trajectory that never enters counting its
    length: the median ties where most enter neither), or "latest-untrapped" (as "latest",
    each candidate set the k-th percentile set over the states outside the traps `trapped`
    marks, entered only there: the part of each set the goal reward pays for, where a trap
    the behaviour falls into early would otherwise make its end of f look near). `start_obs`
    are those start states; by default the first state of every trajectory segment of
    `transitions`.
    `reward` is what the policy learns from: "pseudo" (the paper's f(s) - f(s')) or "goal"
    (`goal_reward`); `max_steps` caps one run. `trapped` (N,) bool marks the transitions whose
    next state lies in a trap, a region the behaviour never leaves once in it
    (`covering.traps`): an entry into the set that lands in a trap earns the policy nothing
    ("goal" reward only), and with `trap_handling` "excluded" beta' is the k-th percentile
    over the states outside traps ("unrewarded": over all states, Algorithm 1's). `avoid`
    (a batch of observations -> bool, `covering.traps.TrapRegion`) is where the option does
    not start either: its initiation set is the complement of the termination set and of
    `avoid`.
    """
    if orient not in BUILD_ORIENTATIONS:
        raise ConfigError(f"orient must be one of {', '.join(BUILD_ORIENTATIONS)}, got "
                          f"{orient!r}")
    if orient == "latest-untrapped" and trapped is None:
        raise ConfigError("orient latest-untrapped compares the sets outside the data's traps: "
                          "pass trapped= (the transitions that end in a trap)")
    if reward not in OPTION_REWARDS:
        raise ConfigError(f"reward must be one of {', '.join(OPTION_REWARDS)}, got {reward!r}")
    if orient == "farthest-primitive" and reference is None:
        raise ConfigError("orient farthest-primitive times the candidate sets on reference "
                          "walks: pass reference= (trajectories over primitives alone)")
    if trapped is not None:
        trapped = np.asarray(trapped, dtype=bool)
        if trapped.shape != (transitions.size,):
            raise ConfigError(f"trapped must mark each of the {transitions.size} transitions, "
                              f"got shape {trapped.shape}")
        if reward != "goal":
            raise ConfigError("traps change the goal reward only: use reward='goal' with "
                              "trapped=")
        if trap_handling not in TRAP_HANDLINGS:
            raise ConfigError(f"trap_handling must be one of {', '.join(TRAP_HANDLINGS)}, "
                              f"got {trap_handling!r}")
    rng = rng if rng is not None else np.random.default_rng(0)
    f_s = eigenfunction(transitions.obs)
    if orient != "none":
        if start_obs is None:
            start_obs = transitions.obs[segment_starts(transitions)]
        flip = None
        if orient == "farthest":
            flip = farther_needs_flip(f_s, transitions.continues, k)
        elif orient == "farthest-primitive":
            flip = farther_needs_flip(f_s, transitions.continues, k,
                                      (eigenfunction(reference.obs), reference.continues))
        elif orient in ("latest", "latest-untrapped"):
            among = (None if orient == "latest"
                     else ~trapped_states(trapped, transitions.continues))
            flip = farther_needs_flip(f_s, transitions.continues, k, statistic=np.mean,
                                      among=among)
        elif orient == "distant":
            flip = distant_needs_flip(f_s, eigenfunction(start_obs), k)
        if flip is None:
            flip = needs_flip(f_s, eigenfunction(start_obs)) == (orient != "toward")
        if flip:
            eigenfunction = eigenfunction.flipped()
            f_s = -f_s
    f_next = eigenfunction(transitions.next_obs)
    outside_traps = (slice(None) if trapped is None or trap_handling == "unrewarded"
                     else ~trapped_states(trapped, transitions.continues))
    threshold = percentile_threshold(f_s[outside_traps], k)
    # On discrete states the k-th percentile can equal the smallest value of f (when that state
    # holds more than k% of the samples), and then f(s) < beta' holds nowhere: the option could
    # never terminate. Fall back to f(s) <= beta' there, and say so.
    inclusive = not np.any(f_s < threshold)
    if inclusive:
        warnings.warn(f"no sampled state has f below its {k}th percentile (ties at the minimum); "
                      "the termination set is f <= beta' instead", stacklevel=2)
    terminal = f_next <= threshold if inclusive else f_next < threshold
    if reward == "pseudo":
        rewards = pseudo_reward(f_s, f_next)
    else:
        rewards = goal_reward(terminal if trapped is None else terminal & ~trapped)
    policy = policy_learner.fit(transitions, rewards, terminal, rng)
    return threshold_option(eigenfunction, threshold, policy, k=k, inclusive=inclusive,
                            max_steps=max_steps, avoid=avoid), eigenfunction


def threshold_option(f, threshold: float, policy: Policy, *, k: float = float("nan"),
                     inclusive: bool = False, max_steps: int | None = None,
                     avoid: Callable[[np.ndarray], np.ndarray] | None = None) -> Option:
    """The option of Algorithm 1 from its parts: it terminates where f(s) < threshold (or <=
    when `inclusive`) and initiates everywhere else, or everywhere else outside `avoid`."""

    def terminates(obs: np.ndarray) -> np.ndarray:
        values = f(obs)
        return values <= threshold if inclusive else values < threshold

    def initiates(obs: np.ndarray) -> np.ndarray:
        if avoid is None:
            return ~terminates(obs)
        return ~terminates(obs) & ~np.asarray(avoid(obs), dtype=bool)

    if max_steps is not None and max_steps < 1:
        raise ConfigError(f"an option's max_steps must be at least 1 (or None), got {max_steps}")
    return Option(initiates, terminates, policy, float(threshold), float(k), inclusive,
                  None if max_steps is None else int(max_steps), avoid=avoid)
