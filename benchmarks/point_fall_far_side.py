"""How often the data a PointFall run builds option 2 from reaches the chasm's far side: the random
behaviour with option 1 (the bridge), sampled exactly as the run samples it (seed, 7, 1;
`option_data`, so twice for an agent with `later_restart` traps), option 1 built as the run
builds it (through the discovery cache, so a cached run's option is read back). Per seed:
episodes in which the block dropped, the robot got to the far side (y above `FAR_SIDE`) and the
goal was reached, and the far side's share of the states, beside the k = 10 set's 10%. With
`--set`, option 2 itself too (through the cache: run it after the run has built option 2), and
what its termination set holds of that data: the far side, the robot over the chasm (on the
bridge or fallen in); and both ends of its f, over all the states and over those outside the
data's traps, with how many episodes enter each and when (what orient "latest" compares).

    cd benchmarks && python point_fall_far_side.py --seeds 0 --cache ../runs/discovery-cache \\
        --out ../docs/results/point_fall_far_side.json
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import report
from point_fall_f import BLOCK_Z, DROPPED_BELOW, robot_in_chasm
from point_fall_online_data import fall_run

FAR_SIDE = 10.5   # the chasm spans y 6-10; past 10 + the robot's radius it is on the far side


def far_side(seed: int, spec: str, agent: str, cache: str | None, with_set: bool = False) -> dict:
    from covering.cache import DiscoveryCache
    from covering.options import segment_starts
    from covering.point_discovery import discover_point_options, option_data

    config = fall_run(spec, agent, seed).config
    started = time.perf_counter()
    found = discover_point_options(
        2 if with_set else 1, "fall", discovery=config.discovery, eigen=config.eigen,
        ddpg=config.ddpg, seed=seed, observe_block=True,
        cache=None if cache is None else DiscoveryCache(cache))
    discovery = config.discovery
    data = option_data("fall", (found[0].option,), discovery, np.random.default_rng([seed, 7, 1]),
                       seed=seed, index=1, observe_block=True)
    starts = segment_starts(data)
    ends = np.append(starts[1:], data.size)
    episodes = list(zip(starts, ends, strict=True))
    y, z = data.next_obs[:, 1], data.next_obs[:, BLOCK_Z]
    in_set = {}
    if with_set:
        ends_in = found[1].option.termination(data.obs)
        far = data.obs[:, 1] > FAR_SIDE
        f_s = found[1].eigenfunction(data.obs)   # oriented: the set is its low end
        percentile = 100.0 * np.argsort(np.argsort(f_s)) / len(f_s)
        in_set = {"k2": found[1].option.k, "set_share": float(ends_in.mean()),
                  "set_far_side": float(far[ends_in].mean()),
                  "set_over_chasm": float(robot_in_chasm(data.obs)[ends_in].mean()),
                  "far_side_in_set": float(ends_in[far].mean()) if far.any() else None,
                  "far_side_f_percentile": float(np.median(percentile[far])) if far.any()
                  else None, "ends": candidate_ends(f_s, data, found[1].option.k,
                                                    untrapped_states(data, discovery, seed))}
    return {**in_set, "seed": seed, "transitions": int(data.size), "episodes": len(starts),
            "block_dropped": int(sum((z[a:b] < DROPPED_BELOW).any() for a, b in episodes)),
            "far_side": int(sum((y[a:b] > FAR_SIDE).any() for a, b in episodes)),
            "goal": int(reached_goal(data.next_obs[ends - 1]).sum()),
            "far_side_share": float((y > FAR_SIDE).mean()), "k": discovery.k,
            "seconds": time.perf_counter() - started}


def candidate_ends(f_s: np.ndarray, data, k: float, outside: np.ndarray) -> dict:
    """Option 2's two candidate sets, the k-th percentile ends of f over all its data (as the
    orientation sees them; "low" is the end the option's set lies at), and the same over the
    states `outside` the data's traps alone (each end at the k-th percentile over them): per
    end, its far-side and over-the-chasm shares, the episodes that enter it and the mean
    first-entry step (`covering.options.first_entry_steps`, an episode that never enters
    counting its length: what orient "latest" compares, taking the later end)."""
    from covering.options import first_entry_steps

    far, chasm = data.obs[:, 1] > FAR_SIDE, robot_in_chasm(data.obs)
    ends = {}
    for name, values, kept in (("low", f_s, None), ("high", -f_s, None),
                               ("low, outside traps", f_s, outside),
                               ("high, outside traps", -f_s, outside)):
        inside = (values < np.percentile(values, k) if kept is None
                  else (values < np.percentile(values[kept], k)) & kept)
        entry = first_entry_steps(inside, data.continues)
        entered = np.add.reduceat(inside, np.flatnonzero(np.r_[True, ~data.continues[:-1]]))
        ends[name] = {"far_side": float(far[inside].mean()),
                      "over_chasm": float(chasm[inside].mean()),
                      "episodes_entering": int((entered > 0).sum()),
                      "mean_first_entry": float(np.mean(entry))}
    return ends


def untrapped_states(data, discovery, seed: int) -> np.ndarray:
    """Which of option 2's states lie outside its data's traps, found as the run finds them
    (`discovery_traps` from the first draw of (seed, 8, 1))."""
    from covering.options import trapped_states
    from covering.point_discovery import discovery_traps

    draw = np.random.default_rng([seed, 8, 1]).integers(2**31)
    trapped = discovery_traps(data, discovery, np.random.default_rng(draw))
    return ~trapped_states(trapped, data.continues)


def reached_goal(obs: np.ndarray) -> np.ndarray:
    """Which PointFall observations have the robot at the goal (episodes end there, and with
    `later_restart` traps also in a trap)."""
    from covering.envs.point.layouts import GOAL_RADIUS, LAYOUTS

    goal = np.asarray(LAYOUTS["fall"].goal)
    return np.linalg.norm(obs[:, :2] - goal, axis=1) <= GOAL_RADIUS


def share(value: float | None, scale: float = 1.0) -> str:
    """A share as a percentage, or '-' where there is nothing to share (no far side)."""
    return "-" if value is None else f"{value / scale:.1%}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--spec", default="point-offline")
    parser.add_argument("--agent", default="dco-3-bridge-h64-60k")
    parser.add_argument("--cache", help="a discovery cache (option 1 is read from it or added)")
    parser.add_argument("--set", action="store_true",
                        help="option 2's termination set too (read from --cache)")
    parser.add_argument("--out")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = [far_side(seed, args.spec, args.agent, args.cache, args.set) for seed in args.seeds]
    lines = ["| seed | transitions | block dropped (episodes) | far side | goal "
             "| far-side states | seconds |", "|---:|---:|---:|---:|---:|---:|---:|"]
    lines += [f"| {r['seed']} | {r['transitions']} | {r['block_dropped']} of {r['episodes']} | "
              f"{r['far_side']} | {r['goal']} | {r['far_side_share']:.2%} | {r['seconds']:.0f} |"
              for r in rows]
    if args.set:
        lines += ["", "| seed | option 2's k | its set's share of the states | of the set, "
                  "on the far side | of the set, over the chasm | of the far side, in the set "
                  "| far side's median percentile of f |", "|---:|---:|---:|---:|---:|---:|---:|"]
        lines += [f"| {r['seed']} | {r['k2']} | {r['set_share']:.2%} | {r['set_far_side']:.1%} | "
                  f"{r['set_over_chasm']:.1%} | {share(r['far_side_in_set'])} | "
                  f"{share(r['far_side_f_percentile'], 100)} |" for r in rows]
        lines += ["", "| seed | end of f | far side | over the chasm | episodes entering "
                  "| mean first entry |", "|---:|---|---:|---:|---:|---:|"]
        lines += [f"| {r['seed']} | {name} | "
                  f"{e['far_side']:.1%} | {e['over_chasm']:.1%} | {e['episodes_entering']} | "
                  f"{e['mean_first_entry']:.0f} |"
                  for r in rows for name, e in r["ends"].items()]
    report(args.out, args.json, rows, vars(args), "\n".join(lines))


if __name__ == "__main__":
    main()
