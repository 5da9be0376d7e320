"""Where a point-task run spends its time, per call, side by side in one process on one core:
the paper's high-level double DQN (2 x 400 with batch norm, batch 64) and the DDPG option
policy (300-300) as the point tasks run them, each cost beside what it replaced.

    update, Adam loop      one double-DQN update with torch's per-tensor Adam
    update, fused Adam     the same with the fused kernel (`covering.nets.adam`, used)
    act, torch             epsilon-greedy on one observation through the torch module
    act, numpy             the same through numpy views of its tensors (used)
    option policy, torch   the DDPG actor on one observation through torch
    option policy, numpy   the same through numpy (`ActorPolicy`, used)
    update's products      the matrix products one double-DQN update must make, alone (the
                           forward passes on s and s' through the online net and on s'
                           through the target, and the backward pass's products): the floor
                           of the update's cost on this core
    DDPG update            one critic and one actor step, batch 100 (an offline fit is 20,000)
    env step               `PointEnv.step` in PointMaze

Then the decisions a 5-seed `point-offline` sweep makes (per task and seed: flat 200,000;
base-pretrained 1,400,000 with its 600 pretraining episodes; dco-1..3 at most 200,000 each)
and what the high level's updates alone cost at one update per decision and per 4.

    python benchmarks/point_budget.py [--json] [--out docs/results/point_budget.json]
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402
from common import per_call_ms, report  # noqa: E402

from covering.config import DDPGConfig, DQNConfig  # noqa: E402
from covering.envs.point.env import ACTION_HIGH, ACTION_LOW, PointEnv, observation_bounds  # noqa: E402
from covering.envs.point.layouts import LAYOUTS  # noqa: E402
from covering.learners.ddpg import DDPG, ActorPolicy  # noqa: E402
from covering.learners.dqn import DQNHighLevel  # noqa: E402

torch.set_num_threads(1)
SWEEP_DECISIONS = 15 * (200_000 + 1_400_000 + 3 * 200_000)   # 3 tasks x 5 seeds, at most


def update_products(net: torch.nn.Module, batch: int) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """The matrix products of one double-DQN update of `net` on `batch` transitions, as
    operand pairs: per linear layer, three forward products (online on s and s', target on
    s') and the backward pass's two (the weight's gradient, and the input's below the first
    layer)."""
    pairs = []
    for i, layer in enumerate(m for m in net.modules() if isinstance(m, torch.nn.Linear)):
        weight = layer.weight.detach()
        x, grad = torch.randn(batch, layer.in_features), torch.randn(batch, layer.out_features)
        pairs += [(x, weight.T)] * 3 + [(grad.T, x)] + ([(grad, weight)] if i else [])
    return pairs


def high_level(fused: bool) -> DQNHighLevel:
    low, high = observation_bounds(LAYOUTS["maze"], False, 2000)
    level = DQNHighLevel(low, high, 9, DQNConfig(), seed=0)
    if not fused:
        level.dqn.optimiser = torch.optim.Adam(level.dqn.online.parameters(), lr=1e-4,
                                               foreach=False)
    rng = np.random.default_rng(0)
    for _ in range(200):
        level.learn(rng.uniform(low, high).astype(np.float32), int(rng.integers(9)), -0.5,
                    0.99, rng.uniform(low, high).astype(np.float32), np.ones(9, dtype=bool))
    return level


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=300, help="calls per timing")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    n, rng = args.n, np.random.default_rng(1)
    results = {}
    levels = [high_level(fused) for fused in (False, True)]
    batches = [level.replay.sample(64, level.generator) for level in levels]
    results["update, Adam loop"], results["update, fused Adam"] = per_call_ms(
        *(lambda level=level, batch=batch: level.dqn.update(**batch)
          for level, batch in zip(levels, batches, strict=True)), n=n)
    level = levels[1]
    products = update_products(level.dqn.online, 64)
    results["update's products"], = per_call_ms(
        lambda: [torch.mm(a, b) for a, b in products], n=n)
    obs = np.asarray(level.replay.sample(1, level.generator)["obs"][0].numpy())
    available = np.ones(9, dtype=bool)
    results["act, torch"], results["act, numpy"] = per_call_ms(
        lambda: int(np.argmax(level.dqn.values(obs[None])[0])),
        lambda: level.act(obs, available, rng), n=10 * n)
    low, high = observation_bounds(LAYOUTS["maze"], False, 2000)
    ddpg = DDPG(low, high, ACTION_LOW, ACTION_HIGH, DDPGConfig(),
                generator=torch.Generator().manual_seed(0))
    policy, one = ActorPolicy(ddpg), obs[None].astype(np.float64)
    results["option policy, torch"], results["option policy, numpy"] = per_call_ms(
        lambda: ddpg.actions(one), lambda: policy(one), n=10 * n)
    b = level.replay.sample(100, level.generator)
    actions = torch.as_tensor(rng.uniform(ACTION_LOW, ACTION_HIGH, (100, 2)), dtype=torch.float32)
    generator = torch.Generator().manual_seed(0)
    env = PointEnv("maze")
    env.reset(seed=0)
    steps = rng.uniform(ACTION_LOW, ACTION_HIGH, (10 * n, 2))
    state = {"i": 0}

    def step():
        _, _, terminated, _, _ = env.step(steps[state["i"] % len(steps)])
        state["i"] += 1
        if terminated:
            env.reset()

    results["DDPG update"], = per_call_ms(
        lambda: ddpg.update(b["obs"], actions, b["reward"], b["discount"], b["next_obs"],
                            generator, bounds=(0.0, 1.0)), n=n)
    results["env step"], = per_call_ms(step, n=10 * n)
    lines = ["| call | ms per call | against the one it replaced |", "|---|---:|---:|"]
    pairs = {"update, fused Adam": "update, Adam loop", "act, numpy": "act, torch",
             "option policy, numpy": "option policy, torch"}
    for name, ms in results.items():
        ratio = f"{results[pairs[name]] / ms:.1f}x cheaper" if name in pairs else ""
        if name == "update's products":
            ratio = f"{results['update, fused Adam'] / ms:.1f}x below the fused update"
        lines.append(f"| {name} | {ms:.3f} | {ratio} |")
    update, floor = results["update, fused Adam"], results["update's products"]
    hours = {every: SWEEP_DECISIONS / every * update / 1e3 / 3600 for every in (1, 4)}
    floor_hours = SWEEP_DECISIONS / 4 * floor / 1e3 / 3600
    flops = sum(2 * a.shape[0] * a.shape[1] * b.shape[1] for a, b in products)
    lines += ["", f"A 5-seed point-offline sweep makes at most {SWEEP_DECISIONS:,} high-level "
              f"decisions: its updates alone take {hours[1]:.1f} core-hours at one per "
              f"decision, {hours[4]:.1f} at one per 4 (the point runs' `train_every`). "
              f"An update's matrix products alone ({flops / 1e6:.0f} MFLOP, "
              f"{flops / floor / 1e6:.0f} GFLOP/s here) would still take "
              f"{floor_hours:.1f} core-hours at one per 4."]
    meta = {"n": n, "sweep_decisions": SWEEP_DECISIONS, "update_core_hours": hours,
            "update_products_mflop": flops / 1e6, "update_products_core_hours": floor_hours,
            "torch": torch.__version__}
    report(args.out, args.json, results, meta, "\n".join(lines))


if __name__ == "__main__":
    main()
