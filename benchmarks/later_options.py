"""Why a later option at a small k misses its set: does a smaller ridge or a richer basis help?

Rebuilds option INDEX of one seed at percentile K on the data discovery samples for it (the
earlier options and the f are read from the discovery cache, or computed), with fitted
Q-iteration on the goal reward in three variants: the default (Fourier order 3, ridge 1e-3),
ridge 1e-5, Fourier order 4 (625 features), discounts 0.95 and 0.9; with offline double DQN on
the same reward (a nonlinear value; `DQN` below); and with aggregated Q-iteration over grids of
cells (`CELLS`), whose values do not generalise across walls. Each option then runs greedily,
with its 200-step cap (and with 1000 steps), from 100 states of its own initiation set drawn
from the data (a stand-in for where the agent calls it; the same 100 for every variant) and
from the start. Prints one line per variant, and with --explain where the set lies, whether the
behaviour's own trajectories reach it from those starts, and the learned values there:

    python benchmarks/later_options.py --seed 1 --option 3 --k 10 --cache runs/discovery-cache \
        [--variants default dqn] [--explain] [--f-inputs position]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
from common import (  # benchmarks/ is on sys.path when a script runs
    add_option_arguments,
    option_inputs,
    option_setup,
)

from covering.config import DQNConfig, PinballDiscoveryConfig, QConfig
from covering.discovery import (
    option_learner,
    pinball_basis,
)
from covering.envs.pinball.env import observation_space
from covering.envs.pinball.physics import N_ACTIONS
from covering.learners.aggregated_q import AggregatedQPolicyLearner, CellGreedyPolicy, GridCells
from covering.learners.dqn import DQNPolicyLearner, NetworkGreedyPolicy
from covering.option_diagnostics import reach_trials
from covering.options import build_option

FITTED_Q = {"default": (3, 1e-3, 0.99), "ridge-1e-5": (3, 1e-5, 0.99), "order-4": (4, 1e-3, 0.99),
            "gamma-0.95": (3, 1e-3, 0.95), "gamma-0.9": (3, 1e-3, 0.9)}
# A small net with a fast target, so that value crosses a route of a hundred steps within the
# budget: the paper's high-level settings (2 x 400, batch norm, Adam 1e-4, tau 0.001) move
# the target 20 times in 20,000 updates.
DQN = DQNConfig(hidden=(128, 128), batch_norm=False, lr=1e-3, batch_size=256, tau=0.01,
                gamma=0.99, train_steps=30000)


# cells of (x, y, xdot, ydot) for aggregated Q-iteration
CELLS = {"cells-20x20x3x3": (20, 20, 3, 3), "cells-30x30x3x3": (30, 30, 3, 3),
         "cells-20x20": (20, 20, 1, 1)}


def learner_for(name: str, config, discovery: PinballDiscoveryConfig, q: QConfig):
    space = observation_space(config)
    if name in CELLS:
        return AggregatedQPolicyLearner(GridCells(tuple(space.low), tuple(space.high),
                                                  CELLS[name]), N_ACTIONS,
                                        gamma=discovery.option_gamma, bounds=(0.0, 1.0))
    if name == "dqn":
        return DQNPolicyLearner(N_ACTIONS, tuple(space.low), tuple(space.high), DQN,
                                bounds=(0.0, 1.0))
    order, ridge, gamma = FITTED_Q[name]
    return option_learner(pinball_basis(config, order),
                          dataclasses.replace(discovery, ridge=ridge, option_gamma=gamma), q)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    add_option_arguments(parser, k=10.0)
    parser.add_argument("--variants", nargs="+", default=["default", "ridge-1e-5", "order-4"],
                        choices=[*FITTED_Q, *CELLS, "dqn"])
    parser.add_argument("--explain", action="store_true",
                        help="also print where the set lies and what the values say")
    args = parser.parse_args()
    config, eigen, q, discovery, cache = option_setup(args)
    index = args.option - 1
    data, f = option_inputs(args.seed, index, discovery, cache=cache, eigen=eigen, q=q)
    starts = None
    for name in args.variants:
        rng = np.random.default_rng(0)
        learner = learner_for(name, config, discovery, q)
        started = time.perf_counter()
        option, _ = build_option(data, f, args.k, learner, start_obs=config.start_state[None],
                                 reward="goal", max_steps=discovery.option_cap, rng=rng)
        seconds = time.perf_counter() - started
        if starts is None:   # every variant has the same f and set: one draw serves them all
            inside = data.obs[option.initiation(data.obs)]
            starts = inside[np.random.default_rng(1).choice(len(inside), 100, replace=False)]
        trials = [reach_trials(config, option, np.random.default_rng(2), epsilon=0.0,
                               starts=s, max_steps=cap)
                  for s, cap in ((starts, None), (config.start_state[None], None),
                                 (starts, 1000))]
        print(f"seed {args.seed} option {args.option} k {args.k:g} {name}: fit {option.policy.info}"
              f" in {seconds:.1f} s; reaches its set from 100 initiation states "
              f"{trials[0].reached.mean():.2f} (within 1000 steps: {trials[2].reached.mean():.2f}),"
              f" from the start {trials[1].reached.mean():.0f}", flush=True)
        if args.explain:
            explain(data, option, starts, trials[0].reached, discovery.option_cap)


def explain(data, option, starts: np.ndarray, reached: np.ndarray, cap: int) -> None:
    """Where the set lies, whether the behaviour itself gets there from the starts, and what
    the learned values say at the starts the option reaches from and fails from."""
    in_set, next_in_set = option.termination(data.obs), option.termination(data.next_obs)
    speed = np.linalg.norm(data.obs[:, 2:], axis=1)
    centre = data.obs[in_set, :2].mean(axis=0)
    hit = behaviour_hit_steps(next_in_set, data.continues)
    rows = [np.flatnonzero((data.obs == s).all(axis=1))[0] for s in starts]
    values = greedy_values(option.policy, starts)
    distance = np.linalg.norm(starts[:, :2] - centre, axis=1)
    entries = int((~in_set & next_in_set).sum())
    print(f"  set: {in_set.mean():.2f} of the data, entered {entries} times, centre "
          f"({centre[0]:.2f}, {centre[1]:.2f}), median speed {np.median(speed[in_set]):.2f} "
          f"(all data {np.median(speed):.2f})")
    print(f"  the behaviour's own trajectory enters it within {cap} steps from "
          f"{(hit[rows] <= cap).mean():.2f} of the starts")
    for label, mask in (("reaches", reached), ("fails", ~reached)):
        if mask.any():
            print(f"  starts it {label} from ({int(mask.sum())}): distance to the set's centre "
                  f"{distance[mask].mean():.2f}, max value {values[mask].mean():.3f}")


def behaviour_hit_steps(next_in_set: np.ndarray, continues: np.ndarray) -> np.ndarray:
    """Per row, the steps until its trajectory's next state lies in the set (a large number
    where it never does before the segment ends)."""
    never = np.iinfo(np.int64).max // 2
    steps = np.full(len(next_in_set), never)
    ahead = never
    for i in range(len(next_in_set) - 1, -1, -1):
        if not continues[i]:
            ahead = never
        ahead = 1 if next_in_set[i] else min(ahead + 1, never)
        steps[i] = ahead
    return steps


def greedy_values(policy, obs: np.ndarray) -> np.ndarray:
    """max_a Q(s, a) of a learned option policy."""
    if isinstance(policy, CellGreedyPolicy):
        return policy.q[policy.cells(obs)].max(axis=1)
    if isinstance(policy, NetworkGreedyPolicy):
        return policy.dqn.values(obs).max(axis=1)
    return policy.q.values(policy.q.basis(obs)).max(axis=1)

if __name__ == "__main__":
    main()
