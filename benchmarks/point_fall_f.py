"""What f finds in PointFall, and what Algorithm 1's termination set holds.

For each seed: the first option's discovery data exactly as `discover_point_options` samples
it (200 episodes of 2000 uniformly random steps from the start, generator [seed, 7, 0]), f
learned with the point task's settings (GDO, eta 1, the observation without time), oriented
away from the start, and the set below its k-th percentile. Printed per seed: how many states
(and episodes) have the block dropped into the chasm, f there and elsewhere, the threshold,
and what the set is made of.

With --fit, also the fix the first table points to, tried on option 1: a set that holds the
states after the block dropped instead of Algorithm 1's lowest k%, the DDPG option policy
fitted to it as a dco run fits it, and 20 runs from the start. `--cut gap` cuts at the
largest gap in f within its lowest k% (right while f is an indicator); `--cut sd` keeps the
states more than 3 standard deviations of f below its mean (f's tail, which holds the dropped
states also when f is graded). `--variants` fits once per DDPG setting given as tau:updates.

    python benchmarks/point_fall_f.py --seeds 0 1 [--k 10] [--fit] [--cut gap|sd]
                                      [--variants TAU:UPDATES ...] [--episodes N] [--save DIR]
                                      [--success-share S]
                                      [--json]
                                      [--out FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from common import add_option_ddpg_args, parse_ddpg_variant, report  # noqa: E402

from covering.config import PointRunConfig  # noqa: E402
from covering.eigenfunction import train_eigenfunction  # noqa: E402
from covering.envs.point.layouts import LAYOUTS  # noqa: E402
from covering.options import needs_flip, percentile_threshold, segment_starts  # noqa: E402
from covering.point_discovery import f_columns, sample_point  # noqa: E402

BLOCK_Z = 9          # the block's height in PointFall's observation with the block
DROPPED_BELOW = 2.0  # resting on the platform its centre is at 3, dropped at 1


def robot_in_chasm(obs: np.ndarray) -> np.ndarray:
    """Which PointFall observations have the robot over a chasm cell (fallen in, or on the
    bridge the dropped block makes)."""
    layout = LAYOUTS["fall"]
    return np.array([layout.rows[i][j] == "C" for i, j in layout.cell_of(obs[:, :2])], bool)


def gap_percentile(values: np.ndarray, k: float) -> float:
    """The percentile (0-100) of the largest gap between consecutive sorted values of f
    within its lowest k%: a set cut there holds the states below the gap."""
    lowest = np.sort(values)[: max(2, int(len(values) * k / 100))]
    below = int(np.argmax(np.diff(lowest))) + 1
    return 100.0 * (below + 0.5) / len(values)


def tail_percentile(values: np.ndarray, sds: float = 3.0) -> float:
    """The percentile (0-100) of the states more than `sds` standard deviations of f below
    its mean."""
    return 100.0 * float(np.mean(values < values.mean() - sds * values.std()))


CUTS = {"gap": gap_percentile, "sd": lambda values, k: tail_percentile(values),
        "k": lambda values, k: k}   # Algorithm 1's own: the k-th percentile


def fit_cut_option(data, f, oriented: np.ndarray, k: float, seed: int, config, cut: str,
                   dropped: np.ndarray, tau: float, train_steps: int,
                   save: str | None = None, success_share: float = 0.0,
                   return_bound: bool = False, bc_alpha: float = 0.0) -> dict:
    """Option 1 with its set cut by `cut` on f's `oriented` values over `data`, its DDPG
    policy, 20 runs from the start: how many arrive, and of those how many with the block
    dropped into the chasm (the bridge built) and how many with the robot fallen in. With
    `save`, the option is written there (`covering.saved_options`)."""
    from covering.options import DiscoveredOption, build_option
    from covering.point_discovery import (
        option_learner,
        point_env_name,
        point_policy_record,
        point_reach_trials,
    )

    ddpg = dataclasses.replace(config.ddpg, tau=tau, train_steps=train_steps,
                               success_share=success_share, return_bound=return_bound,
                               bc_alpha=bc_alpha)
    starts = data.obs[segment_starts(data)]
    k_cut = CUTS[cut](oriented, k)
    option, _ = build_option(data, f, k_cut, option_learner(data, config.discovery, ddpg),
                             orient=config.discovery.orient, start_obs=starts,
                             rng=np.random.default_rng([seed, 8, 0]),
                             reward=config.discovery.option_reward,
                             max_steps=config.discovery.max_option_steps or None)
    if save is not None:
        from covering.saved_options import save_options

        save_options(save, [DiscoveredOption(option, f, data.size, 0.0)],
                     env=point_env_name("fall", True), basis=None,
                     policy=point_policy_record(config.discovery, ddpg),
                     extra={"cut": cut, "seed": seed, "episodes": config.discovery.episodes})
    in_set = option.termination(data.obs)
    trials = point_reach_trials("fall", option, np.random.default_rng([seed, 13, 0]),
                                observe_block=True)
    bridge = trials.final_obs[:, BLOCK_Z] < DROPPED_BELOW
    return {"cut": cut, "tau": tau, "train_steps": train_steps, "cut_k": k_cut,
            "success_share": success_share, "return_bound": return_bound,
            "bc_alpha": bc_alpha,
            "favoured_share": (option.policy.info or {}).get("favoured_share"),
            "cut_set_share": float(in_set.mean()),
            "cut_set_dropped_share": float(dropped[in_set].mean()) if in_set.any() else None,
            "dropped_in_cut_set": float(in_set[dropped].mean()) if dropped.any() else None,
            "cut_reach_rate": float(trials.reached.mean()),
            "cut_median_steps": float(np.median(trials.steps)),
            "arrivals_block_dropped": int((trials.reached & bridge).sum()),
            "arrivals_fell": int((trials.reached & trials.fell).sum()),
            "runs_fell": int(trials.fell.sum()),
            "arrival_xy": trials.final_obs[trials.reached, :2].round(2).tolist()}


def one_seed(seed: int, k: float, fit: bool = False, episodes: int | None = None,
             cut: str = "gap", variants: tuple = ((0.001, 20000),),
             save: str | None = None, success_share: float = 0.0,
             return_bound: bool = False, action_repeat: int = 1,
             bc_alpha: float = 0.0) -> dict:
    config = PointRunConfig(task="fall")
    config = dataclasses.replace(config, discovery=dataclasses.replace(
        config.discovery, episodes=episodes or config.discovery.episodes,
        action_repeat=action_repeat))
    discovery = config.discovery
    rng = np.random.default_rng([seed, 7, 0])
    data = sample_point("fall", discovery.episodes, discovery.steps, rng, observe_block=True,
                        action_repeat=discovery.action_repeat)
    f, _ = train_eigenfunction(data, config.eigen, seed=int(rng.integers(2**31)),
                               columns=f_columns(discovery.f_inputs, data.obs.shape[1]))
    values = f(data.obs)
    if needs_flip(values, f(data.obs[segment_starts(data)])):
        values = -values
    threshold = percentile_threshold(values, k)
    in_set = values < threshold
    dropped = data.obs[:, BLOCK_Z] < DROPPED_BELOW
    in_chasm = robot_in_chasm(data.obs)
    episode = np.cumsum(np.r_[True, ~data.continues[:-1]])
    fits = [fit_cut_option(data, f, values, k, seed, config, cut, dropped, tau, n,
                           save and f"{save}/seed{seed}-tau{tau}-updates{n}", success_share,
                           return_bound, bc_alpha)
            for tau, n in variants] if fit else []
    return {"fits": fits, "states": int(data.size), "dropped_states": int(dropped.sum()),
            "dropped_episodes": len(set(episode[dropped].tolist())),
            "f_dropped_median": float(np.median(values[dropped])) if dropped.any() else None,
            "f_elsewhere_median": float(np.median(values[~dropped])),
            "threshold": float(threshold), "set_share": float(in_set.mean()),
            "set_dropped_share": float(dropped[in_set].mean()) if in_set.any() else None,
            "set_in_chasm_share": float(in_chasm[in_set].mean()) if in_set.any() else None,
            "starts_in_set": float(np.mean(values[segment_starts(data)] < threshold))}


def fmt(x, spec=".3g") -> str:
    return "-" if x is None else format(x, spec)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--k", type=float, default=10.0)
    parser.add_argument("--fit", action="store_true",
                        help="also fit option 1 on the set --cut gives")
    parser.add_argument("--cut", choices=sorted(CUTS), default="gap",
                        help="the set rule --fit tries: f's largest gap in its lowest k%%, its "
                             "3-sd tail, or the k-th percentile itself (default: gap)")
    parser.add_argument("--variants", type=parse_ddpg_variant, nargs="+",
                        default=[(0.001, 20000)],
                        help="DDPG settings of the fits, tau:updates (default: the point "
                             "task's 0.001:20000)")
    parser.add_argument("--episodes", type=int, default=None,
                        help="discovery episodes (default: the point task's, 200)")
    add_option_ddpg_args(parser)
    parser.add_argument("--action-repeat", type=int, default=1,
                        help="steps the random behaviour holds each primitive action "
                             "(discovery.action_repeat; default 1, the point task's)")
    parser.add_argument("--bc-alpha", type=float, default=0.0,
                        help="TD3+BC's alpha for the option policies (ddpg.bc_alpha; default "
                             "0, plain DDPG, the point task's)")
    parser.add_argument("--save", default=None,
                        help="with --fit, write each fitted option under this directory")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    results = {str(seed): one_seed(seed, args.k, args.fit, args.episodes, args.cut,
                                   tuple(args.variants), args.save, args.success_share,
                                   args.return_bound, args.action_repeat, args.bc_alpha)
               for seed in args.seeds}
    lines = ["| seed | block dropped: states (episodes) | f there | f elsewhere | threshold | "
             "set share | of it, block dropped | of it, robot in the chasm | starts in the set |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for seed, r in results.items():
        lines.append(f"| {seed} | {r['dropped_states']} ({r['dropped_episodes']}) | "
                     f"{fmt(r['f_dropped_median'])} | {fmt(r['f_elsewhere_median'])} | "
                     f"{fmt(r['threshold'])} | {r['set_share']:.3f} | "
                     f"{fmt(r['set_dropped_share'], '.3f')} | "
                     f"{fmt(r['set_in_chasm_share'], '.3f')} | {r['starts_in_set']:.2f} |")
    if args.fit:
        lines += ["", "| seed | cut | DDPG tau | DDPG updates | set: percentile | "
                  "share of states | of it, block dropped | dropped states in it | "
                  "20 runs from the start: reached | median steps of a run | "
                  "arrived with the block dropped | arrived fallen | runs fallen |",
                  "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        lines += [f"| {seed} | {fit['cut']} | {fit['tau']} | {fit['train_steps']} | "
                  f"{fit['cut_k']:.3f} | "
                  f"{fit['cut_set_share']:.4f} | {fmt(fit['cut_set_dropped_share'], '.3f')} | "
                  f"{fmt(fit['dropped_in_cut_set'], '.3f')} | {fit['cut_reach_rate']:.2f} | "
                  f"{fit['cut_median_steps']:.0f} | {fit['arrivals_block_dropped']} | "
                  f"{fit['arrivals_fell']} | {fit['runs_fell']} |"
                  for seed, r in results.items() for fit in r["fits"]]
    report(args.out, args.json, results, {"k": args.k, "seeds": args.seeds, "fit": args.fit,
                                          "cut": args.cut, "variants": args.variants,
                                          "episodes": args.episodes or 200,
                                          "success_share": args.success_share,
                                          "return_bound": args.return_bound,
                                          "action_repeat": args.action_repeat,
                                          "bc_alpha": args.bc_alpha},
           "\n".join(lines))


if __name__ == "__main__":
    main()
