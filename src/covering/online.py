"""Online discovery of deep covering options (Jinnai et al., ICLR 2020, Section 4.2).

The agent starts with primitive actions alone and no pretraining. Every primitive transition
it makes, inside its options too, goes into a log (`TransitionLog`, filled by `Recorder`, a
Gymnasium wrapper around the task's environment). Option i (from 0) is due once the agent has
taken (i + 1) x `option_interval` steps, up to `max_options` options; at the first pause
between two of the agent's decisions after that, `OnlineDiscovery` builds it from the log
with the domain's own Algorithm 1 (learn f, the k-th percentile termination set, its
complement as the initiation set, a policy learned off-policy on the same transitions: no
extra samples) and adds it to the agent's action set at once (`HierarchicalAgent.add_option`:
its values start at the mean of the primitives' in every state).

The paper leaves two choices open; ours, measured in docs/results/online.md:
- f learns from every transition the agent has seen (`data = "all"`), or from the last
  `option_interval` (`"recent"`);
- earlier options are kept (`keep = "all"`): the agent ends with `max_options` of them, as
  offline; or each new one takes the place of the one before (`"latest"`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from covering.config import OnlineConfig
from covering.options import DiscoveredOption, Option
from covering.types import Transitions


class TransitionLog:
    """Every primitive transition, in the order they happened, until `stop`."""

    def __init__(self):
        self.obs, self.actions, self.next_obs, self.ended = [], [], [], []
        self.recording = True

    @property
    def size(self) -> int:
        return len(self.actions)

    def add(self, obs, action, next_obs, ended: bool) -> None:
        if self.recording:
            self.obs.append(np.array(obs))
            self.actions.append(np.array(action))
            self.next_obs.append(np.array(next_obs))
            self.ended.append(bool(ended))

    def stop(self) -> None:
        """Record no more, and let go of what is held (the last option is built)."""
        self.recording = False
        self.obs, self.actions, self.next_obs, self.ended = [], [], [], []

    def transitions(self, last: int | None = None) -> Transitions:
        """The logged transitions (the `last` ones only, if given) as one dataset. A
        transition continues into the next unless its episode ended there; the last one
        held ends a segment."""
        if self.size == 0:
            raise ValueError("the transition log is empty: take some steps before building "
                             "an option")
        start = 0 if last is None else max(0, self.size - last)
        continues = ~np.array(self.ended[start:], dtype=bool)
        continues[-1] = False
        return Transitions(obs=np.stack(self.obs[start:]),
                           action=np.stack(self.actions[start:]),
                           next_obs=np.stack(self.next_obs[start:]), continues=continues)


class Recorder(gym.Wrapper):
    """Passes every step through and logs it (s, a, s', episode ended) in `log`."""

    def __init__(self, env: gym.Env, log: TransitionLog):
        super().__init__(env)
        self.log = log
        self._obs = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.log.add(self._obs, action, obs, terminated or truncated)
        self._obs = obs
        return obs, reward, terminated, truncated, info


BuildOption = Callable[[Transitions, tuple[Option, ...], int], DiscoveredOption]
"""(the transitions, the options so far, the new option's index) -> the new option, with the
f it was built from."""


@dataclass
class OnlineDiscovery:
    """Builds the agent's options as it learns: `between` is `run_episode`'s hook."""

    agent: object                 # covering.agent.HierarchicalAgent
    build: BuildOption
    max_options: int
    config: OnlineConfig = OnlineConfig()
    log: TransitionLog = field(default_factory=TransitionLog)
    found: list[DiscoveredOption] = field(default_factory=list)
    appeared_at: list[int] = field(default_factory=list)   # steps when each option appeared
    seconds: list[float] = field(default_factory=list)     # time each one took to build
    appeared_after: list[float] = field(default_factory=list)   # seconds since `started`
    started: float = field(default_factory=time.perf_counter)

    def __post_init__(self):
        if self.max_options < 1:
            raise ValueError(f"online discovery needs max_options >= 1, got {self.max_options}")

    def wrap(self, env: gym.Env) -> Recorder:
        """`env` with its steps logged for discovery."""
        return Recorder(env, self.log)

    @property
    def due(self) -> bool:
        """True when the next option is due: fewer than `max_options` are built, and the
        agent has taken (options built + 1) x `option_interval` steps."""
        built = len(self.appeared_at)
        return (built < self.max_options
                and self.log.size >= (built + 1) * self.config.option_interval)

    def between(self) -> bool:
        """Build and add the next option if it is due; True when the action set changed."""
        if not self.due:
            return False
        started = time.perf_counter()
        index = len(self.appeared_at)
        last = self.config.option_interval if self.config.data == "recent" else None
        data = self.log.transitions(last)
        discovered = self.build(data, tuple(self.agent.options), index)
        if self.config.keep == "latest" and self.agent.options:
            self.agent.replace_option(0, discovered.option)
        else:
            self.agent.add_option(discovered.option)
        self.found.append(discovered)
        self.appeared_at.append(self.log.size)
        self.seconds.append(time.perf_counter() - started)
        self.appeared_after.append(time.perf_counter() - self.started)
        if len(self.appeared_at) == self.max_options:
            self.log.stop()
        return True

    def summary(self) -> dict:
        return {"option_steps": list(self.appeared_at),
                "option_data_sizes": [d.data_size for d in self.found],
                "option_seconds": [float(s) for s in self.seconds],
                "option_appeared_seconds": [float(s) for s in self.appeared_after],
                "discovery_seconds": float(sum(self.seconds))}
