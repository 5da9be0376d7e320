"""`covering experiment NAME [--full]`: the sweeps behind a result of the paper, their reports,
figures, and one summary beside the paper's numbers.

    pinball-offline          reduced budget (the main job, `make run`): pinball-offline-quick
    pinball-offline --full   the paper's budget: pinball-offline (Figure 3e) and pinball-k
                             (Table 1), and Figure 4a-d from the first dco-3 run
    point-offline            reduced budget: point-offline-quick
    point-offline --full     the paper's budget: point-offline (Figures 3f-h), and Figure
                             4e-g from the first PointMaze dco-3 run
    online                   reduced budget: pinball-online-quick
    atari                    reduced budget: atari-options-quick
    atari --full             atari-options: 3 options per game from pixels, 3 seeds, where
                             they terminate against random play (Figure 4h-j)
    online --full            the paper's budget: pinball-online (Figure 3i, and its main
                             comparison over 20 seeds, pinball-online-20) and point-online
                             (Figures 3j-l; PointMaze over 20 seeds, point-online-20;
                             PointFall's late, distant-oriented options with 20 000 policy
                             updates, 3 or 2 of them, over 20 seeds, point-fall-online-20),
                             with when each option appeared and what online discovery cost

A sweep whose runs an earlier sweep of the same experiment finished (the same ids: pinball-k's
k = 30 is pinball-offline's dco-3, a 20-seed spec holds its 5-seed spec's runs) copies them
(`run_sweep(..., reuse=...)`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from covering.experiments.report import (
    axes_of,
    describe,
    groups,
    load_results,
    welch,
    write_report,
)
from covering.experiments.runner import run_sweep
from covering.experiments.spec import load_sweep
from covering.io import atomic_write_text

# Table 1 of the paper: return over 100 episodes and 5 runs, 3 options, by percentile k.
PAPER_TABLE1 = {5.0: (2.53, 1.71), 10.0: (3.19, 3.33), 30.0: (3.22, 4.54), 50.0: (3.07, 3.28)}


@dataclass(frozen=True)
class Experiment:
    quick: tuple[str, ...]
    full: tuple[str, ...]


EXPERIMENTS = {
    "pinball-offline": Experiment(quick=("pinball-offline-quick",),
                                  full=("pinball-offline", "pinball-k")),
    "point-offline": Experiment(quick=("point-offline-quick",), full=("point-offline",)),
    "atari": Experiment(quick=("atari-options-quick",), full=("atari-options",)),
    "online": Experiment(quick=("pinball-online-quick",),
                         full=("pinball-online", "pinball-online-20", "point-online",
                               "point-online-20", "point-fall-online-20")),
}


PAPER_BUDGET = 5   # seeds the paper averages over; the tables give these beside all seeds


def _ci(d: dict, n: bool = False) -> str:
    count = f", n = {d['n']}" if n else ""
    if d["n"] < 2:
        return f"{d['mean']:.3f} (n = 1)" if d["n"] else "-"
    return f"{d['mean']:.3f} ± {d['std']:.3f} [{d['ci_low']:.3f}, {d['ci_high']:.3f}]{count}"


def _seed_sets(results) -> list[tuple[str, set]]:
    """The paper's budget (the spec's first 5 seeds) and every seed, when there are more."""
    seeds = list(results.sweep["seeds"])
    sets = [(f"seeds {seeds[0]}-{seeds[min(len(seeds), PAPER_BUDGET) - 1]}",
             set(seeds[:PAPER_BUDGET]))]
    if len(seeds) > PAPER_BUDGET:
        sets.append(("all seeds", set(seeds)))
    return sets


def _metric(runs: list[dict], name: str, seeds: set) -> list[float]:
    return [r["metrics"][name] for r in sorted(runs, key=lambda r: r["seed"])
            if r["seed"] in seeds and r["metrics"].get(name) is not None]


def _p(a: list, b: list) -> str:
    p = welch(a, b)[1]
    return "-" if p != p else f"{p:.3g}"


def _paired_p(a: list, b: list) -> str:
    """The paired t-test's p-value over seeds (each seed gives both numbers)."""
    from scipy.stats import ttest_rel

    if len(a) < 2 or len(a) != len(b):
        return "-"
    p = float(ttest_rel(a, b).pvalue)
    return "-" if p != p else f"{p:.3g}"


def agent_table(root: Path, baselines: tuple[str, ...] = ("flat", "base-pretrained"),
                metric: str = "mean_return") -> str:
    """Mean return over the episodes (or another summary `metric`), per agent, over the
    paper's 5 seeds and over all seeds: mean ± std [95% CI], and Welch p-values against each
    baseline."""
    results = load_results(root)
    grouped = groups(results)
    axes = axes_of(results)
    at = axes.index("agent") if "agent" in axes else len(axes) - 1

    def with_agent(key: tuple, agent: str) -> tuple:   # the same point, another agent
        return (*key[:at], agent, *key[at + 1:])

    sets = _seed_sets(results)
    present = [b for b in baselines if any(key[at] == b for key in grouped)]
    label = "mean return" if metric == "mean_return" else metric
    header = ["agent"] + [f"{label}, {name}" for name, _ in sets] + [
        f"p vs {b} ({' / '.join(name for name, _ in sets)})" for b in present]
    lines = ["| " + " | ".join(header) + " |", "|---|" + "---:|" * (len(header) - 1)]
    for key, runs in grouped.items():
        cells = [_ci(describe(_metric(runs, metric, seeds)), n=True) for _, seeds in sets]
        for b in present:
            baseline = grouped.get(with_agent(key, b))
            cells.append("-" if key[at] == b or baseline is None else " / ".join(
                _p(_metric(runs, metric, seeds), _metric(baseline, metric, seeds))
                for _, seeds in sets))
        lines.append(f"| {', '.join(map(str, key))} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _timing(run: dict, name: str):
    return (run.get("timing") or {}).get(name)


def online_table(root: Path, baseline: str = "flat") -> str:
    """Online discovery's costs, per point: when each option appeared (the step count and the
    seconds into the run: median over seeds, with the range), the seconds its discovery took
    in all, and the run's wall time against the `baseline` agent's of the same seed and task
    (the ratio's mean and range over seeds)."""
    results = load_results(root)
    grouped = groups(results)
    axes = axes_of(results)
    at = axes.index("agent") if "agent" in axes else len(axes) - 1
    lines = ["| point | option | appeared at step: median (range) | seconds into the run: "
             "median (range) | discovery seconds, all options: median | wall time / "
             f"{baseline}'s, same seed: mean (range) | seeds |",
             "|---|---:|---:|---:|---:|---:|---:|"]

    def spread(values, fmt: str) -> str:
        return (f"{np.median(values):{fmt}} ({min(values):{fmt}}-{max(values):{fmt}})"
                if values else "-")

    for key, runs in grouped.items():
        steps = [r["metrics"].get("option_steps") for r in runs]
        if not any(steps):
            continue
        flat = {r["seed"]: _timing(r, "seconds")
                for r in grouped.get((*key[:at], baseline, *key[at + 1:]), [])}
        ratios = [_timing(r, "seconds") / flat[r["seed"]] for r in runs
                  if flat.get(r["seed"]) and _timing(r, "seconds")]
        ratio = (f"{np.mean(ratios):.2f} ({min(ratios):.2f}-{max(ratios):.2f})"
                 if ratios else "-")
        discovery = [_timing(r, "discovery_seconds") for r in runs
                     if _timing(r, "discovery_seconds") is not None]
        for i in range(max(len(s or []) for s in steps)):
            at_step = [s[i] for s in steps if s and len(s) > i]
            seconds = [t[i] for r in runs
                       if (t := _timing(r, "option_appeared_seconds")) and len(t) > i]
            lines.append(f"| {', '.join(map(str, key))} | {i + 1} | {spread(at_step, '.0f')} | "
                         f"{spread(seconds, '.0f')} | "
                         + (f"{np.median(discovery):.0f}" if discovery and i == 0 else "")
                         + f" | {ratio if i == 0 else ''} | {len(at_step)} |")
    return "\n".join(lines)


def table1(root: Path) -> str:
    """Return by percentile k beside the paper's Table 1, over 5 seeds and over all seeds."""
    results = load_results(root)
    sets = _seed_sets(results)
    lines = ["| k | " + " | ".join(f"ours, {name}: mean ± std [95% CI]" for name, _ in sets)
             + " | paper (Table 1, 5 runs) |", "|---:|" + "---:|" * (len(sets) + 1)]
    for key, runs in groups(results).items():
        k = float(key[0])
        paper = PAPER_TABLE1.get(k)
        cells = [_ci(describe(_metric(runs, "mean_return", seeds)), n=True) for _, seeds in sets]
        lines.append(f"| {k:g} | " + " | ".join(cells) + " | "
                     + (f"{paper[0]} ± {paper[1]}" if paper else "-") + " |")
    return "\n".join(lines)


def _reached(runs, name: str, seeds, first5) -> str:
    """'mean (n of m)': the mean over seeds, and how many of the first 5 are at >= 0.8."""
    values, early = _metric(runs, name, seeds), _metric(runs, name, first5)
    if not values:
        return "-"
    return f"{np.mean(values):.2f} ({sum(v >= 0.8 for v in early)} of {len(early)})"


def option_table(root: Path) -> str:
    """Do the options work? Per point and option, over all seeds: the reach rate of 20 noisy
    runs from the start (mean, and the lowest seed's), the fraction of the agent's option runs
    that reached the set (mean, and the seeds at >= 0.8 among the first 5), and the mean
    duration of a run; then the Figure 4c shares near the goal and the coverage."""
    results = load_results(root)
    seeds = set(results.sweep["seeds"])
    first5 = set(list(results.sweep["seeds"])[:PAPER_BUDGET])
    lines = ["| point | option | reach from start: mean (lowest seed) | steps to the set from "
             "the start (median over seeds of each seed's median) | reached in the agent's "
             "runs: mean (seeds >= 0.8 of the first 5) | the same, of the runs not cut short by "
             "the goal or the time limit | mean duration | seeds |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    near = ["| point | near goal, 5 walks without -> 5 with option 1 | 10 -> 10 | coverage, 10 "
            "walks -> 5 + 5 with option 1 | seeds |", "|---|---:|---:|---:|---:|"]
    corridor = ["| point | path distance along the corridor, 5 walks without -> 5 with "
                "option 1 (mean over seeds) | paired t-test p | seeds |", "|---|---:|---:|---:|"]
    for key, runs in groups(results).items():
        n_options = max((len(r["metrics"].get("thresholds") or []) for r in runs), default=0)
        for i in range(1, n_options + 1):
            reach = _metric(runs, f"option{i}_reach_rate", seeds)
            duration = _metric(runs, f"option{i}_mean_duration", seeds)
            to_set = _metric(runs, f"option{i}_reach_steps_median", seeds)
            lines.append(f"| {', '.join(map(str, key))} | {i} | "
                         + (f"{np.mean(reach):.2f} ({min(reach):.2f})" if reach else "-")
                         + " | " + (f"{np.median(to_set):.0f}" if to_set else "-")
                         + " | " + _reached(runs, f"option{i}_reached_fraction", seeds, first5)
                         + " | " + _reached(runs, f"option{i}_reached_fraction_uncut", seeds,
                                            first5)
                         + " | " + (f"{np.mean(duration):.0f}" if duration else "-")
                         + f" | {len(runs)} |")
        if n_options:
            m = {name: _metric(runs, name, seeds) for name in (
                "near_goal_without_5", "near_goal_with_5", "near_goal_without_10",
                "near_goal_with_10", "coverage_without_options", "coverage_with_first_option")}
            if m["near_goal_with_5"]:
                near.append(f"| {', '.join(map(str, key))} | "
                            f"{np.mean(m['near_goal_without_5']):.2f} -> "
                            f"{np.mean(m['near_goal_with_5']):.2f} | "
                            f"{np.mean(m['near_goal_without_10']):.2f} -> "
                            f"{np.mean(m['near_goal_with_10']):.2f} | "
                            f"{np.mean(m['coverage_without_options']):.3f} -> "
                            f"{np.mean(m['coverage_with_first_option']):.3f} | {len(runs)} |")
        along = {name: _metric(runs, name, seeds)
                 for name in ("corridor_without_5", "corridor_with_5")}
        if along["corridor_with_5"]:
            corridor.append(f"| {', '.join(map(str, key))} | "
                            f"{np.mean(along['corridor_without_5']):.2f} -> "
                            f"{np.mean(along['corridor_with_5']):.2f} | "
                            f"{_paired_p(along['corridor_with_5'], along['corridor_without_5'])} | "
                            f"{len(along['corridor_with_5'])} |")
    tables = [lines, near] + ([corridor] if len(corridor) > 2 else [])
    return "\n\n".join("\n".join(t) for t in tables if len(t) > 2 or t is lines)


def run_experiment(name: str, *, full: bool = False, out: str | Path = "runs",
                   backend: str = "local", workers: int | None = None,
                   progress: bool = True) -> tuple[str, Path]:
    """Run (or resume) the experiment's sweeps; write reports, figures and a summary."""
    if name not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {name!r}: choose {', '.join(EXPERIMENTS)}")
    out = Path(out)
    specs = EXPERIMENTS[name].full if full else EXPERIMENTS[name].quick
    sections = [f"# {name}{'' if full else ' (reduced budget)'}", ""]
    done: list[Path] = []   # earlier sweeps' folders: a run they finished is copied, not rerun
    for spec_name in specs:
        sweep = load_sweep(spec_name)
        spec = sweep.name
        started = time.perf_counter()
        outcome = run_sweep(sweep, out / spec, backend=backend, workers=workers, resume=True,
                            progress=progress, reuse=tuple(done))
        done.append(out / spec)
        wall = time.perf_counter() - started
        _, report_path = write_report(out / spec)
        sections += [f"## {spec}", "",
                     f"{outcome.total} runs ({outcome.skipped} already done, "
                     f"{len(outcome.reused)} copied from the sweeps above, "
                     f"{len(outcome.finished)} run now in {wall:.0f} s wall, "
                     f"{len(outcome.failed)} failed); full report: "
                     f"[{report_path.relative_to(out)}]({report_path.relative_to(out)})", ""]
        if sweep.task == "atari":
            from covering.experiments.atari import atari_table

            sections += [atari_table(out / spec), "",
                         f"![Figure 4h-j]({spec}/plots/atari_terminations.png)", ""]
            continue
        if "discovery.k" in sweep.axes:
            sections += [table1(out / spec), ""]
        elif "online" in spec:
            sections += ["Mean return over the last 100 episodes (the issue's measure), then over "
                         "all episodes:", "", agent_table(out / spec, metric="last100_return"),
                         "", agent_table(out / spec), "",
                         f"![learning curves]({spec}/plots/episode_return_vs_episode.png)", "",
                         "When the options appeared, and what they cost:", "",
                         online_table(out / spec), ""]
        else:
            sections += [agent_table(out / spec), "",
                         f"![learning curves]({spec}/plots/episode_return_vs_episode.png)", ""]
            figures = sorted((out / spec / "plots").glob("figure4*.png"))
            if figures:
                sections += ["Figure 4 (from the first dco-3 run; in the point tasks, the first "
                             "PointMaze one):", "",
                             *(f"![{p.stem}]({spec}/plots/{p.name})" for p in figures), ""]
        sections += ["Options:", "", option_table(out / spec), ""]
    text = "\n".join(sections)
    path = out / f"{name}{'' if full else '-quick'}.md"
    atomic_write_text(path, text)
    return text, path
