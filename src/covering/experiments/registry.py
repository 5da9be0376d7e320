"""The task registry, the bottom of `covering.experiments`: what one run of a sweep computes.

A task is a function `run(config, seed, ctx) -> dict` over a frozen config dataclass. It logs
with `ctx.log`, appends rows of its declared `columns` to metrics.csv with `ctx.record`, and
returns its summary metrics. Domain modules (`grid_tasks`, `pinball`) define their tasks and
`register` them; this module imports none of them, nor the runner, so nothing imports in a
circle: `get_task` imports the built-in domain modules by name the first time it is asked.
`get_task` also takes `module:attribute` for a task defined outside the package.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass

BUILT_IN = ("covering.experiments.grid_tasks", "covering.experiments.pinball",
            "covering.experiments.point", "covering.experiments.atari")
"""The modules that register the package's own tasks."""

TASKS: dict[str, Task] = {}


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


def register(task: Task) -> Task:
    """Add `task` to the registry under its name (a domain module does this on import)."""
    if task.name in TASKS and TASKS[task.name] is not task:
        raise ValueError(f"a task named {task.name!r} is already registered")
    TASKS[task.name] = task
    return task


def _load_built_in() -> None:
    for module in BUILT_IN:
        importlib.import_module(module)


def get_task(name: str) -> Task:
    """A registered task, or `package.module:attribute` naming a Task object."""
    _load_built_in()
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
