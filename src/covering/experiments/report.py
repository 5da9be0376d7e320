"""`covering report DIR`: statistics over seeds, tests between methods, learning curves.

Everything here is read from the results store (summary.json and metrics.csv of each complete
run), never from a live sweep, so a report can be made again at any time from the files.
- One Markdown table per summary metric and group of runs (a point of the sweep's axes):
  mean, sample standard deviation, 95% percentile-bootstrap CI of the mean, number of seeds.
- A Welch t-test (unequal variances) of each value of a compared axis against a baseline.
- Learning curves: mean over seeds with a band of one standard deviation, one panel per point
  of the other axes, one line per value of the compared axis (the layout of the paper's Fig. 3).
"""

from __future__ import annotations

import csv
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from covering.experiments.spec import same_value
from covering.experiments.store import StoreError, is_complete
from covering.io import CheckpointError, atomic_write_text, read_json

BOOTSTRAP_RESAMPLES = 10_000


@dataclass(frozen=True)
class Results:
    root: Path
    sweep: dict
    runs: list[dict]     # complete runs: run_id, labels, seed, metrics, timing
    failed: list[dict]   # run_id, labels, seed, error
    missing: list[str]   # run ids that have not run yet


def load_results(root: str | Path) -> Results:
    root = Path(root)
    if not (root / "sweep.json").is_file():
        raise StoreError(f"{root} holds no sweep.json: give the --out directory of a "
                         "`covering sweep`")
    sweep = read_json(root / "sweep.json")
    runs, failed, missing = [], [], []
    for rid in sweep["runs"]:
        run_dir = root / rid
        if is_complete(run_dir):
            runs.append({**read_json(run_dir / "summary.json"), "dir": run_dir})
        elif run_dir.is_dir():
            config = read_json(run_dir / "config.json") if (run_dir / "config.json").is_file() \
                else {"labels": {}, "seed": None}
            lines = (run_dir / "traceback.txt").read_text().strip().splitlines() \
                if (run_dir / "traceback.txt").is_file() else \
                ["summary.json is damaged: rerun with --resume"]
            failed.append({"run_id": rid, "labels": config["labels"], "seed": config["seed"],
                           "error": lines[-1]})
        else:
            missing.append(rid)
    return Results(root, sweep, runs, failed, missing)


# -- statistics (pure functions) ---------------------------------------------------------------

def bootstrap_ci(values, level: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile-bootstrap CI of the mean; (nan, nan) for fewer than two values."""
    values = np.asarray(values, dtype=float)
    if values.size < 2:
        return math.nan, math.nan
    if np.all(values == values[0]):
        return float(values[0]), float(values[0])
    result = stats.bootstrap((values,), np.mean, n_resamples=BOOTSTRAP_RESAMPLES,
                             confidence_level=level, method="percentile",
                             rng=np.random.default_rng(seed))
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def describe(values) -> dict:
    """Mean, sample std (ddof 1), 95% bootstrap CI and n of a list of per-seed values."""
    values = np.asarray(values, dtype=float)
    low, high = bootstrap_ci(values)
    return {"mean": float(values.mean()), "std": float(values.std(ddof=1)) if values.size > 1
            else math.nan, "ci_low": low, "ci_high": high, "n": int(values.size)}


def welch(a, b) -> tuple[float, float]:
    """Welch's t statistic and two-sided p-value; nan when either side has fewer than 2."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.size < 2 or b.size < 2 or (a.std() == 0 and b.std() == 0):
        return math.nan, math.nan
    with warnings.catch_warnings():  # near-identical samples: scipy warns, the numbers stand
        warnings.simplefilter("ignore", RuntimeWarning)
        result = stats.ttest_ind(a, b, equal_var=False)
    return float(result.statistic), float(result.pvalue)


# -- grouping ----------------------------------------------------------------------------------

def axes_of(results: Results) -> list[str]:
    return list(results.sweep.get("axis_order", results.sweep["axes"]))


def _values(values: list) -> list:
    return [v["label"] if isinstance(v, dict) else v for v in values]


def groups(results: Results) -> dict[tuple, list[dict]]:
    """Complete runs by their point on the axes, in the order the spec lists the values."""
    axes = axes_of(results)
    order = {a: [str(v["label"] if isinstance(v, dict) else v) for v in results.sweep["axes"][a]]
             for a in axes}
    grouped: dict[tuple, list[dict]] = {}
    for run in results.runs:
        key = tuple(str(run["labels"][a]) for a in axes)
        grouped.setdefault(key, []).append(run)
    return dict(sorted(grouped.items(), key=lambda kv: [order[a].index(v)
                                                         for a, v in zip(axes, kv[0],
                                                                         strict=True)]))


def parse_compare(compare: str | None, results: Results) -> tuple[str, str] | None:
    """AXIS:BASELINE checked against the sweep; the baseline is returned as the axis spells it."""
    if not compare:
        return None
    axes = axes_of(results)
    axis = next((a for a in sorted(axes, key=len, reverse=True)
                 if compare.startswith(a + ":")), None)
    if axis is None:
        raise ValueError(f"--compare {compare!r} must be AXIS:BASELINE with AXIS one of "
                         f"{', '.join(axes) or '(this sweep has no axes)'}")
    baseline = compare[len(axis) + 1:]
    values = [str(v) for v in _values(results.sweep["axes"][axis])]
    match = next((v for v in values if same_value(v, baseline)), None)
    if match is None:
        raise ValueError(f"--compare baseline {baseline!r} is not a value of {axis} "
                         f"(values: {', '.join(values)})")
    return axis, match


# -- Markdown ----------------------------------------------------------------------------------

def _fmt(x) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return f"{x:.5g}" if isinstance(x, float) else str(x)


def _metric_table(results: Results, section: str, metric: str) -> str:
    axes = axes_of(results)
    head = "| " + " | ".join([*axes, "mean", "std", "95% CI", "n"]) + " |"
    lines = [head, "|" + "---|" * len(axes) + "---:|---:|---:|---:|"]
    for key, runs in groups(results).items():
        values = [r[section][metric] for r in runs if r[section].get(metric) is not None]
        if not values:
            continue
        d = describe(values)
        ci = f"[{_fmt(d['ci_low'])}, {_fmt(d['ci_high'])}]" if d["n"] > 1 else "-"
        lines.append("| " + " | ".join([*key, _fmt(d["mean"]), _fmt(d["std"]), ci,
                                        str(d["n"])]) + " |")
    return "\n".join(lines)


def _metric_names(results: Results, section: str) -> list[str]:
    """The numeric summary metrics, limited to the task's `metrics` when it declares them."""
    from covering.experiments.registry import get_task

    declared = get_task(results.sweep["task"]).metrics if section == "metrics" else ()
    if declared:
        return list(declared)
    names: list[str] = []
    for run in results.runs:
        for name, value in run[section].items():
            if name not in names and isinstance(value, int | float) \
                    and not isinstance(value, bool):
                names.append(name)
    return names


def _welch_table(results: Results, axis: str, baseline: str) -> str:
    axes = axes_of(results)
    others = [a for a in axes if a != axis]
    metrics = _metric_names(results, "metrics")
    lines = ["| " + " | ".join([*others, axis, "metric", "mean - baseline", "t", "p", "n"])
             + " |", "|" + "---|" * (len(others) + 2) + "---:|---:|---:|---:|"]
    grouped = groups(results)
    i = axes.index(axis)
    for key, runs in grouped.items():
        if key[i] == baseline:
            continue
        base = grouped.get(key[:i] + (baseline,) + key[i + 1:])
        if not base:
            continue
        for metric in metrics:
            a = [r["metrics"][metric] for r in runs if r["metrics"].get(metric) is not None]
            b = [r["metrics"][metric] for r in base if r["metrics"].get(metric) is not None]
            if not a or not b:
                continue
            t, p = welch(a, b)
            rest = [k for j, k in enumerate(key) if j != i]
            lines.append("| " + " | ".join([*rest, key[i], metric,
                                            _fmt(float(np.mean(a) - np.mean(b))), _fmt(t),
                                            _fmt(p), f"{len(a)} vs {len(b)}"]) + " |")
    return "\n".join(lines)


def markdown(results: Results, *, compare: tuple[str, str] | None = None,
             include_timing: bool = True, plots: list[Path] = (),
             relative_to: Path | None = None) -> str:
    sweep = results.sweep
    n_total = len(sweep["runs"])
    out = [f"# {sweep['name']}", "",
           f"Task `{sweep['task']}`; axes: "
           + (", ".join(f"`{a}` in {_values(sweep['axes'][a])}" for a in axes_of(results))
              or "none")
           + f"; seeds {sweep['seeds']}.",
           f"{len(results.runs)} of {n_total} runs complete, {len(results.failed)} failed, "
           f"{len(results.missing)} not run. Statistics are over seeds: mean, sample standard "
           f"deviation, 95% percentile-bootstrap CI of the mean ({BOOTSTRAP_RESAMPLES} "
           "resamples), n seeds."]
    for metric in _metric_names(results, "metrics"):
        out += ["", f"## {metric}", "", _metric_table(results, "metrics", metric)]
    if compare is not None:
        axis, baseline = compare
        out += ["", f"## Welch t-test: `{axis}` against {baseline}", "",
                "Two-sided, unequal variances, over seeds; p is '-' when a side has fewer than "
                "two seeds or no variance.", "", _welch_table(results, axis, baseline)]
    if include_timing:
        for metric in _metric_names(results, "timing"):
            out += ["", f"## Timing: {metric} (depends on the machine and its load)", "",
                    _metric_table(results, "timing", metric)]
    if plots:
        out += ["", "## Figures", ""]
        base = relative_to or results.root
        out += [f"![{p.stem}]({os.path.relpath(p, base)})" for p in plots]
    if results.failed:
        out += ["", "## Failed runs", ""]
        out += [f"- `{f['run_id']}`: {f['error']} (traceback in "
                f"`{f['run_id']}/traceback.txt`)" for f in results.failed]
    return "\n".join(out) + "\n"


# -- learning curves ---------------------------------------------------------------------------

def read_metrics(run_dir: Path) -> dict[str, np.ndarray]:
    with open(run_dir / "metrics.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    if not rows:
        return {}
    return {name: np.array([float(r[name]) for r in rows]) for name in rows[0]}


def mean_curve(runs: list[dict], x: str, y: str, smooth: int = 1):
    """x, mean and sample std (ddof 1, as in the tables; 0 for one seed) of y over seeds, cut
    to the shortest run, after a moving average of `smooth` points."""
    curves = [read_metrics(r["dir"]) for r in runs]
    curves = [c for c in curves if c]
    if not curves:
        return None
    length = min(c[x].size for c in curves)
    ys = np.stack([c[y][:length] for c in curves])
    if smooth > 1 and length >= smooth:
        kernel = np.ones(smooth) / smooth
        ys = np.stack([np.convolve(row, kernel, mode="valid") for row in ys])
        xs = curves[0][x][smooth - 1:length]
    else:
        xs = curves[0][x][:length]
    std = ys.std(axis=0, ddof=1) if len(ys) > 1 else np.zeros(ys.shape[1])
    return xs, ys.mean(axis=0), std


def plot_curves(results: Results, curves: list[tuple[str, str]], folder: Path, *,
                compare: tuple[str, str] | None = None, smooth: int = 1) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = axes_of(results)
    line_axis = compare[0] if compare else None
    panel_axes = [a for a in axes if a != line_axis] if line_axis else []
    grouped = groups(results)
    panels: dict[tuple, list[tuple]] = {}
    for key in grouped:
        panel = tuple(v for a, v in zip(axes, key, strict=True) if a != line_axis)
        panels.setdefault(panel if line_axis else (), []).append(key)
    paths = []
    for x, y in curves:
        n = len(panels)
        cols = min(n, 3)
        rows = math.ceil(n / cols)
        fig, grid = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
        for ax, (panel, keys) in zip(grid.flat, panels.items(), strict=False):
            for key in keys:
                curve = mean_curve(grouped[key], x, y, smooth)
                if curve is None:
                    continue
                xs, mean, std = curve
                label = key[axes.index(line_axis)] if line_axis else ", ".join(key) or "all"
                (line,) = ax.plot(xs, mean, label=label, linewidth=1.5)
                ax.fill_between(xs, mean - std, mean + std, color=line.get_color(), alpha=0.2,
                                linewidth=0)
            title = ", ".join(f"{a}={v}" for a, v in zip(panel_axes, panel, strict=True))
            ax.set_title(title or results.sweep["name"], fontsize=10)
            ax.set_xlabel(x)
            ax.set_ylabel(y)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8, frameon=False)
        for ax in list(grid.flat)[n:]:
            ax.set_visible(False)
        fig.tight_layout()
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"{y}_vs_{x}.png"
        tmp = path.with_name(f".{path.name}.tmp.png")
        fig.savefig(tmp, dpi=120)
        plt.close(fig)
        os.replace(tmp, path)
        paths.append(path)
    return paths


def write_report(root: str | Path, *, compare: str | None = None, out: str | Path | None = None,
                 plots_dir: str | Path | None = None, include_timing: bool = True,
                 smooth: int | None = None) -> tuple[str, Path]:
    """Aggregate DIR into Markdown (DIR/report.md unless `out`) and PNGs (DIR/plots)."""
    from covering.experiments.registry import get_task

    results = load_results(root)
    if not results.runs:
        raise StoreError(f"{results.root} has no complete run yet: run the sweep first")
    settings = results.sweep.get("report", {})
    comparison = parse_compare(compare or settings.get("compare"), results)
    smooth = smooth or int(settings.get("smooth", 1))
    out = Path(out) if out else results.root / "report.md"
    curves = [tuple(c) for c in get_task(results.sweep["task"]).curves]
    folder = Path(plots_dir) if plots_dir else results.root / "plots"
    task = get_task(results.sweep["task"])
    plots = plot_curves(results, curves, folder, compare=comparison, smooth=smooth) \
        if curves else []
    if task.figures is not None:
        try:
            plots += task.figures(results.root, folder)
        except (CheckpointError, ValueError, OSError) as err:  # the tables still stand
            warnings.warn(f"task figures skipped: {err}", stacklevel=2)
    text = markdown(results, compare=comparison, include_timing=include_timing, plots=plots,
                    relative_to=out.parent)
    atomic_write_text(out, text)
    return text, out


def first_dco_run(root: Path, label: str = "dco-3", keep=None) -> Path | None:
    """The lowest seed's run labelled `label`, else the first run that saved options, among
    the runs `keep(run_dir)` holds true for (all by default)."""
    runs = sorted((r for r in load_results(root).runs if keep is None or keep(r["dir"])),
                  key=lambda r: r["seed"])
    labelled = [r for r in runs if label in [str(v) for v in r["labels"].values()]]
    with_options = [r for r in runs if (r["dir"] / "options").is_dir()]
    chosen = (labelled or with_options or [None])[0]
    return None if chosen is None else chosen["dir"]
