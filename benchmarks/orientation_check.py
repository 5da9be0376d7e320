"""Why `farthest-primitive` picks the same end of f as `away`: where the start lies in f, and
when walks over primitives alone from the start enter each candidate set.

    python benchmarks/orientation_check.py --seeds 1 3 --option 3 --k 30 \
        --cache runs/discovery-cache
"""

from __future__ import annotations

import argparse

import numpy as np
from common import (  # benchmarks/ is on sys.path when a script runs
    add_option_arguments,
    option_inputs,
    option_setup,
)

from covering.discovery import (
    sample_pinball,
)
from covering.options import candidate_entry_steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 3])
    add_option_arguments(parser, k=30.0)
    args = parser.parse_args()
    config, eigen, q, discovery, cache = option_setup(args)
    index = args.option - 1
    for seed in args.seeds:
        data, f = option_inputs(seed, index, discovery, cache=cache, eigen=eigen, q=q)
        walks, _ = sample_pinball(config, (), discovery.trajectories,
                                  discovery.trajectory_length, np.random.default_rng([seed, 7, 0]))
        f_data = f(data.obs)
        start = (f_data < f(config.start_state[None])[0]).mean() * 100
        low, high = candidate_entry_steps(f_data, data.continues, args.k,
                                          (f(walks.obs), walks.continues))
        print(f"seed {seed} option {args.option}: the start is at percentile {start:.0f} of f "
              f"(sign as trained); walks over primitives enter the low-end set after {low:.0f} "
              f"steps, the high-end set after {high:.0f} (medians)", flush=True)


if __name__ == "__main__":
    main()
