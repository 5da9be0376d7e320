"""Options for any agent: `OptionsWrapper` turns an environment and a set of options into an
environment whose actions are the primitive actions followed by the options.

    wrapped = OptionsWrapper(env, options)            # Discrete(n_primitives + n_options)
    obs, reward, terminated, truncated, info = wrapped.step(n_primitives + 1)   # option 1

Choosing an option runs its policy, one primitive step at a time, until it reaches its
termination set, its duration cap (the option's own `max_steps`, or `max_option_steps`), a
chance stop (`Option.stop_probability`, DIAYN's skills) or the end of the episode. The step
then returns the discounted sum of the rewards on the way, sum_t gamma^t r_t, and `info` says
what happened, so an SMDP learner can discount by gamma^k and an intra-option learner can use
every primitive step:

    option          the option's index (0-based), or None for a primitive action
    option_steps    k, the primitive steps taken
    discount        gamma^k
    option_reached  whether the option ended as its beta says (set, or chance stop)
    transitions     an option's primitive steps, as arrays: obs, action, reward,
                    next_obs, terminated, truncated (with `record_transitions=True`, the
                    default; a primitive action is its own one transition, and has none).
                    A read-only mapping that stacks the arrays when first read, so an
                    agent that ignores it does not pay for it

`terminated` and `truncated` are the inner environment's, kept apart. An option chosen where
its initiation set does not hold the observation is an error (`unavailable="error"`), or, with
`unavailable="step"`, runs one primitive step of its policy and ends (a documented fallback
for agents that cannot mask actions); `action_masks()` gives the available actions, the
convention of masked agents such as sb3-contrib's MaskablePPO.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence

import gymnasium as gym
import numpy as np

from covering.agent import run_option
from covering.options import Option

UNAVAILABLE = ("error", "step")


class OptionsWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """`env` with `options` appended to its actions (module docstring).

    `primitives=False` leaves the options alone as actions, which an environment with
    continuous actions needs (its primitives are not a finite set). `gamma` discounts the
    rewards within an option; `seed` seeds the generator of chance stops (and `reset(seed=)`
    reseeds it)."""

    def __init__(self, env: gym.Env, options: Sequence[Option], *, gamma: float = 0.99,
                 primitives: bool = True, max_option_steps: int | None = None,
                 unavailable: str = "error", record_transitions: bool = True,
                 seed: int | None = None):
        gym.utils.RecordConstructorArgs.__init__(
            self, options=options, gamma=gamma, primitives=primitives,
            max_option_steps=max_option_steps, unavailable=unavailable,
            record_transitions=record_transitions, seed=seed)
        gym.Wrapper.__init__(self, env)
        options = tuple(options)
        if not all(isinstance(o, Option) for o in options):
            raise TypeError("options must be covering Options: load them with "
                            "covering.load_options(DIR, env=...) or covering.discover(env)")
        if not 0 <= gamma <= 1:
            raise ValueError(f"gamma must be in [0, 1], got {gamma}")
        if unavailable not in UNAVAILABLE:
            raise ValueError(f"unavailable must be one of {', '.join(UNAVAILABLE)}, got "
                             f"{unavailable!r}")
        if max_option_steps is not None and max_option_steps < 1:
            raise ValueError(f"max_option_steps must be at least 1 (or None), got "
                             f"{max_option_steps}")
        inner = env.action_space
        if primitives and not isinstance(inner, gym.spaces.Discrete):
            raise ValueError(f"the primitives of a {type(inner).__name__} action space are not "
                             "a finite set: pass primitives=False to act through options alone")
        if not options and not primitives:
            raise ValueError("no actions left: give at least one option, or keep the primitives")
        self.options, self.gamma = options, float(gamma)
        self.n_primitives = int(inner.n) if primitives else 0
        self.primitive_start = int(getattr(inner, "start", 0)) if primitives else 0
        self.max_option_steps, self.unavailable = max_option_steps, unavailable
        self.record_transitions = record_transitions
        self.action_space = gym.spaces.Discrete(self.n_primitives + len(options))
        self._n_actions = self.n_primitives + len(options)
        self._primitive_info = {"option": None, "option_steps": 1, "discount": self.gamma,
                                "option_reached": False}
        self._rng = np.random.default_rng(seed)
        self._obs = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self._obs, info = self.env.reset(seed=seed, options=options)
        return self._obs, info

    def action_masks(self) -> np.ndarray:
        """Which actions the current observation allows: every primitive, and the options
        whose initiation set holds it."""
        if self._obs is None:
            raise RuntimeError("call reset() before action_masks()")
        batch = np.asarray(self._obs)[None]
        return np.array([True] * self.n_primitives
                        + [bool(o.initiation(batch)[0]) for o in self.options])

    def step(self, action):
        # The primitive path is the hot one (most steps of most agents), so it is kept to a
        # type check, a range check and one dict merge; anything else takes _action_index.
        if action.__class__ is int:
            index = action
        elif isinstance(action, np.integer):
            index = int(action)
        else:
            index = self._action_index(action)
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        if 0 <= index < self.n_primitives:
            self._obs, reward, terminated, truncated, info = self.env.step(
                index + self.primitive_start)
            return self._obs, reward, terminated, truncated, {**info, **self._primitive_info}
        if not self.n_primitives <= index < self._n_actions:
            index = self._action_index(action)
        return self._run_option(index - self.n_primitives)

    def _action_index(self, action) -> int:
        value = np.asarray(action).item() if np.ndim(action) == 0 else None
        whole = (isinstance(value, (int, float)) and not isinstance(value, bool)
                 and float(value).is_integer())
        index = int(value) if whole else None
        if index is None or not self.action_space.contains(index):
            raise ValueError(
                f"action {action!r} is not one of this wrapper's {self.action_space.n}: "
                + (f"0-{self.n_primitives - 1} are the primitives, " if self.n_primitives else "")
                + f"{self.n_primitives}-{self.action_space.n - 1} the options")
        return index

    def _run_option(self, index: int):
        option = self.options[index]
        outside = not option.initiation(np.asarray(self._obs)[None])[0]
        if outside and self.unavailable == "error":
            raise ValueError(f"option {index} (action {self.n_primitives + index}) cannot start "
                             "here: its initiation set does not hold this observation (mask "
                             "it with action_masks(), or pass unavailable='step')")
        steps: list = []
        self._obs, discounted, _, tau, terminated, truncated, reached = run_option(
            self.env, option, np.asarray(self._obs), self.gamma, self._rng,
            cap=1 if outside else self.max_option_steps, on_step=steps.append)
        info = dict(steps[-1][6], option=index, option_steps=tau, discount=self.gamma**tau,
                    option_reached=reached)
        if self.record_transitions:
            info["transitions"] = OptionTransitions(steps)
        return self._obs, discounted, terminated, truncated, info


class OptionTransitions(Mapping):
    """An option's primitive steps as arrays, one row per step: obs, action, reward,
    next_obs, terminated, truncated. The steps are kept as `run_option` recorded them and
    stacked on the first read; obs and next_obs are views of one array of the k + 1
    observations the option passed through. Like any record of an environment's
    observations, it needs each step's observation to be a new array (Gymnasium's
    convention), not one the environment overwrites in place. It pickles as its arrays (a
    SubprocVecEnv sends it so), and they come back read-only (obs and next_obs as copies)."""

    KEYS = ("obs", "action", "reward", "next_obs", "terminated", "truncated")

    def __init__(self, steps: list):
        self._steps, self._arrays = steps, None

    def _stacked(self) -> dict:
        if self._arrays is None:
            _, action, reward, next_obs, terminated, truncated, _ = zip(*self._steps,
                                                                        strict=True)
            states = np.array((self._steps[0][0], *next_obs))
            self._arrays = {"obs": states[:-1], "action": np.array(action),
                            "reward": np.array(reward, dtype=np.float64),
                            "next_obs": states[1:],
                            "terminated": np.array(terminated, dtype=bool),
                            "truncated": np.array(truncated, dtype=bool)}
            for array in self._arrays.values():
                array.flags.writeable = False
            self._steps = None
        return self._arrays

    def __getitem__(self, key: str) -> np.ndarray:
        return self._stacked()[key]

    def __reduce__(self):
        return _stacked_transitions, (self._stacked(),)

    def __iter__(self) -> Iterator[str]:
        return iter(self.KEYS)

    def __len__(self) -> int:
        return len(self.KEYS)

    def __repr__(self) -> str:
        steps = len(self._steps) if self._steps is not None else len(self._arrays["reward"])
        return f"OptionTransitions({steps} steps: {', '.join(self.KEYS)})"


def _stacked_transitions(arrays: dict) -> OptionTransitions:
    """An `OptionTransitions` from its stacked arrays (unpickling), read-only again."""
    transitions = OptionTransitions([])
    transitions._steps, transitions._arrays = None, dict(arrays)
    for array in transitions._arrays.values():
        array.flags.writeable = False
    return transitions
