"""What the benchmarks share: recording results with the command, date and machine.

Sweeps over seeds go through the experiment runner (`covering sweep`), not through here."""

from __future__ import annotations

import datetime
import os
import platform
import sys


def write_results(path: str, **payload) -> None:
    """Write results as JSON with the command, date and machine that produced them."""
    from covering.io import atomic_write_json

    atomic_write_json(path, {
        "command": " ".join(["python", *sys.argv]), "date": datetime.date.today().isoformat(),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                    "python": platform.python_version()},
        **payload})


def report(out: str | None, as_json: bool, results: dict, meta: dict, table: str) -> None:
    """Print the table (or, with `as_json`, one JSON object of the results and their meta),
    and write all three to `out` where given."""
    import json

    if out:
        write_results(out, results=results, meta=meta, table=table)
    print(json.dumps({"results": results, "meta": meta}, indent=2) if as_json else table)


def parse_ddpg_variant(text: str) -> tuple[float, int]:
    """A DDPG setting on the command line: 'tau:updates', e.g. '0.005:20000'."""
    import argparse

    try:
        tau, updates = text.split(":")
        return float(tau), int(updates)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a DDPG variant is tau:updates, e.g. 0.005:20000, "
                                         f"got {text!r}") from None


def option_inputs(seed: int, index: int, discovery, *, cache=None, eigen=None, q=None,
                  config: str = "pinball_medium_gp1"):
    """The data and f that Pinball discovery builds for option `index` (0-based) of `seed`: the
    earlier options and the f are read from `cache` (a `DiscoveryCache`) where they are there,
    else computed, with the same result."""
    from covering.cache import option_key
    from covering.config import EigenConfig, QConfig
    from covering.discovery import (
        discover_pinball_options,
        eigenfunction_parts,
        option_parts,
        sample_and_learn_f,
    )
    from covering.envs.pinball.config import load_config

    config = load_config(config)
    eigen = EigenConfig(eta=1.0) if eigen is None else eigen
    q = QConfig() if q is None else q
    found = discover_pinball_options(index, config=config, discovery=discovery, eigen=eigen,
                                     q=q, seed=seed, cache=cache)
    previous = None
    for i in range(index):
        previous = option_key(option_parts(config, discovery, eigen, q, seed, i, previous))
    return sample_and_learn_f(config, tuple(d.option for d in found), discovery, eigen, seed,
                              index, cache=cache,
                              f_parts=eigenfunction_parts(config, discovery, eigen, seed, index,
                                                          previous))


def add_option_arguments(parser, k: float) -> None:
    """--option, --k, --cache and --f-inputs: which discovered option to rebuild, where the
    cache is, and what f is learned over."""
    parser.add_argument("--option", type=int, default=3, help="1-based index of the option")
    parser.add_argument("--k", type=float, default=k)
    parser.add_argument("--cache", default=None, help="a discovery cache to read from")
    parser.add_argument("--f-inputs", choices=("state", "position"), default="state",
                        help="what discovery learns f over (discovery.f_inputs)")


def option_setup(args):
    """One torch thread, and what `option_inputs` needs for `add_option_arguments`' choices:
    (Pinball config, eigen config, Q config, discovery config, cache or None)."""
    import torch

    from covering.cache import DiscoveryCache
    from covering.config import EigenConfig, PinballDiscoveryConfig, QConfig
    from covering.envs.pinball.config import load_config

    torch.set_num_threads(1)
    cache = None if args.cache is None else DiscoveryCache(args.cache)
    return (load_config("pinball_medium_gp1"), EigenConfig(eta=1.0), QConfig(),
            PinballDiscoveryConfig(k=args.k, f_inputs=args.f_inputs), cache)


def add_option_ddpg_args(parser) -> None:
    """The flags of the point benchmarks that change how an option's DDPG fits offline."""
    parser.add_argument("--success-share", type=float, default=0.0,
                        help="share of each DDPG minibatch from the transitions leading into "
                             "the set (default 0: uniform, the point task's)")
    parser.add_argument("--return-bound", action="store_true",
                        help="DDPG targets raised to the data's own return (ddpg.return_bound; "
                             "default off, the point task's)")


def per_call_ms(*calls, n: int, rounds: int = 5) -> list[float]:
    """Milliseconds per call of each of `calls`, the best of `rounds` runs of n calls, the
    calls taking turns round by round (so a machine's load falls on them alike)."""
    import time

    import numpy as np

    best = [np.inf] * len(calls)
    for call in calls:
        call()
    for _ in range(rounds):
        for i, call in enumerate(calls):
            started = time.perf_counter()
            for _ in range(n):
                call()
            best[i] = min(best[i], (time.perf_counter() - started) / n)
    return [1e3 * b for b in best]
