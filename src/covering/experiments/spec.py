"""Sweep specs: a task, a base configuration, axes to vary and seeds, expanded to runs.

A spec is written in Python (a file that defines `SWEEP = Sweep(...)`) or in TOML:

    name = "eigen-benchmark"
    task = "eigen"                       # a registered task (covering.experiments.registry)
    seeds = [0, 1, 2, 3, 4]
    [base]                               # fields of the task's config; nested tables nest
    sample = { transitions = 50000 }
    [axes]                               # dotted field -> values; runs are the product
    map = ["GridRoom-16", "GridMaze-19"]
    "eigen.objective" = ["gdo", "ggdo", "allo"]
    [report]                             # optional: what `covering report` compares
    compare = "eigen.objective:gdo"      # Welch t-test of each value against gdo

`exclude = [{ map = "GridRoom-64", "eigen.objective" = "allo" }]` skips points of the axes.
An axis whose values are tables varies several fields together; each table has a `label`:

    agent = [{ label = "flat", method = "flat", options = 0 },
             { label = "dco-3", method = "dco", options = 3 }]

Every run has an id `<axis labels>_s<seed>_<hash>`, the hash taken over its task, resolved
configuration and seed only, so the same spec always gives the same ids.
"""

from __future__ import annotations

import hashlib
import importlib.util
import itertools
import json
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from covering.config import (
    ConfigError,
    from_dict,
    merge_fields,
    settled,
    to_dict,
    with_values,
)
from covering.experiments.registry import get_task


class SpecError(ValueError):
    """A sweep spec that cannot be read or expanded; the message says what to fix."""


@dataclass(frozen=True)
class Sweep:
    """A declarative sweep. `base` is a config of the task's class or a nested dict of
    overrides; `axes` maps dotted fields to the values they take."""

    name: str
    task: str
    seeds: tuple[int, ...] = (0,)
    base: object = field(default_factory=dict)
    axes: dict = field(default_factory=dict)
    exclude: tuple = ()   # points of the axes to skip: tables of axis -> label
    report: dict = field(default_factory=dict)

    def __post_init__(self):
        if not self.name or any(c in self.name for c in "/\\ "):
            raise SpecError(f"sweep name {self.name!r} must be non-empty, without spaces or "
                            "slashes")
        seeds = tuple(self.seeds)
        if not seeds or len(set(seeds)) != len(seeds) or not all(
                isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds):
            raise SpecError(f"seeds must be distinct non-negative integers, got {list(seeds)}")
        object.__setattr__(self, "seeds", seeds)
        object.__setattr__(self, "exclude", tuple(self.exclude))
        for entry in self.exclude:
            if not isinstance(entry, dict) or not entry or not set(entry) <= set(self.axes):
                raise SpecError(f"exclude entries must be tables of axis = value over the axes "
                                f"{', '.join(self.axes)}, got {entry!r}")
        for axis, values in self.axes.items():
            if axis == "seed":
                raise SpecError("vary seeds with `seeds`, not an axis named seed")
            if not isinstance(values, list | tuple) or not values:
                raise SpecError(f"axis {axis!r} must list at least one value, got {values!r}")
            labels = [str(v.get("label")) if isinstance(v, dict) else str(v) for v in values]
            if len(set(labels)) != len(labels):
                raise SpecError(f"axis {axis!r} repeats a value or label: {labels}")


@dataclass(frozen=True)
class Run:
    """One run of a sweep: a task, its resolved configuration, a seed and the id they give."""

    run_id: str
    task: str
    config: object
    seed: int
    labels: dict  # axis -> value, the run's place in the sweep

    def config_dict(self) -> dict:
        return to_dict(self.config)


def base_config(sweep: Sweep):
    """The task's config with the sweep's base applied."""
    cls = get_task(sweep.task).config
    if isinstance(sweep.base, cls):
        return sweep.base
    if not isinstance(sweep.base, dict):
        raise SpecError(f"base must be a {cls.__name__} or a table of its fields, "
                        f"got {type(sweep.base).__name__}")
    try:
        return from_dict(cls, merge_fields(to_dict(cls()), sweep.base, ""))
    except ConfigError as err:
        raise SpecError(f"sweep {sweep.name}: base field {err}") from None


def _slug(value) -> str:
    text = Path(str(value)).stem if isinstance(value, str) and "/" in value else str(value)
    return "".join(c if c.isalnum() or c in "-." else "-" for c in text)[:24]


def run_id(task: str, config_dict: dict, seed: int, labels: dict) -> str:
    """`<axis values>-s<seed>-<hash>`: readable, and stable for one (task, config, seed). The
    hash leaves out settings added later while they keep their old value
    (`covering.config.settled`), so runs made before a setting existed keep their ids."""
    canonical = json.dumps({"task": task, "config": settled(config_dict), "seed": seed},
                           sort_keys=True)
    digest = hashlib.sha256(canonical.encode()).hexdigest()[:10]
    parts = [_slug(v) for v in labels.values()]
    return "_".join([*parts, f"s{seed}", digest])


def expand(sweep: Sweep) -> list[Run]:
    """Every run of the sweep: the product of the axes, times the seeds."""
    base = base_config(sweep)
    axes = list(sweep.axes)
    runs, seen, excluded = [], set(), set()
    for values in itertools.product(*(sweep.axes[a] for a in axes)):
        labels, fields = {}, {}
        for axis, value in zip(axes, values, strict=True):
            if isinstance(value, dict):
                if "label" not in value:
                    raise SpecError(f"sweep {sweep.name}: axis {axis!r} has a table without a "
                                    f"label: {value}")
                labels[axis] = value["label"]
                fields.update({k: v for k, v in value.items() if k != "label"})
            else:
                labels[axis] = value
                fields[axis] = value
        hits = [i for i, entry in enumerate(sweep.exclude)
                if all(same_value(str(labels[a]), str(v)) for a, v in entry.items())]
        if hits:
            excluded.update(hits)
            continue
        try:
            config = with_values(base, fields)
        except ConfigError as err:
            raise SpecError(f"sweep {sweep.name}: axes {labels}: {err}") from None
        for seed in sweep.seeds:
            rid = run_id(sweep.task, to_dict(config), seed, labels)
            if rid in seen:
                raise SpecError(f"sweep {sweep.name}: two points of the axes give the same run "
                                f"({labels}, seed {seed}): remove the duplicate value")
            seen.add(rid)
            runs.append(Run(rid, sweep.task, config, seed, labels))
    unused = [sweep.exclude[i] for i in range(len(sweep.exclude)) if i not in excluded]
    if unused:
        raise SpecError(f"sweep {sweep.name}: exclude {unused} matches no point of the axes: "
                        "check the values")
    return runs


def same_value(a: str, b: str) -> bool:
    """Equal as text, or as numbers (so 30 names the axis value 30.0)."""
    if a == b:
        return True
    try:
        return float(a) == float(b)
    except ValueError:
        return False


def bundled_specs() -> list[str]:
    """Names of the specs shipped with the package (`covering sweep NAME`)."""
    folder = resources.files("covering.experiments") / "specs"
    return sorted(p.name.removesuffix(".toml") for p in folder.iterdir()
                  if p.name.endswith(".toml"))


def sweep_from_dict(data: dict, origin: str) -> Sweep:
    known = {"name", "task", "seeds", "base", "axes", "exclude", "report"}
    unknown = set(data) - known
    if unknown:
        raise SpecError(f"{origin}: unknown keys {', '.join(sorted(unknown))} "
                        f"(a spec has {', '.join(sorted(known))})")
    missing = {"name", "task"} - set(data)
    if missing:
        raise SpecError(f"{origin}: missing {', '.join(sorted(missing))}")
    try:
        return Sweep(**data)
    except TypeError as err:
        raise SpecError(f"{origin}: {err}") from None


def load_sweep(spec: str | Path) -> Sweep:
    """A sweep from a .toml or .py file, or the name of a bundled spec."""
    path = Path(spec)
    if not path.is_file() and str(spec) in bundled_specs():
        text = (resources.files("covering.experiments") / "specs" / f"{spec}.toml").read_text()
        return sweep_from_dict(_parse_toml(text, str(spec)), f"bundled spec {spec}")
    if not path.is_file():
        raise SpecError(f"sweep spec {spec} not found: give a .toml or .py file, or one of the "
                        f"bundled specs: {', '.join(bundled_specs())}")
    if path.suffix == ".toml":
        return sweep_from_dict(_parse_toml(path.read_text(), str(path)), str(path))
    if path.suffix == ".py":
        module_spec = importlib.util.spec_from_file_location(f"_sweep_{path.stem}", path)
        module = importlib.util.module_from_spec(module_spec)
        module_spec.loader.exec_module(module)
        sweep = getattr(module, "SWEEP", None)
        if not isinstance(sweep, Sweep):
            raise SpecError(f"{path} must define SWEEP = covering.experiments.Sweep(...)")
        return sweep
    raise SpecError(f"sweep spec {path} must be a .toml or .py file")


def _parse_toml(text: str, origin: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SpecError(f"{origin} is not valid TOML: {err}") from None


def sweep_to_dict(sweep: Sweep) -> dict:
    """A JSON-ready record of the sweep, with its base resolved."""
    return {"name": sweep.name, "task": sweep.task, "seeds": list(sweep.seeds),
            "base": to_dict(base_config(sweep)),
            "axes": {k: list(v) for k, v in sweep.axes.items()}, "axis_order": list(sweep.axes),
            "exclude": list(sweep.exclude),
            "report": dict(sweep.report)}
