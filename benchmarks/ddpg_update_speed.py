"""The cost of one DDPG / TD3+BC update (`covering.learners.ddpg`), the bulk of a point option's
discovery: milliseconds per update at the point tasks' settings (300x300 nets, batch 100, one
thread), with the critic's weights frozen during the actor's step (the default) and without
(the critic's weight gradients computed and thrown away), side by side in one process,
alternating, and whether the two give the same actor and critic weights. With `--hidden`, it
times the default update at each of those layer widths instead (actor and critic alike), side
by side in the same way.

    python benchmarks/ddpg_update_speed.py --updates 400 --repeats 6 \
        --out docs/results/ddpg_update_speed.json
    python benchmarks/ddpg_update_speed.py --updates 400 --repeats 6 --hidden 300 128 64 \
        --out docs/results/ddpg_update_speed_widths.json
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402
from common import report  # noqa: E402

torch.set_num_threads(1)


def one_fit(freeze: bool, updates: int, bc_alpha: float,
            hidden: int = 300) -> tuple[float, torch.Tensor]:
    """Milliseconds per update, and the actor's and critic's weights after `updates`."""
    from covering.config import DDPGConfig
    from covering.learners.ddpg import DDPG

    rng = np.random.default_rng(0)
    n, dim = 20000, 10
    obs = rng.normal(size=(n, dim)).astype(np.float32)
    action = rng.uniform(-0.25, 0.25, (n, 2)).astype(np.float32)
    reward = (rng.random(n) < 0.01).astype(np.float32)
    generator = torch.Generator().manual_seed(0)
    agent = DDPG(-10 * np.ones(dim), 10 * np.ones(dim), np.array([-1.0, -0.25]),
                 np.array([1.0, 0.25]),
                 dataclasses.replace(DDPGConfig(), bc_alpha=bc_alpha, actor_hidden=(hidden, hidden),
                                     critic_hidden=(hidden, hidden)),
                 generator=generator)
    if not freeze:   # the update's requires_grad_ calls become no-ops
        agent.critic.requires_grad_ = lambda requires_grad=True: agent.critic
    started = time.perf_counter()
    agent.fit_offline(obs, action, reward, obs, reward > 0, generator, steps=updates)
    seconds = time.perf_counter() - started
    weights = [p.detach().flatten() for net in (agent.actor, agent.critic)
               for p in net.parameters()]
    return 1000 * seconds / updates, torch.cat(weights)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=400)
    parser.add_argument("--repeats", type=int, default=4)
    parser.add_argument("--bc-alpha", type=float, default=2.5, help="0 for plain DDPG")
    parser.add_argument("--hidden", type=int, nargs="+",
                        help="time the default update at these layer widths instead")
    parser.add_argument("--out")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.hidden:
        return compare_widths(args)
    ms, weights = {True: [], False: []}, {}
    for repeat in range(args.repeats):   # alternating, each variant first in every other pair
        for freeze in ((False, True) if repeat % 2 == 0 else (True, False)):
            t, weights[freeze] = one_fit(freeze, args.updates, args.bc_alpha)
            ms[freeze].append(t)
    best = {freeze: min(v) for freeze, v in ms.items()}
    same = bool(torch.equal(weights[True], weights[False]))
    results = {"ms_per_update_frozen": ms[True], "ms_per_update_trainable": ms[False],
               "ratio_best": best[True] / best[False], "same_weights": same}
    table = "\n".join([
        "| critic in the actor's step | ms per update (best of repeats) | ratio |",
        "|---|---:|---:|",
        f"| weights trainable (gradients thrown away) | {best[False]:.2f} | 1.00 |",
        f"| weights frozen (default) | {best[True]:.2f} | {best[True] / best[False]:.2f} |",
        "", f"same actor and critic weights after {args.updates} updates: {same}"])
    report(args.out, args.json, results, {"updates": args.updates, "repeats": args.repeats,
                                          "bc_alpha": args.bc_alpha, "batch": 100,
                                          "hidden": [300, 300]}, table)


def compare_widths(args) -> None:
    """Milliseconds per default update at each of `args.hidden`, alternating the order."""
    ms = {width: [] for width in args.hidden}
    for repeat in range(args.repeats):
        for width in (args.hidden if repeat % 2 == 0 else args.hidden[::-1]):
            ms[width].append(one_fit(True, args.updates, args.bc_alpha, width)[0])
    best = {width: min(v) for width, v in ms.items()}
    first = args.hidden[0]
    table = "\n".join(["| hidden widths | ms per update (best of repeats) | ratio |",
                       "|---|---:|---:|"]
                      + [f"| {w} x {w} | {best[w]:.2f} | {best[w] / best[first]:.2f} |"
                         for w in args.hidden])
    report(args.out, args.json, {str(w): ms[w] for w in args.hidden},
           {"updates": args.updates, "repeats": args.repeats, "bc_alpha": args.bc_alpha,
            "batch": 100}, table)


if __name__ == "__main__":
    main()
