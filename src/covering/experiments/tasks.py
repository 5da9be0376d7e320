"""Tasks: what one run of a sweep computes, with the metrics it records.

A task is a function `run(config, seed, ctx) -> dict` over a frozen config dataclass. It logs
with `ctx.log`, appends rows of its declared `columns` to metrics.csv with `ctx.record`, and
returns its summary metrics. `get_task` takes a registered name or `module:attribute` for a
task defined outside the package.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass

from covering.config import (
    CoverageRunConfig,
    CoverTimeRunConfig,
    EigenRunConfig,
    PinballRunConfig,
)
from covering.experiments.pinball import pinball_figures, pinball_task


@dataclass(frozen=True)
class Task:
    """A runnable experiment unit. `key` is the summary metric shown as each run finishes,
    `metrics` the summary metrics `covering report` tabulates (default: every numeric one;
    the rest stay in summary.json), `timing` those that depend on the machine (reported
    apart), `curves` the (x, y) columns of metrics.csv that it plots, and `figures` draws any
    task-specific figures from the result files."""

    name: str
    config: type
    run: Callable
    columns: tuple[str, ...]
    key: str | None   # None: no single metric to show per finished run
    metrics: tuple[str, ...] = ()
    timing: tuple[str, ...] = ()
    curves: tuple[tuple[str, str], ...] = ()
    figures: Callable | None = None   # (results dir, plots folder) -> PNG paths, from files


class RunContext:
    """What a task sees of its run: a log, the rows of metrics.csv, its directory (files
    written there move into place with the run) and the discovery cache of its sweep."""

    def __init__(self, columns: tuple[str, ...], log_handle=None, directory=None,
                 cache_dir=None):
        from covering.cache import DiscoveryCache

        self.columns = columns
        self.directory = directory  # the run's directory, for artifacts (saved options, ...)
        self.rows: list[dict] = []
        self._log = log_handle
        # discovered options shared between runs and sweeps (covering.cache), or None
        self.cache = None if cache_dir is None else DiscoveryCache(cache_dir, log=self.log)

    def log(self, message: str) -> None:
        if self._log is not None:
            self._log.write(message.rstrip("\n") + "\n")
            self._log.flush()

    def record(self, **row) -> None:
        if set(row) != set(self.columns):
            raise ValueError(f"metrics row has columns {sorted(row)}, the task declares "
                             f"{list(self.columns)}")
        self.rows.append(row)


def eigen_task(config: EigenRunConfig, seed: int, ctx: RunContext) -> dict:
    """Learn f on a grid from uniform random walks; |cosine| with the exact Fiedler space."""
    from covering.commands import run_eigen
    from covering.envs import load_map

    grid = load_map(config.map)
    ctx.log(f"map {grid.name}: {grid.n_states} states, objective {config.eigen.objective}")
    result = run_eigen(grid, eigen=config.eigen, sample=config.sample, obs=config.obs, seed=seed,
                       record=ctx.record)
    ctx.log(f"|cos| {result['cosine']:.4f} after {result['steps']} steps "
            f"in {result['seconds']:.1f} s")
    return {"cosine": result["cosine"], "cosine_v2_v3": result["cosine_v2_v3"],
            "states": result["states"], "lambda2": result["lambda2"],
            "lambda3_over_lambda2": result["lambda3_over_lambda2"],
            "steps": result["steps"], "seconds": result["seconds"]}


def coverage_task(config: CoverageRunConfig, seed: int, ctx: RunContext) -> dict:
    """Figure 4 protocol on a grid for one seed: fraction of free cells visited by walks
    without options and by half as many without plus half with the discovered options."""
    from covering.commands import run_coverage
    from covering.envs import load_map

    result = run_coverage(load_map(config.map), n_options=config.options, steps=config.steps,
                          seeds=1, seed=seed, walks=config.walks, eigen=config.eigen,
                          option=config.option, discovery=config.discovery)
    without, with_options = result["per_seed_without"][0], result["per_seed_with"][0]
    ctx.log(f"coverage {without:.3f} without options, {with_options:.3f} with")
    return {"coverage_without": without, "coverage_with": with_options,
            "coverage_gain": with_options - without}


def cover_time_task(config: CoverTimeRunConfig, seed: int, ctx: RunContext) -> dict:
    """Cover time with 0 options (none), exact covering options, or the first m deep covering
    options of one discovery run, for each m; one row of metrics.csv per m."""
    from covering.cover_time import cover_time
    from covering.envs import load_map
    from covering.grid_discovery import discover_grid_options
    from covering.spectral import augmented_lambda2, covering_options

    grid = load_map(config.map)
    counts = (0,) if config.method == "none" else config.options
    found = ()
    if config.method == "dco":
        found = discover_grid_options(grid, max(counts), eigen=config.eigen,
                                      option=config.option, discovery=config.discovery,
                                      seed=seed)
    summary = {}
    for m in counts:
        if config.method == "dco":
            options = tuple(d.option for d in found[:m])
        else:
            options = covering_options(grid, m).options if m else ()
        measured = cover_time(grid, options, n_walks=config.walks, max_steps=config.max_steps,
                              seed=seed)
        lambda2 = augmented_lambda2(grid, options)
        ctx.record(options=m, cover_time_mean=measured.mean, ci_low=measured.ci95[0],
                   ci_high=measured.ci95[1], censored=measured.n_censored,
                   lambda2=float("nan") if lambda2 is None else lambda2)
        ctx.log(f"{m} options: cover time {measured.mean:.0f}, "
                f"{measured.n_censored}/{measured.n_walks} censored")
        summary[f"cover_time_{m}"] = measured.mean
        summary[f"censored_{m}"] = measured.n_censored
    if found:
        summary["termination_fraction"] = [float(d.option.termination.mean()) for d in found]
    return summary


TASKS: dict[str, Task] = {
    "eigen": Task("eigen", EigenRunConfig, eigen_task, columns=("step", "loss"), key="cosine",
                  metrics=("cosine", "cosine_v2_v3"), timing=("seconds",),
                  curves=(("step", "loss"),)),
    "coverage": Task("coverage", CoverageRunConfig, coverage_task, columns=(),
                     key="coverage_gain",
                     metrics=("coverage_without", "coverage_with", "coverage_gain")),
    "cover-time": Task("cover-time", CoverTimeRunConfig, cover_time_task,
                       columns=("options", "cover_time_mean", "ci_low", "ci_high", "censored",
                                "lambda2"),
                       key=None),
    "pinball": Task("pinball", PinballRunConfig, pinball_task,
                    columns=("episode", "episode_return", "steps", "goal"), key="mean_return",
                    metrics=("mean_return", "final_return", "goal_rate",
                             "coverage_without_options", "coverage_with_first_option",
                             *(f"option{i}_{k}" for i in (1, 2, 3)
                               for k in ("picked", "reached_fraction",
                                         "reached_fraction_uncut", "mean_duration"))),
                    timing=("seconds", "pretraining_seconds"),
                    curves=(("episode", "episode_return"),), figures=pinball_figures),
}


def get_task(name: str) -> Task:
    """A registered task, or `package.module:attribute` naming a Task object."""
    if name in TASKS:
        return TASKS[name]
    module_name, sep, attribute = name.partition(":")
    if sep:
        try:
            task = getattr(importlib.import_module(module_name), attribute)
        except (ImportError, AttributeError) as err:
            raise ValueError(f"task {name!r} cannot be imported ({err}): check the module "
                             "path and that it is importable by the workers") from None
        if isinstance(task, Task):
            return task
        raise ValueError(f"{name} is a {type(task).__name__}, not a covering.experiments.Task")
    raise ValueError(f"unknown task {name!r}: choose one of {', '.join(sorted(TASKS))}, or "
                     "give module:attribute of your own Task")
