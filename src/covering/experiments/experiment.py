"""`covering experiment NAME [--full]`: the sweeps behind a result of the paper, their reports,
figures, and one summary beside the paper's numbers.

    pinball-offline          reduced budget (the main job, `make run`): pinball-offline-quick
    pinball-offline --full   the paper's budget: pinball-offline (Figure 3e) and pinball-k
                             (Table 1), and Figure 4a-d from the first dco-3 run
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from covering.experiments.report import describe, groups, load_results, write_report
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
}


def _ci(d: dict) -> str:
    if d["n"] < 2:
        return f"{d['mean']:.3f} (n = 1)"
    return f"{d['mean']:.3f} ± {d['std']:.3f} [{d['ci_low']:.3f}, {d['ci_high']:.3f}]"


def agent_table(root: Path) -> str:
    """Mean return over the episodes, per agent: mean ± std [95% CI] over seeds."""
    results = load_results(root)
    axis = results.sweep["axis_order"][0]
    lines = [f"| {axis} | mean return, ± std [95% CI] | final 10 episodes | goal rate | seeds |",
             "|---|---:|---:|---:|---:|"]
    for key, runs in groups(results).items():
        cells = [_ci(describe([r["metrics"][m] for r in runs]))
                 for m in ("mean_return", "final_return", "goal_rate")]
        lines.append(f"| {key[0]} | " + " | ".join(cells) + f" | {len(runs)} |")
    return "\n".join(lines)


def table1(root: Path) -> str:
    """Return by percentile k beside the paper's Table 1."""
    results = load_results(root)
    lines = ["| k | ours: mean return ± std over seeds [95% CI] | paper (Table 1) | seeds |",
             "|---:|---:|---:|---:|"]
    for key, runs in groups(results).items():
        k = float(key[0])
        paper = PAPER_TABLE1.get(k)
        ours = _ci(describe([r["metrics"]["mean_return"] for r in runs]))
        lines.append(f"| {k:g} | {ours} | "
                     + (f"{paper[0]} ± {paper[1]}" if paper else "-") + f" | {len(runs)} |")
    return "\n".join(lines)


def first_dco_run(root: Path, label: str = "dco-3") -> Path | None:
    """The lowest seed's run labelled `label`, else the first run that saved options."""
    runs = sorted(load_results(root).runs, key=lambda r: r["seed"])
    labelled = [r for r in runs if label in [str(v) for v in r["labels"].values()]]
    with_options = [r for r in runs if (r["dir"] / "options").is_dir()]
    chosen = (labelled or with_options or [None])[0]
    return None if chosen is None else chosen["dir"]


def run_experiment(name: str, *, full: bool = False, out: str | Path = "runs",
                   backend: str = "local", workers: int | None = None,
                   progress: bool = True) -> tuple[str, Path]:
    """Run (or resume) the experiment's sweeps; write reports, figures and a summary."""
    if name not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {name!r}: choose {', '.join(EXPERIMENTS)}")
    out = Path(out)
    specs = EXPERIMENTS[name].full if full else EXPERIMENTS[name].quick
    sections = [f"# {name}{'' if full else ' (reduced budget)'}", ""]
    for spec_name in specs:
        sweep = load_sweep(spec_name)
        spec = sweep.name
        started = time.perf_counter()
        outcome = run_sweep(sweep, out / spec, backend=backend, workers=workers, resume=True,
                            progress=progress)
        wall = time.perf_counter() - started
        _, report_path = write_report(out / spec)
        sections += [f"## {spec}", "",
                     f"{outcome.total} runs ({outcome.skipped} already done, "
                     f"{len(outcome.finished)} run now in {wall:.0f} s wall, "
                     f"{len(outcome.failed)} failed); full report: "
                     f"[{report_path.relative_to(out)}]({report_path.relative_to(out)})", ""]
        if "discovery.k" in sweep.axes:
            sections += [table1(out / spec), ""]
        else:
            sections += [agent_table(out / spec), "",
                         f"![learning curves]({spec}/plots/episode_return_vs_episode.png)", ""]
            run_dir = first_dco_run(out / spec)
            if run_dir is not None:
                sections += [f"Figure 4 from run `{run_dir.name}`:", "",
                             f"![figure4]({spec}/plots/figure4.png)",
                             f"![figure4_f]({spec}/plots/figure4_f.png)", ""]
    text = "\n".join(sections)
    path = out / f"{name}{'' if full else '-quick'}.md"
    atomic_write_text(path, text)
    return text, path
