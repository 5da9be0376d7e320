"""Point-task speed: steps/s of the Gymnasium env beside a raw `mujoco.mj_step` loop on the same
model, side by side in one process on one core.

Every variant runs the same work: --episodes episodes of --steps uniformly random actions, drawn
in advance from one seed, from a reset (heading drawn by the same seed). The raw loop is the
physics alone: per step it turns the action into the same three actuator commands the env
sends, then calls `mj_step` for the env's frame skip; the env adds the action check, the
observation, the reward and the info. Each figure is the best of --repeats runs (other jobs on
a shared machine only slow a run down). `ratio` is the seconds per step of a variant over the
raw loop's: the issue asks for at most 3 for the env.

    python benchmarks/point_speed.py            # the table
    python benchmarks/point_speed.py --json     # one JSON object: steps_per_s and ratio
    python benchmarks/point_speed.py --out docs/results/point_speed.json   # table + file
"""

from __future__ import annotations

import argparse
import datetime
import math
import os
import platform
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

import covering  # noqa: E402, F401  (registers the ids)
from covering.envs.point.env import MOVE_SCALE, PointEnv  # noqa: E402
from covering.envs.point.model import FRAME_SKIP  # noqa: E402

TASKS = {"maze": "covering/PointMaze-v0", "push": "covering/PointPush-v0",
         "fall": "covering/PointFall-v0"}


def run_raw(task: str, actions: np.ndarray, seed: int) -> int:
    env = PointEnv(task, observe_block=task != "maze")
    model, data, heading_index, dt = env.model, env.data, env._heading, env.dt
    for e, episode in enumerate(actions):
        env.reset(seed=seed + e)
        for move, turn in episode:
            heading = data.qpos[heading_index] + turn
            speed = MOVE_SCALE * move / dt
            data.ctrl[0], data.ctrl[1], data.ctrl[2] = (speed * math.cos(heading),
                                                        speed * math.sin(heading), turn / dt)
            mujoco.mj_step(model, data, nstep=FRAME_SKIP)
    return actions.shape[0] * actions.shape[1]


def run_env(task: str, actions: np.ndarray, seed: int) -> int:
    env = PointEnv(task, observe_block=task != "maze")
    for e, episode in enumerate(actions):
        env.reset(seed=seed + e)
        for action in episode:
            env.step(action)
    return actions.shape[0] * actions.shape[1]


def run_gym_make(task: str, actions: np.ndarray, seed: int) -> int:
    kwargs = {"observe_block": True} if task != "maze" else {}
    env = gym.make(TASKS[task], max_episode_steps=actions.shape[1], **kwargs)
    for e, episode in enumerate(actions):
        env.reset(seed=seed + e)
        for action in episode:
            env.step(action)
    return actions.shape[0] * actions.shape[1]


VARIANTS = {
    "raw_mujoco": (run_raw, "raw mj_step loop (the physics alone)"),
    "env": (run_env, "PointEnv.step"),
    "gym_make": (run_gym_make, "gym.make(...).step (with its wrappers)"),
}


def measure(task: str, episodes: int, steps: int, repeats: int, seed: int) -> dict[str, float]:
    rng = np.random.default_rng(seed)
    actions = rng.uniform([-1.0, -0.25], [1.0, 0.25], size=(episodes, steps, 2))
    rates = {}
    for name, (run, _) in VARIANTS.items():
        best = 0.0
        for _ in range(repeats):
            started = time.perf_counter()
            done = run(task, actions, seed)
            best = max(best, done / (time.perf_counter() - started))
        rates[name] = best
    return rates


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object instead")
    parser.add_argument("--out", type=str, default=None,
                        help="also write the results (JSON) to this file")
    parser.add_argument("--repeats", type=int, default=3, help="best of this many runs")
    parser.add_argument("--episodes", type=int, default=2, help="episodes per run")
    parser.add_argument("--steps", type=int, default=2000, help="steps per episode")
    parser.add_argument("--seed", type=int, default=0, help="seed of the actions and resets")
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.steps < 1 or args.repeats < 1:
        parser.error("--episodes, --steps and --repeats must be positive")

    results = {}
    for task in TASKS:
        rates = measure(task, args.episodes, args.steps, args.repeats, args.seed)
        raw = rates["raw_mujoco"]
        results[task] = {name: {"steps_per_s": rate, "ratio": raw / rate}
                         for name, rate in rates.items()}
    meta = {"command": " ".join([os.path.basename(sys.executable), *sys.argv]),
            "platform": platform.platform(), "python": platform.python_version(),
            "mujoco": mujoco.__version__, "numpy": np.__version__,
            "cpu_count": os.cpu_count(), "date": datetime.date.today().isoformat(),
            "episodes": args.episodes, "steps": args.steps, "repeats": args.repeats,
            "seed": args.seed, "frame_skip": FRAME_SKIP,
            "ratio": "seconds per step of the variant / of raw_mujoco (target: env <= 3)",
            "variants": {name: desc for name, (_, desc) in VARIANTS.items()}}
    lines = [f"Point tasks, steps/s on one core, best of {args.repeats} ({meta['platform']}, "
             f"{meta['cpu_count']} CPUs, mujoco {meta['mujoco']}, {meta['date']}); in brackets "
             "the cost per step over the raw physics",
             f"{'variant':<42}" + "".join(f"{t:>22}" for t in TASKS)]
    for name, (_, desc) in VARIANTS.items():
        lines.append(f"{desc:<42}" + "".join(
            f"{results[t][name]['steps_per_s']:>13,.0f} ({results[t][name]['ratio']:>4.2f}x)"
            for t in TASKS))
    # benchmarks/ is on sys.path when this file runs as a script
    from common import report

    report(args.out, args.json, results, meta, "\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
