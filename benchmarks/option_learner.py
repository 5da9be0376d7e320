"""Which option policy learner, on which reward, reaches its termination set in Pinball?

For each seed, the first option's data and f are made exactly as `covering.discovery` makes
them (100 random trajectories of 1000 steps from the start, GDO, oriented away; read from the
discovery cache when a sweep already made them). For each k and each learner the option is
built, then run 20 times from the start with 5% random actions for up to 1000 steps (no duration
cap, so the lengths measured are the options' own). Prints a table and writes JSON:

    python benchmarks/option_learner.py --seeds 0 1 2 3 4 --cache runs/discovery-cache \
        --json docs/results/option_learner.json

Learners (name: learner, reward, gamma):
    fitted-q-goal-0.99     fitted Q-iteration, +1 on entering the set, 0.99 (the default)
    fitted-q-pseudo-0.9    fitted Q-iteration, f(s) - f(s') (Algorithm 1 line 6), 0.9
    fitted-q-pseudo-0.99   fitted Q-iteration, f(s) - f(s'), 0.99
    sgd-pseudo-0.9         10 passes of one-step Q-learning, f(s) - f(s'), 0.9 (until now)
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import time

import numpy as np
import torch

from covering.cache import DiscoveryCache
from covering.config import EigenConfig, PinballDiscoveryConfig, QConfig
from covering.discovery import (
    eigenfunction_parts,
    option_learner,
    pinball_basis,
    sample_and_learn_f,
)
from covering.envs.pinball.config import load_config
from covering.io import atomic_write_json
from covering.option_diagnostics import reach_trials
from covering.options import build_option

LEARNERS = {
    "fitted-q-goal-0.99": dict(option_learner="fitted-q", option_reward="goal", option_gamma=0.99),
    "fitted-q-pseudo-0.9": dict(option_learner="fitted-q", option_reward="pseudo",
                                option_gamma=0.9),
    "fitted-q-pseudo-0.99": dict(option_learner="fitted-q", option_reward="pseudo",
                                 option_gamma=0.99),
    "sgd-pseudo-0.9": dict(option_learner="sgd", option_reward="pseudo", option_gamma=0.9),
    "cells-goal-0.99": dict(option_learner="cells", option_reward="goal", option_gamma=0.99),
}


def measure(seeds, ks, learners, cache_dir, tries: int = 20, limit: int = 1000) -> list[dict]:
    config = load_config("pinball_medium_gp1")
    eigen, q = EigenConfig(eta=1.0), QConfig()
    base = PinballDiscoveryConfig()
    basis = pinball_basis(config, q.order)
    cache = None if cache_dir is None else DiscoveryCache(cache_dir)
    rows = []
    for seed in seeds:
        data, f = sample_and_learn_f(config, (), base, eigen, seed, 0, cache=cache,
                                     f_parts=eigenfunction_parts(config, base, eigen, seed, 0,
                                                                 None))
        for k in ks:
            for name in learners:
                discovery = dataclasses.replace(base, k=k, max_option_steps=0, **LEARNERS[name])
                started = time.perf_counter()
                option, _ = build_option(data, f, k, option_learner(basis, discovery, q),
                                         start_obs=config.start_state[None],
                                         rng=np.random.default_rng([seed, 8, 0]),
                                         reward=discovery.option_reward)
                seconds = time.perf_counter() - started
                trials = reach_trials(config, option, np.random.default_rng([seed, 17]),
                                      tries=tries, max_steps=limit)
                info = getattr(option.policy, "info", None) or {}
                rows.append({"seed": seed, "k": k, "learner": name, "seconds": seconds,
                             "reach_rate": float(trials.reached.mean()),
                             "reach_steps": trials.steps[trials.reached].tolist(),
                             "converged": info.get("converged"),
                             "iterations": info.get("iterations")})
                print(f"seed {seed} k {k:g} {name}: reach {rows[-1]['reach_rate']:.2f}, "
                      f"{seconds:.1f} s", flush=True)
    return rows


def table(rows: list[dict]) -> str:
    lines = ["| learner | k | reach rate per seed | mean | median steps (reached) | "
             "p90 steps | train s (max) |", "|---|---:|---|---:|---:|---:|---:|"]
    keys = sorted({(r["learner"], r["k"]) for r in rows}, key=lambda x: (x[0], x[1]))
    for name, k in keys:
        group = [r for r in rows if r["learner"] == name and r["k"] == k]
        steps = np.concatenate([r["reach_steps"] for r in group] or [[]])
        rates = " / ".join(f"{r['reach_rate']:.2f}" for r in group)
        median = f"{np.median(steps):.0f}" if steps.size else "-"
        p90 = f"{np.percentile(steps, 90):.0f}" if steps.size else "-"
        lines.append(f"| {name} | {k:g} | {rates} | "
                     f"{np.mean([r['reach_rate'] for r in group]):.2f} | {median} | {p90} | "
                     f"{max(r['seconds'] for r in group):.1f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--k", type=float, nargs="+", default=[5.0, 10.0, 30.0])
    parser.add_argument("--learners", nargs="+", default=list(LEARNERS), choices=list(LEARNERS))
    parser.add_argument("--cache", default=None, help="a discovery cache to read f from")
    parser.add_argument("--json", default=None, help="write the measurements here")
    args = parser.parse_args()
    torch.set_num_threads(1)
    started = time.perf_counter()
    rows = measure(args.seeds, args.k, args.learners, args.cache)
    print()
    print(table(rows))
    if args.json:
        atomic_write_json(args.json, {
            "command": "python benchmarks/option_learner.py " + " ".join(
                f"--{k} {' '.join(map(str, v)) if isinstance(v, list) else v}"
                for k, v in vars(args).items() if v is not None and k != "json"),
            "machine": f"{platform.machine()} {platform.processor() or ''} "
                       f"{torch.get_num_threads()} torch thread".strip(),
            "date": time.strftime("%Y-%m-%d"), "seconds": time.perf_counter() - started,
            "rows": rows})


if __name__ == "__main__":
    main()
