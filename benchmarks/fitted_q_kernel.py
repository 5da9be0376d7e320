"""Fitted Q-iteration's kernel against an earlier version of the module, side by side: the same
weights (bit for bit) and the time per iteration, on two real option datasets.

    git show 614cfa0:src/covering/learners/fitted_q.py > /tmp/fitted_q_two_pass.py
    python benchmarks/fitted_q_kernel.py --reference /tmp/fitted_q_two_pass.py \
        --cache runs/discovery-cache

The datasets are those `covering.discovery` builds for option 1 of seed 0 at k = 30 and option 3
of seed 1 at k = 10 (read from the discovery cache, or computed), with the goal reward and
gamma 0.99, 300 iterations at most. Each version runs twice; the second run is timed.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time

import numpy as np
import torch
from common import option_inputs  # benchmarks/ is on sys.path when a script runs

from covering.cache import DiscoveryCache
from covering.config import PinballDiscoveryConfig
from covering.discovery import (
    pinball_basis,
)
from covering.envs.pinball.config import load_config
from covering.learners import fitted_q

CASES = ((0, 0, 30.0), (1, 2, 10.0))   # (seed, option index, k)


def load_reference(path: str):
    spec = importlib.util.spec_from_file_location("fitted_q_reference", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["fitted_q_reference"] = module   # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def dataset(seed: int, index: int, k: float, cache):
    config = load_config("pinball_medium_gp1")
    data, f = option_inputs(seed, index, PinballDiscoveryConfig(k=k), cache=cache)
    terminal = f(data.next_obs) < np.percentile(f(data.obs), k)
    phi, next_phi = fitted_q.row_features(pinball_basis(config, 3), data)
    return phi, data.action, terminal.astype(float), next_phi, terminal


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", required=True, help="an earlier fitted_q.py")
    parser.add_argument("--cache", default=None)
    args = parser.parse_args()
    torch.set_num_threads(1)
    reference = load_reference(args.reference)
    cache = None if args.cache is None else DiscoveryCache(args.cache)
    print("| seed | option | k | iterations | same weights | ms/iteration, reference | "
          "ms/iteration, this | speed-up |")
    print("|---:|---:|---:|---:|---|---:|---:|---:|")
    for seed, index, k in CASES:
        arrays = dataset(seed, index, k, cache)
        results = {}
        for name, module in (("reference", reference), ("this", fitted_q)):
            for _ in range(2):
                started = time.perf_counter()
                result = module.fitted_q_iteration(*arrays, 5, gamma=0.99, ridge=1e-3,
                                                   bounds=(0.0, 1.0), max_iterations=300)
                results[name] = (result, 1000 * (time.perf_counter() - started)
                                 / result.iterations)
        (old, old_ms), (new, new_ms) = results["reference"], results["this"]
        same = np.array_equal(old.weights, new.weights) and old.iterations == new.iterations
        print(f"| {seed} | {index + 1} | {k:g} | {new.iterations} | {same} | {old_ms:.1f} | "
              f"{new_ms:.1f} | {old_ms / new_ms:.2f} |", flush=True)


if __name__ == "__main__":
    main()
