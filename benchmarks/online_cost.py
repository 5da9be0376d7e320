"""What learning options online costs in wall time (issue 11's target: a dco-online run takes at
most 1.5x a flat run's time on the same task), measured side by side in one process.

Per seed, the Pinball task at pinball-online's budget runs flat, then dco-online with up to 3
options, then both again in the other order, so that a change in the machine's load falls on
both alike; each agent's time is its best of the two. The ratio is dco-online's over flat's
per seed. Each dco-online run also says how its time splits: building the options
(`discovery_seconds`: f and the option policy) and the rest (acting and learning with
options). The agents' own steps differ (an agent that reaches the goal ends its episodes
early), so the table gives the primitive steps each took too.

    python benchmarks/online_cost.py --seeds 0 1 --out docs/results/online_cost.json
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import report  # noqa: E402

SPEC = "pinball-online"


def run_agent(agent: str, seed: int, overrides: dict) -> dict:
    """One run of `agent` (a label of the pinball-online spec) in this process."""
    from covering.config import from_dict
    from covering.experiments import expand, load_sweep
    from covering.experiments.registry import RunContext, get_task

    run = next(r for r in expand(load_sweep(SPEC))
               if r.labels["agent"] == agent and r.seed == seed)
    config = run.config_dict()
    for path, value in overrides.items():        # "eigen.train_steps" = 500, ...
        *parents, name = path.split(".")
        table = config
        for parent in parents:
            table = table[parent]
        table[name] = value
    task = get_task("pinball")
    ctx = RunContext(task.columns)
    summary = task.run(from_dict(task.config, config), seed, ctx)
    return {"seconds": summary["seconds"], "steps": sum(r["steps"] for r in ctx.rows),
            "discovery_seconds": summary.get("discovery_seconds", 0.0),
            "last100_return": summary["last100_return"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--agent", default="dco-online-3", help="a pinball-online agent label")
    parser.add_argument("--f-steps", type=int, help="override eigen.train_steps of the agent")
    parser.add_argument("--out", help="write the results here (JSON)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    overrides = {} if args.f_steps is None else {"eigen.train_steps": args.f_steps}

    results, lines = {}, [f"| seed | flat: s (steps) | {args.agent}: s (steps) | its options' "
                          "discovery s | the rest s | ratio |", "|---:|---:|---:|---:|---:|---:|"]
    ratios = []
    for seed in args.seeds:
        first = [run_agent("flat", seed, {}), run_agent(args.agent, seed, overrides)]
        second = [run_agent(args.agent, seed, overrides), run_agent("flat", seed, {})]
        flat = min(first[0], second[1], key=lambda r: r["seconds"])
        online = min(first[1], second[0], key=lambda r: r["seconds"])
        ratio = online["seconds"] / flat["seconds"]
        ratios.append(ratio)
        results[str(seed)] = {"flat": flat, args.agent: online, "ratio": ratio,
                              "all": {"flat": [first[0], second[1]],
                                      args.agent: [first[1], second[0]]}}
        lines.append(f"| {seed} | {flat['seconds']:.1f} ({flat['steps']}) | "
                     f"{online['seconds']:.1f} ({online['steps']}) | "
                     f"{online['discovery_seconds']:.1f} | "
                     f"{online['seconds'] - online['discovery_seconds']:.1f} | {ratio:.2f} |")
    lines.append(f"\nmean ratio {sum(ratios) / len(ratios):.2f} over seeds {args.seeds}")
    meta = {"spec": SPEC, "agent": args.agent, "overrides": overrides,
            "protocol": "flat, agent, agent, flat per seed in one process; best of two each"}
    report(args.out, args.json, results, meta, "\n".join(lines))


if __name__ == "__main__":
    main()
