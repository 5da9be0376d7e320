"""What a PointFall run's option 1 (the bridge) ends in, over the data it was made from: the
random walk from the start (seed, 7, 0), exactly as the run samples it, and the data's traps
found as the run finds them (the first draw of (seed, 8, 0)). Per seed: the set's share of the
states; of the states in it, how many are trapped (the robot fallen into the chasm), how many
have the block dropped, how many the block pushed but not dropped and how many the robot over
the chasm (and the same for as many states at f's other end); and the transitions that enter
the set (where the goal reward pays), how many of them land in a trap and how many enter it on
the platform with the block dropped. Option 1 is read from (or added to) the discovery cache.

    cd benchmarks && python point_fall_first_set.py --seeds 0 1 2 3 4 \\
        --agent dco-3-cross-latest-k2 --cache ../runs/discovery-cache
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import report
from point_fall_f import BLOCK_Z, DROPPED_BELOW, robot_in_chasm
from point_fall_online_data import fall_run

BLOCK_MOVED = 0.5   # the block's centre this far from where it starts: pushed


def first_set(seed: int, spec: str, agent: str, cache: str | None) -> dict:
    from covering.cache import DiscoveryCache
    from covering.point_discovery import discover_point_options, discovery_traps, option_data

    started = time.perf_counter()
    config = fall_run(spec, agent, seed).config
    discovery = config.discovery
    (first,) = discover_point_options(
        1, "fall", discovery=discovery, eigen=config.eigen, ddpg=config.ddpg, seed=seed,
        observe_block=True, cache=None if cache is None else DiscoveryCache(cache))
    data = option_data("fall", (), discovery, np.random.default_rng([seed, 7, 0]), seed=seed,
                       index=0, observe_block=True)
    draw = np.random.default_rng([seed, 8, 0]).integers(2**31)   # the policy's first draw
    trapped = discovery_traps(data, discovery, np.random.default_rng(draw))
    in_set = first.option.termination(data.next_obs)
    entries = in_set & ~first.option.termination(data.obs)
    dropped = data.next_obs[:, BLOCK_Z] < DROPPED_BELOW
    block_start = data.obs[0, BLOCK_Z - 2:BLOCK_Z]      # the layout's, every episode's
    moved = ~dropped & (np.linalg.norm(data.next_obs[:, BLOCK_Z - 2:BLOCK_Z] - block_start,
                                       axis=1) > BLOCK_MOVED)
    f_next = first.eigenfunction(data.next_obs)     # oriented: the set is where f is low
    other_end = f_next >= np.quantile(f_next, 1 - in_set.mean())   # as many states, f high
    over_chasm = robot_in_chasm(data.next_obs)
    return {"seed": seed, "traps": discovery.traps, "data": discovery.first_data,
            "set_share": float(in_set.mean()),
            "set_trapped": float(trapped[in_set].mean()),
            "set_block_dropped": float(dropped[in_set].mean()),
            "set_block_moved": float(moved[in_set].mean()),
            "set_over_chasm": float(over_chasm[in_set].mean()),
            "other_end_trapped": float(trapped[other_end].mean()),
            "other_end_block_dropped": float(dropped[other_end].mean()),
            "other_end_block_moved": float(moved[other_end].mean()),
            "other_end_over_chasm": float(over_chasm[other_end].mean()),
            "entries": int(entries.sum()), "entries_trapped": int((entries & trapped).sum()),
            "entries_on_platform_dropped": int((entries & ~trapped & dropped).sum()),
            "seconds": time.perf_counter() - started}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--spec", default="point-offline")
    parser.add_argument("--agent", default="dco-3-cross-latest-k2")
    parser.add_argument("--cache", help="a discovery cache (option 1 is read from it or added)")
    parser.add_argument("--out")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = [first_set(seed, args.spec, args.agent, args.cache) for seed in args.seeds]
    lines = ["| seed | set's share | of the set: trapped | block dropped | block moved, not "
             "dropped | robot over the chasm | entries | of them into a trap | on the platform, "
             "block dropped | f's other end: trapped, dropped, moved, over the chasm | seconds |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|"]
    lines += [f"| {r['seed']} | {r['set_share']:.1%} | {r['set_trapped']:.0%} | "
              f"{r['set_block_dropped']:.0%} | {r['set_block_moved']:.0%} | "
              f"{r['set_over_chasm']:.0%} | {r['entries']} | "
              f"{r['entries_trapped']} | {r['entries_on_platform_dropped']} | "
              f"{r['other_end_trapped']:.0%}, {r['other_end_block_dropped']:.0%}, "
              f"{r['other_end_block_moved']:.0%}, {r['other_end_over_chasm']:.0%} | "
              f"{r['seconds']:.0f} |" for r in rows]
    report(args.out, args.json, rows, vars(args), "\n".join(lines))


if __name__ == "__main__":
    main()
