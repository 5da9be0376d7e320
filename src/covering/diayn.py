"""DIAYN, "Diversity is all you need" (Eysenbach et al. 2019): the paper's skill-discovery
baseline (Section 4.1, Appendix A.1.1 and A.2.1; ../shared/specs/learners.md, DIAYN).

    z ~ p(z), uniform over the skills, drawn once per episode and given to the policy one-hot
    q(z | s): a classifier over the observation, trained by cross-entropy on (s', z)
    r(s', z) = log q(z | s') - log p(z)     (Eysenbach et al., Eq. 3), from the current q,
                                            recomputed for every minibatch
    pi(a | s, z): soft actor-critic on r (`covering.learners.sac`), over discrete actions
                  (Pinball) or continuous ones (the point robot)

Unlike covering options, nothing here looks at how states connect: the skills only have to
be told apart. `pretrain` is the loop; `held_out_accuracy` checks that the skills separate, on
fresh episodes. Skills become options (`Skills.options`): each initiates everywhere, has an
empty termination set and ends with probability `termination` (0.1) after every step. It acts
by drawing from its policy with a generator of its own, so one seed gives one run.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from gymnasium import spaces
from torch import nn
from tqdm.auto import tqdm

import covering
from covering.config import ConfigError, from_dict, to_dict
from covering.config.diayn import DIAYNConfig
from covering.io import CheckpointError, atomic_write_json, read_checkpoint, save_tensors
from covering.learners.replay import Replay
from covering.learners.sac import LOG_STD_RANGE, DiscreteSAC, GaussianSAC, categorical_draw
from covering.nets import (
    ScaledInput,
    adam,
    load_prefixed_tensors,
    mlp,
    numpy_forward,
    prefixed_tensors,
    reset_parameters,
)
from covering.options import Option

FORMAT = "covering.diayn/1"


def skill_reward(log_q: torch.Tensor, n_skills: int) -> torch.Tensor:
    """r = log q(z | s') - log p(z), with p uniform over `n_skills` (Eysenbach et al., Eq. 3):
    positive where the discriminator does better than chance."""
    return log_q + math.log(n_skills)


def with_skill(obs: np.ndarray, skills: np.ndarray, n_skills: int) -> np.ndarray:
    """The policy's input: each observation with its skill one-hot appended."""
    return np.concatenate([np.asarray(obs, np.float32),
                           np.eye(n_skills, dtype=np.float32)[np.asarray(skills)]], axis=1)


class Discriminator(nn.Module):
    """q(z | s): observations (scaled to about [-1, 1]) -> logits over the skills."""

    def __init__(self, obs_low, obs_high, n_skills: int, hidden: tuple[int, ...]):
        super().__init__()
        self.scale = ScaledInput(obs_low, obs_high)
        self.body = mlp(self.scale.dim, hidden, n_skills)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.body(self.scale(obs))


def make_learner(action_space, low, high, n_skills: int, config: DIAYNConfig,
                 generator: torch.Generator):
    """The SAC skill learner over observations plus a one-hot skill, for `action_space`."""
    low = np.concatenate([np.asarray(low, np.float32), np.zeros(n_skills, np.float32)])
    high = np.concatenate([np.asarray(high, np.float32), np.ones(n_skills, np.float32)])
    if isinstance(action_space, spaces.Discrete):
        return DiscreteSAC(low, high, int(action_space.n), config.sac, generator=generator)
    if isinstance(action_space, spaces.Box) and len(action_space.shape) == 1:
        return GaussianSAC(low, high, action_space.low, action_space.high, config.sac,
                           generator=generator)
    raise ConfigError(f"DIAYN takes a Discrete or a 1-d Box action space, got {action_space}")


class SkillPolicy:
    """Skill z's policy as an option policy: a batch of observations -> actions drawn from
    pi(. | s, z) with the policy's own generator (numpy, for one observation at a time)."""

    def __init__(self, learner, skill: int, n_skills: int, rng: np.random.Generator):
        self.learner, self.skill, self.n_skills, self.rng = learner, skill, n_skills, rng
        self._forward = numpy_forward([learner.policy[0], *learner.policy[1]])
        self.discrete = isinstance(learner, DiscreteSAC)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32).reshape(len(obs), -1)
        out = self._forward(with_skill(obs, np.full(len(obs), self.skill), self.n_skills))
        if self.discrete:
            return categorical_draw(np.exp(out - out.max(1, keepdims=True)), self.rng)
        mean, log_std = np.split(out, 2, axis=1)
        noise = self.rng.standard_normal(mean.shape)
        unit = np.tanh(mean + np.exp(np.clip(log_std, *LOG_STD_RANGE)) * noise)
        centre, half = self.learner.action_centre.numpy(), self.learner.action_half.numpy()
        return (centre + half * unit).astype(np.float64)


@dataclass
class Skills:
    """Learned skills: the SAC learner (its policy conditioned on z) and the discriminator."""

    learner: DiscreteSAC | GaussianSAC
    discriminator: Discriminator
    env: str
    config: DIAYNConfig
    training: dict | None = None   # what `pretrain` reported (accuracy, seconds, ...)

    @property
    def n_skills(self) -> int:
        return self.config.skills

    def classify(self, obs: np.ndarray) -> np.ndarray:
        """The discriminator's most likely skill for each observation."""
        with torch.no_grad():
            return self.discriminator(torch.as_tensor(np.asarray(obs, np.float32))).argmax(
                1).numpy()

    def options(self, count: int, seed: int, termination: float | None = None
                ) -> tuple[Option, ...]:
        """The first `count` skills as options: initiating everywhere, no termination set,
        ending with probability `termination` (default the config's) after every step."""
        if not 1 <= count <= self.n_skills:
            raise ConfigError(f"asked for {count} skill options, but {self.n_skills} skills "
                              "were learned: ask for 1 to that many")
        chance = self.config.termination if termination is None else termination
        if not 0 <= chance <= 1:
            raise ConfigError(f"termination must be a probability in [0, 1], got {chance}")

        def everywhere(obs):
            return np.ones(len(obs), dtype=bool)

        def nowhere(obs):
            return np.zeros(len(obs), dtype=bool)

        return tuple(Option(everywhere, nowhere, SkillPolicy(self.learner, z, self.n_skills,
                                                             np.random.default_rng([seed, 17, z])),
                            stop_probability=chance) for z in range(count))

    # --- files: safetensors weights + JSON, written atomically; nothing is unpickled -------

    def save(self, directory: str | Path) -> None:
        directory = Path(directory)
        nets = {"policy": self.learner.policy, "discriminator": self.discriminator}
        save_tensors(directory / "diayn.safetensors", prefixed_tensors(nets))
        learner = self.learner
        action = ({"n": learner.n_actions} if isinstance(learner, DiscreteSAC) else
                  {"low": (learner.action_centre - learner.action_half).tolist(),
                   "high": (learner.action_centre + learner.action_half).tolist()})
        atomic_write_json(directory / "diayn.json", {
            "format": FORMAT, "version": covering.__version__, "env": self.env,
            "obs_dim": self.discriminator.scale.dim, "action": action,
            "config": to_dict(self.config), "training": self.training})

    @classmethod
    def load(cls, directory: str | Path, *, env: str) -> Skills:
        """The skills `save` wrote to `directory`, refused unless they were learned in `env`."""
        directory = Path(directory)
        meta, tensors = read_checkpoint(directory, "diayn", FORMAT, "DIAYN skills",
                                        "give the directory `covering diayn --out` wrote")
        if meta.get("env") != env:
            raise CheckpointError(f"{directory} holds skills learned in {meta.get('env')!r}, "
                                  f"not {env!r}: pretrain skills in this environment")
        try:
            config = from_dict(DIAYNConfig, meta["config"])
            dim, action = int(meta["obs_dim"]), meta["action"]
            space = (spaces.Discrete(int(action["n"])) if "n" in action else
                     spaces.Box(np.asarray(action["low"], np.float32),
                                np.asarray(action["high"], np.float32)))
            generator = torch.Generator().manual_seed(0)
            learner = make_learner(space, -np.ones(dim), np.ones(dim), config.skills, config,
                                   generator)
            discriminator = Discriminator(-np.ones(dim), np.ones(dim), config.skills,
                                          config.discriminator_hidden)
            load_prefixed_tensors({"policy": learner.policy, "discriminator": discriminator},
                                  tensors)
        except (KeyError, TypeError, ValueError, RuntimeError) as err:
            raise CheckpointError(f"{directory} is inconsistent ({str(err).splitlines()[0]}): "
                                  "the files are corrupted; pretrain the skills again") from None
        return cls(learner, discriminator, env, config, meta.get("training"))


def rollout(envs: list, skills: np.ndarray, steps: int, act, rng: np.random.Generator,
            on_step=None) -> np.ndarray:
    """One episode per env, side by side, env i running skill `skills[i]` for at most `steps`
    steps. `act` maps policy inputs (observations with skills) to actions; `on_step` is called
    after every step with that step's transitions of the envs still running (obs, skill,
    action, next_obs, terminated). Returns the observations, (envs, steps + 1, obs_dim), NaN
    after an episode ended."""
    obs = np.stack([env.reset(seed=int(rng.integers(2**31)))[0] for env in envs])
    visited = np.full((len(envs), steps + 1, obs.shape[1]), np.nan)
    visited[:, 0] = obs
    alive = np.ones(len(envs), dtype=bool)
    for t in range(steps):
        rows = np.flatnonzero(alive)
        actions = act(obs[rows], skills[rows])
        next_obs = obs.copy()
        terminated = np.zeros(len(rows), dtype=bool)
        for j, i in enumerate(rows):
            action = actions[j]
            next_obs[i], _, terminated[j], truncated, _ = envs[i].step(
                int(action) if np.ndim(action) == 0 else action.astype(np.float32))
            if truncated:
                alive[i] = False
        if on_step is not None:
            on_step(obs[rows], skills[rows], actions, next_obs[rows], terminated)
        visited[rows, t + 1] = next_obs[rows]
        alive[rows[terminated]] = False
        obs = next_obs
        if not alive.any():
            break
    return visited


def pretrain(make_env, obs_low: np.ndarray, obs_high: np.ndarray, config: DIAYNConfig,
             seed: int, *, env_name: str, progress: bool = False, log=None) -> Skills:
    """Learn `config.skills` skills without reward in the environments `make_env()` builds
    (module docstring), for `config.episodes` episodes of `config.steps` steps, `parallel`
    at a time. The skills' `training` says what it did: updates, seconds, the final losses
    and entropy, and the held-out discriminator accuracy."""
    started = time.perf_counter()
    rng = np.random.default_rng([seed, 31])
    generator = torch.Generator().manual_seed(int(rng.integers(2**62)))
    envs = [make_env() for _ in range(config.parallel)]
    n = config.skills
    learner = make_learner(envs[0].action_space, obs_low, obs_high, n, config, generator)
    discriminator = Discriminator(obs_low, obs_high, n, config.discriminator_hidden)
    reset_parameters(discriminator, generator)
    discriminator_optimiser = adam(discriminator.parameters(), config.discriminator_lr)
    dim, discrete = len(obs_low), isinstance(learner, DiscreteSAC)
    action_shape = () if discrete else (len(learner.action_half),)
    replay = Replay(config.episodes * config.steps, {
        "obs": ((dim,), torch.float32), "skill": ((), torch.int64),
        "action": (action_shape, torch.int64 if discrete else torch.float32),
        "next_obs": ((dim,), torch.float32), "discount": ((), torch.float32)})
    last: dict = {}

    def update() -> None:
        batch = replay.sample(config.sac.batch_size, generator)
        onehot = nn.functional.one_hot(batch["skill"], n).float()
        logits = discriminator(batch["next_obs"])
        log_q = torch.log_softmax(logits, 1).gather(1, batch["skill"][:, None])[:, 0]
        reward = skill_reward(log_q.detach(), n)
        info = learner.update(torch.cat([batch["obs"], onehot], 1), batch["action"], reward,
                              batch["discount"], torch.cat([batch["next_obs"], onehot], 1),
                              generator)
        loss = nn.functional.cross_entropy(logits, batch["skill"])
        discriminator_optimiser.zero_grad(set_to_none=True)
        loss.backward()
        discriminator_optimiser.step()
        last.update(info, discriminator_loss=float(loss.detach()),
                    reward=float(reward.mean()))

    def on_step(obs, skills, actions, next_obs, terminated) -> None:
        replay.extend(obs=obs, skill=skills, action=actions, next_obs=next_obs,
                      discount=np.where(terminated, 0.0, config.sac.gamma))
        if replay.size >= max(config.learning_starts, config.sac.batch_size):
            for _ in range(config.updates_per_step):
                update()

    def act(inputs, skills):
        return learner.sample(with_skill(inputs, skills, n), rng)

    rounds = range(0, config.episodes, config.parallel)
    for first in tqdm(rounds, desc=f"DIAYN {env_name}", unit="round", disable=not progress):
        count = min(config.parallel, config.episodes - first)
        rollout(envs[:count], rng.integers(n, size=count), config.steps, act, rng, on_step)
        if log is not None:
            log(f"DIAYN: {first + count} episodes, {learner.updates} updates, "
                + ", ".join(f"{k} {v:.3g}" for k, v in last.items()))
    skills = Skills(learner, discriminator, env_name, config)
    accuracy, per_skill = held_out_accuracy(skills, envs, config.held_out_episodes,
                                            config.steps, np.random.default_rng([seed, 37]))
    skills.training = {"updates": learner.updates, "transitions": replay.stored,
                       "discriminator_accuracy": accuracy, "skill_accuracy": per_skill,
                       "seconds": time.perf_counter() - started, **last}
    return skills


def skill_walks(skills: Skills, envs: list, episodes: int, steps: int,
                rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """`episodes` fresh episodes of each skill, drawn from its policy: the observations
    visited (skills x episodes, steps + 1, obs_dim; NaN after an end) and each row's skill."""
    learner, n = skills.learner, skills.n_skills
    labels = np.repeat(np.arange(n), episodes)
    walks = []
    for first in range(0, len(labels), len(envs)):
        chunk = labels[first:first + len(envs)]
        walks.append(rollout(envs[:len(chunk)], chunk, steps,
                             lambda obs, z: learner.sample(with_skill(obs, z, n), rng), rng))
    return np.concatenate(walks), labels


def held_out_accuracy(skills: Skills, envs: list, episodes: int, steps: int,
                      rng: np.random.Generator) -> tuple[float, list[float]]:
    """The discriminator's accuracy over every state of fresh episodes of each skill (the
    start state excluded), overall and per skill; chance is 1 / skills."""
    walks, labels = skill_walks(skills, envs, episodes, steps, rng)
    states = walks[:, 1:]
    seen = ~np.isnan(states[..., 0])
    guesses = skills.classify(states[seen])
    truth = np.broadcast_to(labels[:, None], seen.shape)[seen]
    correct = guesses == truth
    return float(correct.mean()), [float(correct[truth == z].mean())
                                   for z in range(skills.n_skills)]


def gym_env_parts(env_id: str, steps: int):
    """For a registered Gymnasium id: a maker of its unwrapped environment (pretraining sets
    its own episode length) and the bounds of its observations, for scaling the networks."""
    import gymnasium as gym

    from covering.envs.point.env import PointEnv, observation_bounds

    if env_id not in gym.registry:
        raise ConfigError(f"environment {env_id!r} is not registered: give a Gymnasium id such "
                          "as covering/PinballEmpty-v0 or covering/PointMaze-v0")
    env = gym.make(env_id).unwrapped
    space = env.observation_space
    if isinstance(env, PointEnv):
        low, high = observation_bounds(env.layout, env.observe_block, steps)
    elif (isinstance(space, spaces.Box) and len(space.shape) == 1
          and np.isfinite(space.low).all() and np.isfinite(space.high).all()):
        low, high = space.low, space.high
    else:
        raise ConfigError(f"DIAYN needs a bounded 1-d Box observation space, and {env_id} has "
                          f"{space}")
    return (lambda: gym.make(env_id).unwrapped), np.asarray(low), np.asarray(high)


def pretrain_cached(make_env, obs_low: np.ndarray, obs_high: np.ndarray, config: DIAYNConfig,
                    seed: int, *, env_name: str, env_parts: dict, cache=None, log=None,
                    progress: bool = False) -> Skills:
    """`pretrain`, read from and written to a `covering.cache.DiscoveryCache` where one is
    given: the skills of one seed depend on the environment (`env_parts`), the config and the
    seed, not on how many of them an agent uses."""
    def compute() -> Skills:
        return pretrain(make_env, obs_low, obs_high, config, seed, env_name=env_name,
                        progress=progress, log=log)

    if cache is None:
        return compute()
    return cache.skills({"env": env_parts, "diayn": to_dict(config), "seed": seed}, env_name,
                        compute)


def skill_record(skills: Skills, envs: list, seed: int, directory=None, episodes: int = 5
                 ) -> dict:
    """What a run reports of its skills: the held-out accuracy and the pretraining's seconds;
    with a `directory`, `episodes` fresh walks of each skill saved there (skills/walks.npy,
    skills/labels.npy), for pictures of where each skill goes."""
    from covering.io import save_arrays

    training = skills.training or {}
    if directory is not None:
        walks, labels = skill_walks(skills, envs, episodes, skills.config.steps,
                                    np.random.default_rng([seed, 41]))
        save_arrays(Path(directory) / "skills", {"walks": walks, "labels": labels})
    return {"diayn_accuracy": training.get("discriminator_accuracy"),
            "diayn_skill_accuracy": training.get("skill_accuracy"),
            "diayn_seconds": training.get("seconds")}
