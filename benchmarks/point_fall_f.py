"""What f finds in PointFall, and what Algorithm 1's termination set holds.

For each seed: the first option's discovery data exactly as `discover_point_options` samples
it (200 episodes of 2000 uniformly random steps from the start, generator [seed, 7, 0]), f
learned with the point task's settings (GDO, eta 1, the observation without time), oriented
away from the start, and the set below its k-th percentile. Printed per seed: how many states
(and episodes) have the block dropped into the chasm, f there and elsewhere, the threshold,
and what the set is made of.

With --fit, also the fix the first table points to, tried on option 1: the set cut at the
largest gap in f within its lowest k% (in PointFall, the states after the block dropped), the
DDPG option policy fitted to it as a dco run fits it, and 20 runs from the start.

    python benchmarks/point_fall_f.py --seeds 0 1 [--k 10] [--fit] [--episodes N] [--json]
                                      [--out FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from common import report  # noqa: E402

from covering.config import PointRunConfig  # noqa: E402
from covering.eigenfunction import train_eigenfunction  # noqa: E402
from covering.envs.point.layouts import LAYOUTS  # noqa: E402
from covering.options import needs_flip, percentile_threshold, segment_starts  # noqa: E402
from covering.point_discovery import f_columns, sample_point  # noqa: E402

BLOCK_Z = 9          # the block's height in PointFall's observation with the block
DROPPED_BELOW = 2.0  # resting on the platform its centre is at 3, dropped at 1


def gap_percentile(values: np.ndarray, k: float) -> float:
    """The percentile (0-100) of the largest gap between consecutive sorted values of f
    within its lowest k%: a set cut there holds the states below the gap."""
    lowest = np.sort(values)[: max(2, int(len(values) * k / 100))]
    below = int(np.argmax(np.diff(lowest))) + 1
    return 100.0 * (below + 0.5) / len(values)


def fit_gap_option(data, f, k: float, seed: int, config) -> dict:
    """Option 1 with its set cut at f's largest gap, its DDPG policy, 20 runs from the start."""
    from covering.options import build_option
    from covering.point_discovery import option_learner, point_reach_trials

    values = f(data.obs)
    starts = data.obs[segment_starts(data)]
    oriented = -values if needs_flip(values, f(starts)) else values
    k_gap = gap_percentile(oriented, k)
    option, _ = build_option(data, f, k_gap, option_learner(data, config.discovery, config.ddpg),
                             orient=config.discovery.orient, start_obs=starts,
                             rng=np.random.default_rng([seed, 8, 0]),
                             reward=config.discovery.option_reward,
                             max_steps=config.discovery.max_option_steps or None)
    trials = point_reach_trials("fall", option, np.random.default_rng([seed, 13, 0]),
                                observe_block=True)
    return {"gap_k": k_gap, "gap_set_share": float(option.termination(data.obs).mean()),
            "gap_reach_rate": float(trials.reached.mean()),
            "gap_fell_or_stuck_median_steps": float(np.median(trials.steps))}


def one_seed(seed: int, k: float, fit: bool = False, episodes: int | None = None) -> dict:
    config = PointRunConfig(task="fall")
    if episodes is not None:
        config = dataclasses.replace(config, discovery=dataclasses.replace(
            config.discovery, episodes=episodes))
    discovery = config.discovery
    rng = np.random.default_rng([seed, 7, 0])
    data = sample_point("fall", discovery.episodes, discovery.steps, rng, observe_block=True)
    f, _ = train_eigenfunction(data, config.eigen, seed=int(rng.integers(2**31)),
                               columns=f_columns(discovery.f_inputs, data.obs.shape[1]))
    values = f(data.obs)
    if needs_flip(values, f(data.obs[segment_starts(data)])):
        values = -values
    threshold = percentile_threshold(values, k)
    in_set = values < threshold
    dropped = data.obs[:, BLOCK_Z] < DROPPED_BELOW
    layout = LAYOUTS["fall"]
    in_chasm = np.array([layout.rows[i][j] == "C" for i, j in layout.cell_of(data.obs[:, :2])])
    episode = np.cumsum(np.r_[True, ~data.continues[:-1]])
    fitted = fit_gap_option(data, f, k, seed, config) if fit else {}
    return {**fitted, "states": int(data.size), "dropped_states": int(dropped.sum()),
            "dropped_episodes": len(set(episode[dropped].tolist())),
            "f_dropped_median": float(np.median(values[dropped])) if dropped.any() else None,
            "f_elsewhere_median": float(np.median(values[~dropped])),
            "threshold": float(threshold), "set_share": float(in_set.mean()),
            "set_dropped_share": float(dropped[in_set].mean()) if in_set.any() else None,
            "set_in_chasm_share": float(in_chasm[in_set].mean()) if in_set.any() else None,
            "starts_in_set": float(np.mean(values[segment_starts(data)] < threshold))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--k", type=float, default=10.0)
    parser.add_argument("--fit", action="store_true", help="also fit option 1 on the gap set")
    parser.add_argument("--episodes", type=int, default=None,
                        help="discovery episodes (default: the point task's, 200)")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    results = {str(seed): one_seed(seed, args.k, args.fit, args.episodes) for seed in args.seeds}
    lines = ["| seed | block dropped: states (episodes) | f there | f elsewhere | threshold | "
             "set share | of it, block dropped | of it, robot in the chasm | starts in the set |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for seed, r in results.items():
        def fmt(x, spec=".3g"):
            return "-" if x is None else format(x, spec)
        lines.append(f"| {seed} | {r['dropped_states']} ({r['dropped_episodes']}) | "
                     f"{fmt(r['f_dropped_median'])} | {fmt(r['f_elsewhere_median'])} | "
                     f"{fmt(r['threshold'])} | {r['set_share']:.3f} | "
                     f"{fmt(r['set_dropped_share'], '.3f')} | "
                     f"{fmt(r['set_in_chasm_share'], '.3f')} | {r['starts_in_set']:.2f} |")
    if args.fit:
        lines += ["", "| seed | gap set: percentile | share of states | 20 runs from the start: "
                  "reached | median steps of a run |", "|---|---:|---:|---:|---:|"]
        lines += [f"| {seed} | {r['gap_k']:.3f} | {r['gap_set_share']:.4f} | "
                  f"{r['gap_reach_rate']:.2f} | {r['gap_fell_or_stuck_median_steps']:.0f} |"
                  for seed, r in results.items()]
    report(args.out, args.json, results, {"k": args.k, "seeds": args.seeds, "fit": args.fit,
                                          "episodes": args.episodes or 200},
           "\n".join(lines))


if __name__ == "__main__":
    main()
