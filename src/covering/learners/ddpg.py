"""DDPG (Lillicrap et al. 2016): the option policies of the point tasks, whose actions are
continuous.

For a batch of transitions (s, a, R, d, s'), with d the discount to s' (0 when s' is terminal),

    a'     = mu_target(s') [+ clip(noise), TD3-style smoothing, off by default]
    y      = R + d * Q_target(s', a')                 (clipped to `bounds` where given)
    critic: minimise (Q(s, a) - y)^2
    actor:  maximise Q(s, mu(s))
    targets <- (1 - tau) targets + tau online          (after every update)

The same update trains online (from a replay) and offline, from a fixed dataset with a given
reward and terminal mask (Algorithm 1, line 6: `fit_offline`). Every random draw (the initial
weights, the minibatches, the noise) comes from the generators it is handed, so one seed gives
one run.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from covering.config import DDPGConfig, from_dict, to_dict
from covering.io import CheckpointError, atomic_write_json, read_checkpoint, save_tensors
from covering.learners.offline import entries, leading_to, offline_data, segment_returns
from covering.learners.replay import Replay
from covering.nets import (
    ScaledInput,
    TargetNetwork,
    adam,
    load_prefixed_tensors,
    mlp,
    numpy_forward,
    prefixed_tensors,
    reset_parameters,
)
from covering.types import Transitions

FORMAT = "covering.ddpg/1"


class Actor(nn.Module):
    """Observations -> actions in [action_low, action_high] (a tanh output, scaled)."""

    def __init__(self, obs_low, obs_high, action_low, action_high, hidden: tuple[int, ...]):
        super().__init__()
        self.scale = ScaledInput(obs_low, obs_high)
        low, high = np.asarray(action_low, np.float32), np.asarray(action_high, np.float32)
        self.register_buffer("action_centre", torch.as_tensor((low + high) / 2))
        self.register_buffer("action_half", torch.as_tensor((high - low) / 2))
        self.body = mlp(self.scale.dim, hidden, len(low))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.action_centre + self.action_half * torch.tanh(self.body(self.scale(obs)))


class Critic(nn.Module):
    """(observation, action) -> Q: a layer on the state, the action joined, a second layer."""

    def __init__(self, obs_low, obs_high, action_dim: int, hidden: tuple[int, int]):
        super().__init__()
        self.scale = ScaledInput(obs_low, obs_high)
        self.state = nn.Sequential(nn.Linear(self.scale.dim, hidden[0]), nn.ReLU())
        self.joint = mlp(hidden[0] + action_dim, (hidden[1],), 1)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.joint(torch.cat([self.state(self.scale(obs)), action.float()], 1))[:, 0]


class DDPG:
    """The actor, the critic, their target networks and their optimisers."""

    def __init__(self, obs_low: np.ndarray, obs_high: np.ndarray, action_low: np.ndarray,
                 action_high: np.ndarray, config: DDPGConfig = DDPGConfig(), *,
                 generator: torch.Generator):
        if np.any(np.asarray(action_high) <= np.asarray(action_low)):
            raise ValueError(f"action_high must exceed action_low, got {action_low} and "
                             f"{action_high}")
        self.config = config
        self.actor = Actor(obs_low, obs_high, action_low, action_high, config.actor_hidden)
        self.critic = Critic(obs_low, obs_high, len(action_low), config.critic_hidden)
        for net in (self.actor, self.critic):
            reset_parameters(net, generator)
        self._targets = (TargetNetwork(self.actor), TargetNetwork(self.critic))
        self.actor_target, self.critic_target = (t.net for t in self._targets)
        self.actor_optimiser = adam(self.actor.parameters(), config.actor_lr)
        self.critic_optimiser = adam(self.critic.parameters(), config.critic_lr)
        self.updates = 0
        self.favoured_share = None   # the data share success_share drew from, once fitted

    @property
    def obs_dim(self) -> int:
        return self.actor.scale.dim

    @property
    def action_bounds(self) -> tuple[torch.Tensor, torch.Tensor]:
        centre, half = self.actor.action_centre, self.actor.action_half
        return centre - half, centre + half

    def actions(self, obs: np.ndarray) -> np.ndarray:
        """mu(s) for a batch of observations."""
        obs = np.asarray(obs, dtype=np.float32)
        if obs.ndim != 2 or obs.shape[1] != self.obs_dim:
            raise ValueError(f"expected observations of shape (N, {self.obs_dim}), got "
                             f"{obs.shape}")
        with torch.no_grad():
            return self.actor(torch.as_tensor(obs)).numpy().astype(np.float64)

    def act(self, obs: np.ndarray, rng: np.random.Generator,
            noise: float | None = None) -> np.ndarray:
        """mu(s) plus Gaussian noise (`noise` times the half-width, default the config's) for
        one observation, clipped to the action bounds."""
        noise = self.config.exploration_noise if noise is None else noise
        action = self.actions(np.asarray(obs)[None])[0]
        half = self.actor.action_half.numpy()
        low, high = (b.numpy() for b in self.action_bounds)
        return np.clip(action + noise * half * rng.standard_normal(action.shape), low, high)

    def update(self, obs: torch.Tensor, action: torch.Tensor, reward: torch.Tensor,
               discount: torch.Tensor, next_obs: torch.Tensor, generator: torch.Generator,
               bounds: tuple[float, float] | None = None,
               floor: torch.Tensor | None = None) -> tuple[float, float]:
        """One critic and one actor step on a minibatch (module docstring); returns the two
        losses. `floor` raises each target to at least its value (a known lower bound), and
        `bounds` then clip the targets where the values are known to lie in a range."""
        config = self.config
        with torch.no_grad():
            next_action = self.actor_target(next_obs)
            if config.target_noise > 0:
                half = self.actor.action_half
                noise = torch.randn(next_action.shape, generator=generator) * config.target_noise
                clip = config.target_noise_clip
                next_action = next_action + half * noise.clamp(-clip, clip)
                next_action = torch.maximum(torch.minimum(next_action, self.action_bounds[1]),
                                            self.action_bounds[0])
            targets = reward + discount * self.critic_target(next_obs, next_action)
            if floor is not None:
                targets = torch.maximum(targets, floor)
            if bounds is not None:
                targets.clamp_(*bounds)
        critic_loss = nn.functional.mse_loss(self.critic(obs, action), targets)
        self.critic_optimiser.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optimiser.step()
        self.critic.requires_grad_(False)   # the actor's step needs no critic weight gradients
        chosen = self.actor(obs)
        q = self.critic(obs, chosen)
        self.critic.requires_grad_(True)    # the graph is recorded; unfrozen before any raise
        if config.bc_alpha > 0:   # TD3+BC: Q scaled by its mean size, plus the data's action
            half = self.actor.action_half
            actor_loss = (-config.bc_alpha / q.abs().mean().detach().clamp_min(1e-6) * q.mean()
                          + (((chosen - action) / half) ** 2).mean())
        else:
            actor_loss = -q.mean()
        self.actor_optimiser.zero_grad(set_to_none=True)
        actor_loss.backward()
        self.actor_optimiser.step()
        for target in self._targets:
            target.track(config.tau)
        self.updates += 1
        return float(critic_loss.detach()), float(actor_loss.detach())

    def fit_offline(self, obs: np.ndarray, action: np.ndarray, reward: np.ndarray,
                    next_obs: np.ndarray, terminal: np.ndarray, generator: torch.Generator,
                    steps: int | None = None,
                    bounds: tuple[float, float] | None = None,
                    continues: np.ndarray | None = None) -> list[float]:
        """`steps` (default `config.train_steps`) updates on minibatches drawn uniformly from a
        fixed dataset; a terminal transition does not bootstrap, and `bounds` clip the targets.
        With `config.success_share` > 0 and the data's `continues`, that share of each
        minibatch comes from the transitions that lead into the terminal set: each entry (a
        terminal transition from a state that was not) and the `success_horizon` before it
        (`leading_to`); `favoured_share` records how much of the data that is. With
        `config.return_bound` and `continues`, each target is at least the data's own
        discounted return from its transition (`segment_returns`).
        Returns the critic loss of each update."""
        action = np.asarray(action)
        data = offline_data(obs, action.reshape(len(action), -1) if action.ndim == 1 else action,
                            reward, next_obs, terminal, self.config.gamma,
                            action_dtype=np.float32)
        steps = self.config.train_steps if steps is None else steps
        config = self.config
        favoured = None
        if config.success_share > 0 and continues is not None:
            favoured = leading_to(entries(terminal, continues), continues,
                                  config.success_horizon)
            self.favoured_share = len(favoured) / len(terminal)
        floor = None
        if config.return_bound and continues is not None:
            if np.min(reward) < 0:
                raise ValueError("ddpg.return_bound needs rewards >= 0 (the data's return is "
                                 "then a lower bound on the value): use the goal reward, or "
                                 "leave return_bound off")
            floor = torch.as_tensor(segment_returns(reward, terminal, continues,
                                                    config.gamma), dtype=torch.float32)
        losses = []
        for i in data.rows(config.batch_size, steps, generator, favoured, config.success_share):
            losses.append(self.update(*(t[i] for t in data), generator, bounds=bounds,
                                      floor=None if floor is None else floor[i])[0])
        return losses

    def train_online(self, env, steps: int, rng: np.random.Generator,
                     generator: torch.Generator, *, learning_starts: int = 1000,
                     capacity: int = 200_000, seed: int | None = None) -> list[float]:
        """Learn in `env` for `steps` steps: uniformly random actions for the first
        `learning_starts`, then `act` (mu plus exploration noise); after that, one update per
        step on a minibatch from a replay of the last `capacity` transitions. A terminal next
        state does not bootstrap; a time limit does. Returns each finished episode's return."""
        dim, low_high = self.obs_dim, [b.numpy() for b in self.action_bounds]
        replay = Replay(capacity, {"obs": ((dim,), torch.float32),
                                   "action": ((len(low_high[0]),), torch.float32),
                                   "reward": ((), torch.float32), "discount": ((), torch.float32),
                                   "next_obs": ((dim,), torch.float32)})
        returns, episode_return = [], 0.0
        obs, _ = env.reset(seed=seed)
        for t in range(steps):
            action = (rng.uniform(*low_high) if t < learning_starts else self.act(obs, rng))
            next_obs, reward, terminated, truncated, _ = env.step(action.astype(np.float32))
            replay.add(obs=obs, action=action, reward=reward, next_obs=next_obs,
                       discount=0.0 if terminated else self.config.gamma)
            episode_return += float(reward)
            obs = next_obs
            if terminated or truncated:
                returns.append(episode_return)
                episode_return = 0.0
                obs, _ = env.reset()
            if t >= learning_starts and replay.size >= self.config.batch_size:
                batch = replay.sample(self.config.batch_size, generator)
                self.update(batch["obs"], batch["action"], batch["reward"], batch["discount"],
                            batch["next_obs"], generator)
        return returns

    # --- files: safetensors weights + JSON, written atomically; nothing is unpickled ---------

    def _nets(self) -> dict[str, nn.Module]:
        return {"actor": self.actor, "critic": self.critic, "actor_target": self.actor_target,
                "critic_target": self.critic_target}

    def save(self, directory: str | Path) -> None:
        directory = Path(directory)
        save_tensors(directory / "ddpg.safetensors", prefixed_tensors(self._nets()))
        low, high = (b.tolist() for b in self.action_bounds)
        atomic_write_json(directory / "ddpg.json", {
            "format": FORMAT, "obs_dim": self.obs_dim, "action_low": low, "action_high": high,
            "updates": self.updates, "config": to_dict(self.config)})

    @classmethod
    def load(cls, directory: str | Path) -> DDPG:
        directory = Path(directory)
        meta, tensors = read_checkpoint(directory, "ddpg", FORMAT, "a DDPG learner",
                                        "give the directory DDPG.save wrote")
        try:
            config = from_dict(DDPGConfig, meta["config"])
            dim = int(meta["obs_dim"])
            ddpg = cls(-np.ones(dim), np.ones(dim), np.asarray(meta["action_low"]),
                       np.asarray(meta["action_high"]), config,
                       generator=torch.Generator().manual_seed(0))
            load_prefixed_tensors(ddpg._nets(), tensors)
            ddpg.updates = int(meta["updates"])
        except (KeyError, TypeError, ValueError, RuntimeError) as err:
            raise CheckpointError(f"{directory} is inconsistent ({err}): the files are "
                                  "corrupted; train and save the learner again") from None
        return ddpg


@dataclass(frozen=True)
class ActorPolicy:
    """The deterministic policy mu of a DDPG learner: a batch of observations -> actions. One
    observation at a time (an option running) goes through numpy, not torch: the same
    function up to float32 rounding, at a tenth of the cost."""

    ddpg: DDPG
    info: dict | None = None   # how the fit went, for logs
    columns: tuple[int, ...] | None = None   # the observation columns mu reads (None: all)

    def __post_init__(self):
        actor = self.ddpg.actor
        object.__setattr__(self, "_one", numpy_forward([actor.scale, *actor.body]))
        object.__setattr__(self, "_centre", actor.action_centre.numpy())
        object.__setattr__(self, "_half", actor.action_half.numpy())

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        if self.columns is not None:
            if obs.ndim < 1 or obs.shape[-1] <= max(self.columns):
                raise ValueError(f"this policy reads observation columns {self.columns}, got "
                                 f"observations of shape {obs.shape}: give it the "
                                 "environment's whole observation")
            obs = obs[..., self.columns]
        if obs.shape == (1, self.ddpg.obs_dim):
            return (self._centre + self._half * np.tanh(self._one(obs))).astype(np.float64)
        actions = self.ddpg.actions(obs.reshape(-1, self.ddpg.obs_dim))
        return actions.reshape(*obs.shape[:-1], actions.shape[-1])


@dataclass(frozen=True)
class DDPGPolicyLearner:
    """Option policies by offline DDPG on a fixed dataset; a `PolicyLearner` for
    `covering.options.build_option`. The bounds scale the networks' inputs and outputs, and
    `bounds` clip the targets (the goal reward's values lie in [0, 1]). With `columns` the
    networks see only those observation columns (the bounds are over them), and so does the
    policy."""

    obs_low: tuple[float, ...]
    obs_high: tuple[float, ...]
    action_low: tuple[float, ...]
    action_high: tuple[float, ...]
    config: DDPGConfig = DDPGConfig()
    bounds: tuple[float, float] | None = None
    columns: tuple[int, ...] | None = None

    def fit(self, data: Transitions, reward: np.ndarray, terminal: np.ndarray,
            rng: np.random.Generator) -> ActorPolicy:
        generator = torch.Generator().manual_seed(int(rng.integers(2**62)))
        ddpg = DDPG(np.array(self.obs_low), np.array(self.obs_high), np.array(self.action_low),
                    np.array(self.action_high), self.config, generator=generator)
        obs, next_obs = data.obs, data.next_obs
        if self.columns is not None:
            obs, next_obs = obs[:, self.columns], next_obs[:, self.columns]
        losses = ddpg.fit_offline(obs, data.action, reward, next_obs, terminal,
                                  generator, bounds=self.bounds, continues=data.continues)
        tail = losses[-max(1, len(losses) // 10):]
        return ActorPolicy(ddpg, info={"updates": ddpg.updates,
                                       "final_loss": float(np.mean(tail)),
                                       "favoured_share": ddpg.favoured_share},
                           columns=self.columns)
