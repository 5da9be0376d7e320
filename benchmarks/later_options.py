"""Why a later option at a small k misses its set: does a smaller ridge or a richer basis help?

Rebuilds option INDEX of one seed at percentile K on the data discovery samples for it (the
earlier options and the f are read from the discovery cache, or computed), with fitted
Q-iteration on the goal reward in three variants: the default (Fourier order 3, ridge 1e-3),
ridge 1e-5, and Fourier order 4 (625 features). Each option then runs greedily, with its
200-step cap, from 100 states of its own initiation set drawn from the data (a stand-in for
where the agent calls it) and from the start. Prints one line per variant:

    python benchmarks/later_options.py --seed 1 --option 3 --k 10 --cache runs/discovery-cache
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
import torch

from covering.cache import DiscoveryCache, option_key
from covering.config import EigenConfig, PinballDiscoveryConfig, QConfig
from covering.discovery import (
    discover_pinball_options,
    eigenfunction_parts,
    option_learner,
    option_parts,
    pinball_basis,
    sample_and_learn_f,
)
from covering.envs.pinball.config import load_config
from covering.option_diagnostics import reach_trials
from covering.options import build_option

VARIANTS = {"default (order 3, ridge 1e-3)": (3, 1e-3), "ridge 1e-5": (3, 1e-5),
            "order 4": (4, 1e-3)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--option", type=int, default=3, help="1-based index of the option")
    parser.add_argument("--k", type=float, default=10.0)
    parser.add_argument("--cache", default=None)
    args = parser.parse_args()
    torch.set_num_threads(1)
    config, eigen, q = load_config("pinball_medium_gp1"), EigenConfig(eta=1.0), QConfig()
    discovery = PinballDiscoveryConfig(k=args.k)
    cache = None if args.cache is None else DiscoveryCache(args.cache)
    index = args.option - 1
    found = discover_pinball_options(index, discovery=discovery, eigen=eigen, q=q,
                                     seed=args.seed, cache=cache)
    previous = None
    for i in range(index):
        previous = option_key(option_parts(config, discovery, eigen, q, args.seed, i, previous))
    data, f = sample_and_learn_f(config, tuple(d.option for d in found), discovery, eigen,
                                 args.seed, index, cache=cache,
                                 f_parts=eigenfunction_parts(config, discovery, eigen, args.seed,
                                                             index, previous))
    for name, (order, ridge) in VARIANTS.items():
        rng = np.random.default_rng(0)
        learner = option_learner(pinball_basis(config, order),
                                 dataclasses.replace(discovery, ridge=ridge), q)
        started = time.perf_counter()
        option, _ = build_option(data, f, args.k, learner, start_obs=config.start_state[None],
                                 reward="goal", max_steps=discovery.option_cap, rng=rng)
        seconds = time.perf_counter() - started
        inside = data.obs[option.initiation(data.obs)]
        starts = inside[rng.choice(len(inside), 100, replace=False)]
        reached = [reach_trials(config, option, rng, epsilon=0.0, starts=s).reached.mean()
                   for s in (starts, config.start_state[None])]
        print(f"seed {args.seed} option {args.option} k {args.k:g} {name}: fit {option.policy.info}"
              f" in {seconds:.1f} s; reaches its set from 100 initiation states "
              f"{reached[0]:.2f}, from the start {reached[1]:.0f}", flush=True)


if __name__ == "__main__":
    main()
