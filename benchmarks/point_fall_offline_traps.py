"""What the trap finder marks in PointFall's offline discovery data, by what it clusters over.

Option 1's data as a `dco-3-bridge` run samples it (200 episodes of 2000 steps of the uniform
random behaviour from the start, each action held 10 steps, the block observed; generator
(seed, 5) as `--seed` gives, not the sweep's). `covering.traps.find_traps`, with the settings of
`discovery.traps = "excluded"`, then runs once over each `discovery.trap_inputs` asked for.
Scored against the simulator's geometry: the robot fallen into the chasm (what should be
marked) and the bridge built, the block dropped with the robot not fallen (what should not).

    cd benchmarks && python point_fall_offline_traps.py --seeds 0 1 --inputs positions position \
        --out ../docs/results/point_fall_offline_traps.json

`--save-data DIR` keeps the data (`seedS-option1.npz`), for `point_fall_online_fit.py` to
build option 1 from it with a spec's agent (`--spec point-offline --agent dco-3-bridge`).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from common import report  # noqa: E402
from point_fall_f import BLOCK_Z, DROPPED_BELOW  # noqa: E402
from point_fall_online_data import save_option_data  # noqa: E402
from point_fall_online_fit import robot_fallen  # noqa: E402


def score(seed: int, inputs: list[str], episodes: int, steps: int,
          save_data: str | None = None) -> list[dict]:
    from covering.config.point import PointDiscoveryConfig
    from covering.point_discovery import discovery_traps, sample_point

    data = sample_point("fall", episodes, steps, np.random.default_rng([seed, 5]),
                        observe_block=True, action_repeat=10)
    if save_data:   # for point_fall_online_fit.py, which builds options from it
        save_option_data(save_data, seed, 0, data)
    fallen = robot_fallen(data.next_obs)
    bridge = (data.next_obs[:, BLOCK_Z] < DROPPED_BELOW) & ~fallen
    rows = []
    for name in inputs:
        discovery = dataclasses.replace(PointDiscoveryConfig(), traps="excluded",
                                        trap_inputs=name)
        started = time.perf_counter()
        found = discovery_traps(data, discovery, np.random.default_rng([seed, 19, 0]))
        rows.append({"seed": seed, "trap_inputs": name, "transitions": len(found),
                     "fallen_share": float(fallen.mean()), "bridge_share": float(bridge.mean()),
                     "marked_share": float(found.mean()),
                     "precision": float((found & fallen).sum() / max(found.sum(), 1)),
                     "recall": float((found & fallen).sum() / max(fallen.sum(), 1)),
                     "bridge_marked": float((found & bridge).sum() / max(bridge.sum(), 1)),
                     "seconds": time.perf_counter() - started})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--inputs", nargs="+", default=["positions", "position"])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--save-data", help="save the data here as seedS-option1.npz")
    parser.add_argument("--out")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = [row for seed in args.seeds
            for row in score(seed, args.inputs, args.episodes, args.steps, args.save_data)]
    lines = ["| seed | trap_inputs | robot fallen: share of data | bridge built: share | "
             "marked: share | precision | recall | bridge-built states marked |",
             "|---:|---|---:|---:|---:|---:|---:|---:|"]
    lines += [f"| {r['seed']} | {r['trap_inputs']} | {r['fallen_share']:.3f} | "
              f"{r['bridge_share']:.3f} | {r['marked_share']:.3f} | {r['precision']:.2f} | "
              f"{r['recall']:.2f} | {r['bridge_marked']:.2f} |" for r in rows]
    report(args.out, args.json, {"rows": rows},
           {"episodes": args.episodes, "steps": args.steps, "action_repeat": 10},
           "\n".join(lines))


if __name__ == "__main__":
    main()
