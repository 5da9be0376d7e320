"""The deep learners against a peer on problems with a known answer, side by side in one run:

    ddpg:  our DDPG against Stable-Baselines3's DDPG on Pendulum-v1, both with RL Zoo's
           Pendulum settings for DDPG (20,000 steps, the first 10,000 random, 400-300 networks,
           Adam 1e-3, gamma 0.98, Gaussian noise of std 0.1, one update per step; SB3's default
           batch 256 and tau 0.005). The answer: a swing-up policy returns about -150 to -200
           per 200-step episode, a random one about -1200.
    dqn:   our double DQN, as the point tasks' high level (`DQNHighLevel` in the agent's SMDP
           loop over CartPole's two actions), against SB3's DQN with RL Zoo's CartPole
           settings, 50,000 steps each. The answer: a balancing policy returns 500 (the time
           limit); 195 is the classic "solved".

Each learner's greedy policy is scored over 10 episodes after training, per seed. SB3 is a
benchmark-only dependency (`pip install stable-baselines3`).

    python benchmarks/learner_peers.py                     # both, seeds 0-2, the table
    python benchmarks/learner_peers.py --only dqn --seeds 0 --json
    python benchmarks/learner_peers.py --out docs/results/learner_peers.json
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from common import report  # noqa: E402

torch.set_num_threads(1)

PENDULUM = {"steps": 20_000, "learning_starts": 10_000, "hidden": (400, 300), "lr": 1e-3,
            "gamma": 0.98, "noise_std": 0.1, "batch_size": 256, "tau": 0.005,
            "buffer": 200_000}
CARTPOLE_OURS = {"steps": 50_000, "hidden": (256, 256), "lr": 1e-3, "batch_size": 64,
                 "tau": 0.01, "gamma": 0.99, "epsilon": 0.05}
CARTPOLE_SB3 = {"learning_rate": 2.3e-3, "batch_size": 64, "buffer_size": 100_000,
                "learning_starts": 1000, "gamma": 0.99, "target_update_interval": 10,
                "train_freq": 256, "gradient_steps": 128, "exploration_fraction": 0.16,
                "exploration_final_eps": 0.04, "policy_kwargs": {"net_arch": [256, 256]}}
EVAL_EPISODES = 10


def evaluate(env_id: str, act, seed: int) -> float:
    """Mean return of the greedy policy `act(obs) -> action` over EVAL_EPISODES episodes."""
    env = gym.make(env_id)
    returns = []
    for e in range(EVAL_EPISODES):
        obs, _ = env.reset(seed=10_000 + seed * 100 + e)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(act(obs))
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    return float(np.mean(returns))


def ddpg_ours(seed: int) -> float:
    from covering.config import DDPGConfig
    from covering.learners.ddpg import DDPG

    p = PENDULUM
    env = gym.make("Pendulum-v1")
    low, high = env.action_space.low, env.action_space.high
    config = DDPGConfig(actor_hidden=p["hidden"], critic_hidden=p["hidden"], actor_lr=p["lr"],
                        critic_lr=p["lr"], batch_size=p["batch_size"], gamma=p["gamma"],
                        tau=p["tau"], exploration_noise=p["noise_std"] / float(high[0]))
    ddpg = DDPG(env.observation_space.low, env.observation_space.high, low, high, config,
                generator=torch.Generator().manual_seed(seed))
    ddpg.train_online(env, p["steps"], np.random.default_rng(seed),
                      torch.Generator().manual_seed(seed + 1),
                      learning_starts=p["learning_starts"], capacity=p["buffer"], seed=seed)
    return evaluate("Pendulum-v1", lambda obs: ddpg.actions(obs[None])[0].astype(np.float32),
                    seed)


def ddpg_sb3(seed: int) -> float:
    from stable_baselines3 import DDPG
    from stable_baselines3.common.noise import NormalActionNoise

    p = PENDULUM
    model = DDPG("MlpPolicy", "Pendulum-v1", learning_rate=p["lr"], gamma=p["gamma"],
                 buffer_size=p["buffer"], learning_starts=p["learning_starts"],
                 batch_size=p["batch_size"], tau=p["tau"],
                 action_noise=NormalActionNoise(np.zeros(1), p["noise_std"] * np.ones(1)),
                 policy_kwargs={"net_arch": list(p["hidden"])}, seed=seed, device="cpu")
    model.learn(p["steps"])
    return evaluate("Pendulum-v1", lambda obs: model.predict(obs, deterministic=True)[0], seed)


def dqn_ours(seed: int) -> float:
    from covering.agent import HierarchicalAgent, run_episode
    from covering.config import DQNConfig
    from covering.learners.dqn import DQNHighLevel

    p = CARTPOLE_OURS
    env = gym.make("CartPole-v1")
    bound = np.array([2.4, 3.0, 0.21, 3.5])   # position, speed, angle, angular speed
    config = DQNConfig(hidden=p["hidden"], batch_norm=False, lr=p["lr"],
                       batch_size=p["batch_size"], tau=p["tau"], gamma=p["gamma"],
                       epsilon=p["epsilon"])
    high = DQNHighLevel(-bound, bound, 2, config, seed=seed, capacity=p["steps"])
    agent = HierarchicalAgent(high, [0, 1])
    rng, steps, episode = np.random.default_rng(seed), 0, 0
    while steps < p["steps"]:
        steps += run_episode(env, agent, rng, seed=seed * 100_000 + episode).steps
        episode += 1
    available = np.ones(2, dtype=bool)
    return evaluate("CartPole-v1",
                    lambda obs: high.dqn.act(obs, available, rng, epsilon=0.0), seed)


def dqn_sb3(seed: int) -> float:
    from stable_baselines3 import DQN

    model = DQN("MlpPolicy", "CartPole-v1", seed=seed, device="cpu", **CARTPOLE_SB3)
    model.learn(CARTPOLE_OURS["steps"])
    return evaluate("CartPole-v1", lambda obs: int(model.predict(obs, deterministic=True)[0]),
                    seed)


PROBLEMS = {"ddpg": ("Pendulum-v1", {"ours": ddpg_ours, "stable-baselines3": ddpg_sb3}),
            "dqn": ("CartPole-v1", {"ours": dqn_ours, "stable-baselines3": dqn_sb3})}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=tuple(PROBLEMS), default=None)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    results: dict = {}
    lines = ["| problem | learner | greedy return per seed | mean | train s per seed |",
             "|---|---|---|---:|---:|"]
    for name, (env_id, learners) in PROBLEMS.items():
        if args.only not in (None, name):
            continue
        for learner, train in learners.items():
            scores, seconds = [], []
            for seed in args.seeds:
                started = time.perf_counter()
                scores.append(train(seed))
                seconds.append(time.perf_counter() - started)
                print(f"{env_id} {learner} seed {seed}: {scores[-1]:.0f} in {seconds[-1]:.0f} s",
                      file=sys.stderr, flush=True)   # progress: each run takes minutes
            results.setdefault(name, {})[learner] = {"returns": scores, "seconds": seconds}
            lines.append(f"| {env_id} | {learner} | {', '.join(f'{s:.0f}' for s in scores)} | "
                         f"{np.mean(scores):.0f} | {np.mean(seconds):.0f} |")
    meta = {"seeds": args.seeds, "pendulum": {k: list(v) if isinstance(v, tuple) else v
                                              for k, v in PENDULUM.items()},
            "cartpole_ours": {k: list(v) if isinstance(v, tuple) else v
                              for k, v in CARTPOLE_OURS.items()},
            "cartpole_sb3": CARTPOLE_SB3, "eval_episodes": EVAL_EPISODES,
            "torch": torch.__version__}
    report(args.out, args.json, results, meta, "\n".join(lines))


if __name__ == "__main__":
    main()
