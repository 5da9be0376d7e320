"""Where PointFall's online options leave the robot: per option of finished agent runs, 20 tries
from the start (`point_reach_trials`, 5% random actions, with a generator of its own, (seed, 13,
option index), so the counts are not the runs' stored reach rates), and at each arrival
whether the block has dropped into the chasm (the bridge built), whether the robot fell in (the
observation has no height, so a robot on the bridge and one fallen beside it differ only in
x, y), and whether a scripted crossing (`test_point_env`'s last waypoints: onto the bridge,
over it, to the goal) then reaches the goal within 400 steps. An option that arrives with the
bridge built and the robot on the platform leaves the goal a short walk away; the high level
still has to learn that walk from the reward.

    cd benchmarks && python point_fall_arrivals.py \
        ../runs/point-fall-online-20/dco-online-3-bc-late-dis_fall_s* \
        --out ../docs/results/point_fall_arrivals.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402
from common import report  # noqa: E402
from point_fall_f import BLOCK_Z, DROPPED_BELOW  # noqa: E402

torch.set_num_threads(1)

CROSSING = [(4.0, 5.6), (4.0, 12.0), (0.0, 12.5)]   # onto the bridge, over it, to the goal
CROSS_STEPS = 400
ON_THE_BRIDGE = 0.6   # a robot within this of the first waypoint's y starts from the second


def cross(env, obs) -> bool:
    """Drive the crossing's waypoints from `obs` (the ones above the robot); True at the goal."""
    from covering.envs.point.waypoints import follow

    first = 0 if obs[1] < CROSSING[0][1] - ON_THE_BRIDGE else 1
    reached, _ = follow(env, obs, CROSSING[first:], CROSS_STEPS)
    return reached is not None


def one_option(option, rng: np.random.Generator, tries: int) -> dict:
    """The counts of one option's `tries` reach trials (`point_reach_trials`, 5% random
    actions), each arrival followed by the scripted crossing."""
    from covering.point_discovery import point_reach_trials

    def then_cross(env, obs, info) -> bool:
        if info["goal_reached"]:   # the episode is over: nothing to cross
            return True
        return not info["fell"] and cross(env, obs)

    trials = point_reach_trials("fall", option, rng, tries=tries, observe_block=True,
                                on_arrival=then_cross)
    arrived = trials.reached
    bridge = arrived & (trials.final_obs[:, BLOCK_Z] < DROPPED_BELOW)
    fell = arrived & trials.fell
    return {"arrived": int(arrived.sum()), "bridge": int(bridge.sum()), "fell": int(fell.sum()),
            "bridge_on_platform": int((bridge & ~fell).sum()),
            "goal_after": sum(bool(a) for a in trials.after if a is not None)}


def one_run(run: Path, tries: int) -> dict | None:
    """The run's counts per option; None (with a line on stderr) for a run whose option weights
    are gone (an archived run keeps its text files only)."""
    from covering.io import CheckpointError
    from covering.point_discovery import point_env_name
    from covering.saved_options import load_options

    summary = json.loads((run / "summary.json").read_text())
    seed = int(json.loads((run / "config.json").read_text())["seed"])
    try:
        options = load_options(run / "options", env=point_env_name("fall", True))
    except CheckpointError as err:
        print(f"skipped {run.name}: {err}", file=sys.stderr)
        return None
    return {"seed": seed, "last100_return": summary["metrics"]["last100_return"],
            "options": [one_option(o, np.random.default_rng([seed, 13, i]), tries)
                        for i, o in enumerate(options)]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="finished PointFall run folders")
    parser.add_argument("--tries", type=int, default=20)
    parser.add_argument("--out")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    found = (one_run(r, args.tries) for r in args.runs)
    results = sorted((r for r in found if r is not None), key=lambda r: r["seed"])
    lines = ["| seed | last-100 return | option | arrived | with the bridge built | "
             "with the robot fallen in | bridge built, robot on the platform | "
             "goal by the scripted crossing after arrival |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in results:
        for i, c in enumerate(r["options"]):
            lines.append(f"| {r['seed']} | {r['last100_return']:.1f} | {i + 1} | {c['arrived']} "
                         f"| {c['bridge']} | {c['fell']} | {c['bridge_on_platform']} "
                         f"| {c['goal_after']} |")
    report(args.out, args.json, {str(r["seed"]): r for r in results},
           {"tries": args.tries, "epsilon": 0.05, "crossing": CROSSING,
            "cross_steps": CROSS_STEPS, "dropped": f"block z < {DROPPED_BELOW}"},
           "\n".join(lines))


if __name__ == "__main__":
    main()
