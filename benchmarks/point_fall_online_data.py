"""What PointFall's online options are built from: per option of dco-online-3-bc (point-online's
agent), how many of the agent's transitions so far have the block dropped into the chasm,
PointFall's bottleneck, and how many of the option's termination set hold it. Offline, f
finds that bottleneck only in data that holds it (point_fall_f.py); online data is the
agent's first 2000-6000 steps. Runs each seed's agent for 7 episodes (its 3 options appear by
step 6000) with the same config and seed as the sweep, so the options are the sweep's.

    python benchmarks/point_fall_online_data.py --seeds 0 1 2 3 4 \
        --out docs/results/point_fall_online_data.json
    python benchmarks/point_fall_online_data.py --spec point-online-ablation \
        --agent dco-online-3-bc-late --episodes 61 \
        --out docs/results/point_fall_online_data_late.json
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import re

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402
from common import report  # noqa: E402
from point_fall_f import BLOCK_Z, DROPPED_BELOW, robot_in_chasm  # noqa: E402

torch.set_num_threads(1)


def fall_run(spec: str, agent: str, seed: int = 0):
    """The PointFall run of `agent` in the bundled or given sweep `spec`, for `seed`; the
    bundled point-offline's agents include the PointFall variants it moved to a spec of their
    own (point-fall-variants, the same run ids)."""
    from covering.experiments.spec import expand, load_sweep

    specs = [spec, *(["point-fall-variants"] if spec == "point-offline" else [])]
    runs = [r for name in specs for r in expand(load_sweep(name))
            if r.labels == {"agent": agent, "task": "fall"} and r.seed == seed]
    if not runs:
        raise SystemExit(f"no PointFall run of agent {agent!r} with seed {seed} in "
                         f"{' or '.join(specs)}: check --agent, --seeds and --spec")
    return runs[0]


def save_option_data(folder: str, seed: int, index: int, data) -> None:
    """The transitions option `index` of a `seed` run was built from, as npz (`--save-data`)."""
    os.makedirs(folder, exist_ok=True)
    np.savez_compressed(f"{folder}/seed{seed}-option{index + 1}.npz",
                        **{k: v for k, v in data._asdict().items() if v is not None})


def load_option_data(path):
    """(seed, option index from 0, Transitions) from a file `save_option_data` wrote."""
    from covering.types import Transitions

    with np.load(path) as saved:
        data = Transitions(**{name: saved[name] for name in saved.files})
    seed, option = re.search(r"seed(\d+)-option(\d+)", os.path.basename(path)).groups()
    return int(seed), int(option) - 1, data


def one_seed(seed: int, spec: str = "point-online", agent: str = "dco-online-3-bc",
             episodes: int = 7, save_data: str | None = None) -> list[dict]:
    import covering.point_discovery as point_discovery
    from covering.experiments.point import point_task
    from covering.experiments.registry import RunContext

    config = dataclasses.replace(fall_run(spec, agent, seed).config, episodes=episodes)
    rows, original = [], point_discovery.point_online_builder

    def recording_builder(*args, **kwargs):
        build = original(*args, **kwargs)

        def build_and_count(data, options, index):
            found = build(data, options, index)
            if save_data:
                save_option_data(save_data, seed, index, data)
            dropped = data.obs[:, BLOCK_Z] < DROPPED_BELOW
            in_chasm = robot_in_chasm(data.obs)
            in_set = np.asarray(found.option.termination(data.obs), dtype=bool)
            rows.append({"option": index + 1, "transitions": int(len(dropped)),
                         "block_dropped": int(dropped.sum()),
                         "robot_in_chasm": int(in_chasm.sum()),
                         "set_share": float(in_set.mean()),
                         "set_block_dropped": int((in_set & dropped).sum()),
                         "set_robot_in_chasm": int((in_set & in_chasm).sum())})
            return found

        return build_and_count

    point_discovery.point_online_builder = recording_builder
    try:
        point_task(config, seed, RunContext(("episode", "episode_return", "steps", "goal",
                                             "options")))
    finally:
        point_discovery.point_online_builder = original
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--spec", default="point-online")
    parser.add_argument("--agent", default="dco-online-3-bc")
    parser.add_argument("--episodes", type=int, default=7,
                        help="episodes to run: enough for the agent's options to appear")
    parser.add_argument("--save-data", help="a folder to save each option's data in (npz)")
    parser.add_argument("--out")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    results, lines = {}, ["| seed | option | agent's transitions | with the block dropped | "
                          "with the robot in the chasm | set's share of them | "
                          "set states with the block dropped | "
                          "set states with the robot in the chasm |",
                          "|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for seed in args.seeds:
        results[str(seed)] = one_seed(seed, args.spec, args.agent, args.episodes,
                                     args.save_data)
        for r in results[str(seed)]:
            lines.append(f"| {seed} | {r['option']} | {r['transitions']} | {r['block_dropped']} "
                         f"| {r['robot_in_chasm']} | {r['set_share']:.3f} "
                         f"| {r['set_block_dropped']} | {r['set_robot_in_chasm']} |")
    report(args.out, args.json, results, {"agent": f"{args.spec} {args.agent}, fall",
                                          "dropped": f"block z < {DROPPED_BELOW}"},
           "\n".join(lines))


if __name__ == "__main__":
    main()
