"""What the greedy policy of SB3's DQN over the options does after training (the diagnosis
in docs/results/sb3.md of dco-smdp's greedy MountainCar policy): the agent `dco-smdp` of
sb3_options.py, trained for --steps primitive steps, then 3 greedy episodes, printing the
Q-values of the first decisions and the actions taken.

    cd benchmarks && python sb3_greedy_check.py --env MountainCar-v0 --seed 0 --steps 50000
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="MountainCar-v0")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=50000)
    args = parser.parse_args()

    import gymnasium as gym
    import torch
    from sb3_options import DQN_SETTINGS, goal_tracker, primitive_clock_dqn

    import covering
    from covering.sb3 import smdp_kwargs

    torch.set_num_threads(1)
    options = covering.discover(args.env, 3, seed=args.seed)
    settings = DQN_SETTINGS[args.env]

    def make():
        return covering.OptionsWrapper(gym.make(args.env), options, gamma=settings["gamma"],
                                       unavailable="step")

    env = make()
    model = primitive_clock_dqn()("MlpPolicy", env, seed=args.seed, device="cpu",
                                  **{**settings, **smdp_kwargs(env)})
    model.learn(args.steps, callback=goal_tracker(args.steps))
    env = make()
    for episode in range(3):
        obs, _ = env.reset(seed=10_000 + args.seed + episode)
        actions, steps = [], 0
        while True:
            action, _ = model.predict(obs, deterministic=True)
            if len(actions) < 2:
                q = model.q_net(torch.as_tensor(obs[None], dtype=torch.float32))
                print(f"  obs {np.round(obs, 3)}: Q {np.round(q.detach().numpy()[0], 1)}")
            actions.append(int(action))
            obs, _, terminated, truncated, info = env.step(int(action))
            steps += info["option_steps"]
            if terminated or truncated:
                break
        print(f"episode {episode}: goal {terminated}, {steps} primitive steps, {len(actions)} "
              f"decisions, actions taken {np.bincount(actions, minlength=env.action_space.n)}")


if __name__ == "__main__":
    main()
