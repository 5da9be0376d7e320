"""Can PointFall's online bridge option be reached, with the robot still on the platform? An
option rebuilt from saved agent data, as the online run builds it, at several TD3+BC update
counts and percentiles k.

Reads the data an online agent built an option from (`point_fall_online_data.py --save-data
DIR`; option 1's is the agent's first 20 000 steps, which hold no options and so are the same
for every late agent of one seed), builds that option with the run's own settings and
generator (`covering.point_discovery.point_option`, generator (seed, 17, option index);
`--agent` picks the orientation and learner) with `ddpg.train_steps` and `discovery.k` set to
each of `--updates` and `--k`, and runs it 20 times from the start: how many arrive, how many
of those with the block dropped into the chasm (the bridge built), how many with the robot
fallen in, and how many fell in at all. `--traps` also builds it with the chasm kept out of its
termination set: `oracle` marks the robot's falls from the simulator's geometry, `excluded`
uses what `covering.traps.find_traps` finds (discovery.traps = "excluded") and scores it
against the oracle.

    cd benchmarks && python point_fall_online_fit.py /tmp/falldata/seed1-option1.npz \
        /tmp/falldata/seed2-option1.npz --updates 5000 20000 \
        --out ../docs/results/point_fall_online_fit.json
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402
from common import report  # noqa: E402
from point_fall_f import BLOCK_Z, DROPPED_BELOW, robot_in_chasm  # noqa: E402
from point_fall_online_data import fall_run, load_option_data  # noqa: E402

from covering.envs.point.layouts import LAYOUTS  # noqa: E402

torch.set_num_threads(1)


def robot_fallen(obs: np.ndarray) -> np.ndarray:
    """Which PointFall observations have the robot fallen into the chasm: over a chasm cell
    and not on the bridge (the dropped block's cell), what a trap detector should find."""
    half = LAYOUTS["fall"].cell_size / 2
    on_block = np.all(np.abs(obs[:, :2] - obs[:, 7:9]) < half, axis=1)
    return robot_in_chasm(obs) & ~(on_block & (obs[:, BLOCK_Z] < DROPPED_BELOW))


def one_fit(path: Path, config, updates: int, k: float, traps: str = "kept",
            hidden: int | None = None) -> dict:
    from covering.point_discovery import point_option, point_reach_trials

    seed, index, data = load_option_data(path)
    fallen = robot_fallen(data.next_obs)
    ddpg = dataclasses.replace(config.ddpg, train_steps=updates)
    if hidden is not None:
        ddpg = dataclasses.replace(ddpg, actor_hidden=(hidden, hidden),
                                   critic_hidden=(hidden, hidden))
    discovery = dataclasses.replace(config.discovery, k=k)
    trapped, detected = (fallen, {}) if traps == "oracle" else (None, {})
    if traps == "excluded":
        trapped, detected = detected_traps(data, discovery, seed, index, fallen)
    rng = np.random.default_rng([seed, 17, index])
    started = time.perf_counter()
    found = point_option(data, discovery, config.eigen, ddpg, rng, rng, index, started,
                         trapped=trapped)
    seconds = time.perf_counter() - started
    option = found.option
    dropped = data.obs[:, BLOCK_Z] < DROPPED_BELOW
    in_set = np.asarray(option.termination(data.obs), dtype=bool)
    trials = point_reach_trials("fall", option, np.random.default_rng([seed, 13, index]),
                                observe_block=True)
    bridge = trials.final_obs[:, BLOCK_Z] < DROPPED_BELOW
    return {"seed": seed, "option": index + 1, "updates": updates, "k": k, "traps": traps,
            "hidden": list(ddpg.actor_hidden),
            "seconds": seconds,
            "set_dropped_share": float(dropped[in_set].mean()) if in_set.any() else None,
            "reach_rate": float(trials.reached.mean()),
            "arrived_block_dropped": int((trials.reached & bridge).sum()),
            "arrived_fallen": int((trials.reached & trials.fell).sum()),
            "runs_fell": int(trials.fell.sum()), **detected}


def detected_traps(data, discovery, seed: int, index: int,
                   fallen: np.ndarray) -> tuple[np.ndarray, dict]:
    """The transitions `covering.traps.find_traps` marks as ending in a trap, with the
    settings of `discovery.traps = "excluded"` and a generator of its own, (seed, 19, option
    index), and how well they match `robot_fallen`: (mask, precision and recall). The option
    is then built from this mask, so the score is the mask's it used."""
    from covering.point_discovery import discovery_traps

    found = discovery_traps(data, discovery, np.random.default_rng([seed, 19, index]))
    hits = int((found & fallen).sum())
    return found, {"fallen_share": float(fallen.mean()), "detected_share": float(found.mean()),
                   "detector_precision": hits / max(int(found.sum()), 1),
                   "detector_recall": hits / max(int(fallen.sum()), 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="+", type=Path, help="option npz files (--save-data)")
    parser.add_argument("--spec", default="point-online-ablation")
    parser.add_argument("--agent", default="dco-online-3-bc-late-distant")
    parser.add_argument("--updates", type=int, nargs="+", default=[5000, 20000])
    parser.add_argument("--k", type=float, nargs="+", help="percentiles (default: the agent's)")
    parser.add_argument("--traps", nargs="+", default=["kept"],
                        choices=["kept", "oracle", "excluded"],
                        help="kept: the run's option; oracle: the robot's falls marked as "
                             "traps (build_option's trapped=); excluded: the traps "
                             "covering.traps finds (discovery.traps), scored against the "
                             "oracle")
    parser.add_argument("--hidden", type=int, nargs="+",
                        help="widths of the option policy's two hidden layers, actor and critic "
                             "alike (default: the agent's, 300)")
    parser.add_argument("--out")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    config = fall_run(args.spec, args.agent).config
    results, lines = {}, [
        "| data | traps | hidden | TD3+BC updates | k | set: block dropped | "
        "20 runs from the start: reached | arrived with the block dropped | "
        "arrived fallen in | runs fallen | detector precision, recall | seconds |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|"]
    for path in args.files:
        for traps, hidden, updates, k in itertools.product(
                args.traps, args.hidden or [None], args.updates, args.k or [config.discovery.k]):
            key = (f"{path.stem}-{updates}-k{k:g}" + ("" if traps == "kept" else f"-{traps}")
                   + ("" if hidden is None else f"-h{hidden}"))
            r = results[key] = one_fit(path, config, updates, k, traps, hidden)
            share = "-" if r["set_dropped_share"] is None else f"{r['set_dropped_share']:.3f}"
            detector = (f"{r['detector_precision']:.2f}, {r['detector_recall']:.2f}"
                        if "detector_recall" in r else "-")
            lines.append(f"| {path.stem} | {traps} | {r['hidden'][0]} | {updates} | {k:g} | "
                         f"{share} | "
                         f"{r['reach_rate']:.2f} | {r['arrived_block_dropped']} | "
                         f"{r['arrived_fallen']} | {r['runs_fell']} | {detector} | "
                         f"{r['seconds']:.0f} |")
    report(args.out, args.json, results, {"spec": args.spec, "agent": args.agent},
           "\n".join(lines))


if __name__ == "__main__":
    main()
