"""Double DQN (van Hasselt, Guez & Silver 2016) over vector observations: the deep value
learner of the point tasks' high level and of options whose routes a linear value cannot carry.

For a batch of transitions (s, a, R, d, s'), with d the discount to s' (gamma^tau for an action
that ran tau steps, 0 when s' is terminal),

    a*     = argmax_b Q_online(s', b)               (the online net picks the action ...)
    y      = R + d * Q_target(s', a*)               (... the target net values it)
    loss   = huber(Q_online(s, a) - y)
    target <- (1 - tau) target + tau online         (after every update)

The same update trains online (from a replay) and offline, from a fixed dataset with a given
reward and terminal mask (Algorithm 1, line 6: `fit_offline`). Every random draw (the
initial weights, the minibatches, exploration) comes from the generators it is handed, so one
seed gives one run.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from covering.config import DQNConfig, from_dict, to_dict
from covering.io import CheckpointError, atomic_write_json, read_checkpoint, save_tensors
from covering.learners.offline import offline_data
from covering.learners.qlearning import epsilon_greedy
from covering.learners.replay import Replay
from covering.nets import (
    ScaledInput,
    TargetNetwork,
    adam,
    grow_output,
    load_prefixed_tensors,
    mlp,
    numpy_forward,
    prefixed_tensors,
    reset_output,
    reset_parameters,
)
from covering.types import Transitions

FORMAT = "covering.dqn/1"


def double_dqn_targets(reward: torch.Tensor, discount: torch.Tensor, next_online: torch.Tensor,
                       next_target: torch.Tensor,
                       next_available: torch.Tensor | None = None) -> torch.Tensor:
    """y = R + d * Q_target(s', argmax_b Q_online(s', b)), the argmax over the actions
    available in s' (all when `next_available` is None)."""
    if next_available is not None:
        next_online = next_online.masked_fill(~next_available, -torch.inf)
    best = next_online.argmax(dim=1, keepdim=True)
    return reward + discount * next_target.gather(1, best).squeeze(1)


class QNetwork(nn.Module):
    """Observations -> one value per action, over inputs scaled to about [-1, 1]."""

    def __init__(self, obs_dim: int, n_actions: int, config: DQNConfig,
                 obs_low: np.ndarray, obs_high: np.ndarray):
        super().__init__()
        self.scale = ScaledInput(obs_low, obs_high)
        self.body = mlp(obs_dim, config.hidden, n_actions, batch_norm=config.batch_norm)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.body(self.scale(obs))


class DoubleDQN:
    """The online and target Q-networks and their optimiser."""

    def __init__(self, obs_dim: int, n_actions: int, config: DQNConfig = DQNConfig(), *,
                 obs_low: np.ndarray, obs_high: np.ndarray, generator: torch.Generator):
        self.config = config
        self.n_actions = n_actions
        self.online = QNetwork(obs_dim, n_actions, config, obs_low, obs_high)
        reset_parameters(self.online, generator)
        self._target = TargetNetwork(self.online)
        self.target = self._target.net
        self.optimiser = adam(self.online.parameters(), config.lr)
        self._one = numpy_forward([self.online.scale, *self.online.body])   # for acting
        self.updates = 0

    @property
    def obs_dim(self) -> int:
        return self.online.scale.dim

    def add_action(self, n_primitives: int) -> None:
        """Append an action, last: in the online and the target network alike its output
        unit is the mean of the first `n_primitives` units, so its value starts at their mean
        value in every state and no other value moves. Adam goes on with its moments for
        every other weight; the new unit's start at zero."""
        old, new = grow_output(self.online.body, n_primitives)
        grow_output(self.target.body, n_primitives)
        moments = self.optimiser.state
        self.optimiser = adam(self.online.parameters(), self.config.lr)
        grown = {id(new.weight): old.weight, id(new.bias): old.bias}
        for param in self.online.parameters():
            previous = grown.get(id(param), param)
            for key, value in moments.get(previous, {}).items():
                if previous is not param and value.dim() > 0:   # a moment of the grown layer
                    value = torch.cat([value, torch.zeros_like(value[:1])])
                self.optimiser.state[param][key] = value.clone()
        self._target = TargetNetwork(self.online, net=self.target)
        self._one = numpy_forward([self.online.scale, *self.online.body])
        self.n_actions += 1

    def reset_action(self, action: int, n_primitives: int) -> None:
        """Start `action` again as `add_action` starts a new one: its output unit the mean of
        the first `n_primitives`, in both networks, and its Adam moments at zero."""
        if not n_primitives <= action < self.n_actions:
            raise ValueError(f"only an option's action ({n_primitives} to "
                             f"{self.n_actions - 1}) can be reset, got {action}")
        for net in (self.online, self.target):
            reset_output(net.body, action, n_primitives)
        last = self.online.body[-1]
        for param in (last.weight, last.bias):
            for value in self.optimiser.state.get(param, {}).values():
                if value.dim() > 0:
                    value[action] = 0.0

    def values(self, obs: np.ndarray) -> np.ndarray:
        """Q_online(s, .) for a batch of observations (evaluation mode)."""
        obs = np.asarray(obs, dtype=np.float32)
        if obs.ndim != 2 or obs.shape[1] != self.obs_dim:
            raise ValueError(f"expected observations of shape (N, {self.obs_dim}), got "
                             f"{obs.shape}")
        if self.online.training:
            self.online.eval()
        with torch.no_grad():
            return self.online(torch.as_tensor(obs)).numpy().astype(np.float64)

    def act(self, obs: np.ndarray, available: np.ndarray, rng: np.random.Generator,
            epsilon: float | None = None) -> int:
        """Epsilon-greedy over the available actions of one observation; ties go to a uniformly
        random one."""
        epsilon = self.config.epsilon if epsilon is None else epsilon
        obs = np.asarray(obs)
        if obs.shape != (self.obs_dim,):
            raise ValueError(f"expected one observation of shape ({self.obs_dim},), got "
                             f"{obs.shape}")
        return epsilon_greedy(lambda: self._one(obs), available, rng, epsilon)

    def update(self, obs: torch.Tensor, action: torch.Tensor, reward: torch.Tensor,
               discount: torch.Tensor, next_obs: torch.Tensor,
               next_available: torch.Tensor | None = None,
               bounds: tuple[float, float] | None = None) -> float:
        """One double-DQN step on a minibatch (module docstring); returns the loss. `bounds`
        clip the targets where the values are known to lie in a range."""
        self.online.eval()
        with torch.no_grad():
            targets = double_dqn_targets(reward, discount, self.online(next_obs),
                                         self.target(next_obs), next_available)
            if bounds is not None:
                targets.clamp_(*bounds)
        self.online.train()
        predicted = self.online(obs).gather(1, action[:, None]).squeeze(1)
        loss = (nn.functional.smooth_l1_loss if self.config.huber
                else nn.functional.mse_loss)(predicted, targets)
        self.optimiser.zero_grad(set_to_none=True)
        loss.backward()
        self.optimiser.step()
        self._target.track(self.config.tau)
        self.updates += 1
        return float(loss.detach())

    def fit_offline(self, obs: np.ndarray, action: np.ndarray, reward: np.ndarray,
                    next_obs: np.ndarray, terminal: np.ndarray, generator: torch.Generator,
                    steps: int | None = None,
                    bounds: tuple[float, float] | None = None) -> list[float]:
        """`steps` (default `config.train_steps`) updates on minibatches drawn uniformly from a
        fixed dataset; a terminal transition (its next state ends the episode or option) does
        not bootstrap, and `bounds` clip the targets. Returns the loss of each update."""
        data = offline_data(obs, action, reward, next_obs, terminal, self.config.gamma)
        steps = self.config.train_steps if steps is None else steps
        return [self.update(*batch, bounds=bounds)
                for batch in data.minibatches(self.config.batch_size, steps, generator)]

    # --- files: safetensors weights + JSON, written atomically; nothing is unpickled ---------

    def _nets(self) -> dict[str, nn.Module]:
        return {"online": self.online, "target": self.target}

    def save(self, directory: str | Path) -> None:
        directory = Path(directory)
        save_tensors(directory / "dqn.safetensors", prefixed_tensors(self._nets()))
        atomic_write_json(directory / "dqn.json", {
            "format": FORMAT, "obs_dim": self.obs_dim, "n_actions": self.n_actions,
            "updates": self.updates, "config": to_dict(self.config)})

    @classmethod
    def load(cls, directory: str | Path) -> DoubleDQN:
        directory = Path(directory)
        meta, tensors = read_checkpoint(directory, "dqn", FORMAT, "a double DQN",
                                        "give the directory DoubleDQN.save wrote")
        try:
            config = from_dict(DQNConfig, meta["config"])
            dim = int(meta["obs_dim"])
            dqn = cls(dim, int(meta["n_actions"]), config, obs_low=-np.ones(dim),
                      obs_high=np.ones(dim), generator=torch.Generator().manual_seed(0))
            load_prefixed_tensors(dqn._nets(), tensors)
            dqn.updates = int(meta["updates"])
        except (KeyError, TypeError, ValueError, RuntimeError) as err:
            raise CheckpointError(f"{directory} is inconsistent ({err}): the files are "
                                  "corrupted; train and save the network again") from None
        return dqn


@dataclass(frozen=True)
class NetworkGreedyPolicy:
    """The greedy policy of a double DQN over primitives: a batch of observations -> actions."""

    dqn: DoubleDQN
    info: dict | None = None   # how the fit went, for logs

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        values = self.dqn.values(obs.reshape(-1, self.dqn.obs_dim))
        return np.argmax(values, axis=-1).reshape(obs.shape[:-1])


@dataclass(frozen=True)
class DQNPolicyLearner:
    """Option policies by offline double DQN on a fixed dataset; a `PolicyLearner` for
    `covering.options.build_option`. `obs_low` and `obs_high` bound the observations (the
    network's input scaling), and `bounds` clip the targets (see `fitted_q_iteration`: the
    goal reward's values lie in [0, 1]). Offline, bootstrapping from actions the data rarely
    takes lets unclipped values run away."""

    n_actions: int
    obs_low: tuple[float, ...]
    obs_high: tuple[float, ...]
    config: DQNConfig = DQNConfig()
    bounds: tuple[float, float] | None = None

    def fit(self, data: Transitions, reward: np.ndarray, terminal: np.ndarray,
            rng: np.random.Generator) -> NetworkGreedyPolicy:
        generator = torch.Generator().manual_seed(int(rng.integers(2**62)))
        dqn = DoubleDQN(data.obs.shape[1], self.n_actions, self.config,
                        obs_low=np.array(self.obs_low), obs_high=np.array(self.obs_high),
                        generator=generator)
        losses = dqn.fit_offline(data.obs, data.action, reward, data.next_obs, terminal,
                                 generator, bounds=self.bounds)
        tail = losses[-max(1, len(losses) // 10):]
        return NetworkGreedyPolicy(dqn, info={"updates": dqn.updates,
                                              "final_loss": float(np.mean(tail))})


class DQNHighLevel:
    """A double DQN over SMDP transitions kept in a replay: the high level of the point tasks
    (the paper's Appendix A.2), a `covering.agent.HighLevel`. Every `learn` stores
    (s, choice, R, gamma^tau or 0 at the goal, s', the actions available in s') and, once the
    replay holds a minibatch, makes one update on a uniform draw from it (the oldest
    transitions are overwritten past `capacity`); with `config.train_every` = n, one update
    per n stored transitions instead. The minibatches come from a generator seeded
    with `seed`, the network's initial weights too."""

    def __init__(self, obs_low: np.ndarray, obs_high: np.ndarray, n_actions: int,
                 config: DQNConfig = DQNConfig(), *, seed: int, capacity: int = 200_000):
        if capacity < config.batch_size:
            raise ValueError(f"capacity {capacity} is smaller than a minibatch "
                             f"({config.batch_size})")
        self.generator = torch.Generator().manual_seed(seed)
        obs_dim = len(obs_low)
        self.dqn = DoubleDQN(obs_dim, n_actions, config, obs_low=obs_low, obs_high=obs_high,
                             generator=self.generator)
        self.gamma = config.gamma
        self.replay = Replay(capacity, {
            "obs": ((obs_dim,), torch.float32), "action": ((), torch.int64),
            "reward": ((), torch.float32), "discount": ((), torch.float32),
            "next_obs": ((obs_dim,), torch.float32),
            "next_available": ((n_actions,), torch.bool)})

    def features(self, obs: np.ndarray) -> np.ndarray:
        return np.asarray(obs, dtype=np.float32)

    def act(self, features, available, rng) -> int:
        return self.dqn.act(features, available, rng)

    def add_action(self, n_primitives: int, initiation=None) -> None:
        """One more action (`DoubleDQN.add_action`). The replay's stored transitions learn
        where it is available in their next states from `initiation` (an option's initiation
        set, a batch of observations -> bool); without one, nowhere."""
        self.dqn.add_action(n_primitives)
        self.replay.widen("next_available", self._available_column(initiation))

    def reset_action(self, action: int, n_primitives: int, initiation=None) -> None:
        """A new option in `action`'s place (`DoubleDQN.reset_action`); the stored
        transitions learn where it is available as in `add_action`."""
        self.dqn.reset_action(action, n_primitives)
        self.replay.column("next_available")[:, action] = self._available_column(initiation)

    def _available_column(self, initiation) -> torch.Tensor:
        """Per replay row, whether an option with this initiation set is available in its next
        state (False past the rows held, and everywhere without `initiation`)."""
        held = self.replay.size
        column = torch.zeros(self.replay.capacity, dtype=torch.bool)
        if initiation is not None and held:
            next_obs = self.replay.column("next_obs")[:held].numpy()
            column[:held] = torch.as_tensor(np.asarray(initiation(next_obs), dtype=bool))
        return column

    def learn(self, features, choice, discounted, discount, next_features, next_available):
        replay, config = self.replay, self.dqn.config
        replay.add(obs=features, action=choice, reward=discounted, discount=discount,
                   next_obs=next_features, next_available=np.asarray(next_available))
        if replay.size >= config.batch_size and replay.stored % config.train_every == 0:
            self.dqn.update(**replay.sample(config.batch_size, self.generator))
