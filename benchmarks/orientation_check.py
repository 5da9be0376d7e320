"""Why `farthest-primitive` picks the same end of f as `away`: where the start lies in f, and
when walks over primitives alone from the start enter each candidate set.

    python benchmarks/orientation_check.py --seeds 1 3 --option 3 --k 30 \
        --cache runs/discovery-cache
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
from common import option_inputs  # benchmarks/ is on sys.path when a script runs

from covering.cache import DiscoveryCache
from covering.config import EigenConfig, PinballDiscoveryConfig, QConfig
from covering.discovery import (
    sample_pinball,
)
from covering.envs.pinball.config import load_config
from covering.options import first_entry_steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 3])
    parser.add_argument("--option", type=int, default=3, help="1-based index of the option")
    parser.add_argument("--k", type=float, default=30.0)
    parser.add_argument("--cache", default=None)
    args = parser.parse_args()
    torch.set_num_threads(1)
    config, eigen, q = load_config("pinball_medium_gp1"), EigenConfig(eta=1.0), QConfig()
    discovery = PinballDiscoveryConfig(k=args.k)
    cache = None if args.cache is None else DiscoveryCache(args.cache)
    index = args.option - 1
    for seed in args.seeds:
        data, f = option_inputs(seed, index, discovery, cache=cache, eigen=eigen, q=q)
        walks, _ = sample_pinball(config, (), discovery.trajectories,
                                  discovery.trajectory_length, np.random.default_rng([seed, 7, 0]))
        f_data, f_walks = f(data.obs), f(walks.obs)
        start = (f_data < f(config.start_state[None])[0]).mean() * 100
        low = np.median(first_entry_steps(f_walks < np.percentile(f_data, args.k),
                                          walks.continues))
        high = np.median(first_entry_steps(-f_walks < np.percentile(-f_data, args.k),
                                           walks.continues))
        print(f"seed {seed} option {args.option}: the start is at percentile {start:.0f} of f "
              f"(sign as trained); walks over primitives enter the low-end set after {low:.0f} "
              f"steps, the high-end set after {high:.0f} (medians)", flush=True)


if __name__ == "__main__":
    main()
