"""What the grid commands of the CLI compute, as functions that return result dicts.

`covering.cli` parses arguments and prints; benchmarks and tests call these directly.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from covering.config import (
    DiscoveryConfig,
    EigenConfig,
    GridSampleConfig,
    OptionConfig,
    to_dict,
)
from covering.cover_time import cover_time
from covering.eigenfunction import train_eigenfunction
from covering.envs.grid import cell_observations
from covering.envs.gridmap import GridMap, MapError, load_map
from covering.grid_discovery import coverage_pair, discover_grid_options, mean_ci95
from covering.io import atomic_write_csv, atomic_write_json
from covering.sampling import sample_grid_transitions
from covering.spectral import (
    augmented_lambda2,
    cover_time_bound,
    covering_options,
    eigenpairs,
    eigenspace_cosine,
    fiedler,
    laplacian_from_transitions,
    random_walk_matrix,
)


def parse_env(spec: str) -> GridMap:
    """`grid:MAP` with MAP a bundled map name or a path to a map file."""
    kind, sep, target = spec.partition(":")
    if not sep or not target:
        raise MapError(f"--env {spec!r} is not of the form KIND:NAME: use grid:MAP, e.g. "
                       "grid:fourroom or grid:path/to/map.txt")
    if kind != "grid":
        raise MapError(f"environment kind {kind!r} is not supported by this command: use grid:MAP")
    return load_map(target)


def run_eigen(grid: GridMap, *, eigen: EigenConfig = EigenConfig(),
              sample: GridSampleConfig = GridSampleConfig(), obs: str = "xy", seed: int = 0,
              output: str | Path | None = None, progress: bool = False,
              record=None, record_every: int = 100) -> dict:
    """Sample uniform random walks on `grid`, learn f, compare it with the Fiedler vector.

    `record(step=, loss=)`, when given, receives the training loss averaged over each window of
    `record_every` steps (the learning curve of a sweep run)."""
    rng = np.random.default_rng(seed)
    data = sample_grid_transitions(grid, sample.transitions, sample.walk_length, rng,
                                   obs_kind=obs, start="uniform")
    f, stats = train_eigenfunction(data, eigen, seed=int(rng.integers(2**31)), progress=progress)
    if record is not None:
        losses = np.asarray(stats["losses"])
        for start in range(0, losses.size, record_every):
            record(step=min(start + record_every, losses.size),
                   loss=float(losses[start:start + record_every].mean()))
    values = f(cell_observations(grid, obs))
    laplacian = laplacian_from_transitions(random_walk_matrix(grid))
    exact = fiedler(laplacian)
    cosine = eigenspace_cosine(values, exact.eigenspace)
    # lambda_3 / lambda_2 near 1 means v2 and v3 are nearly interchangeable: no sample of
    # transitions can tell them apart, so also report |cos| with span(v2, v3).
    eigenvalues, vectors = eigenpairs(laplacian, 3)
    estimate = None if stats["eigenvalues"] is None else stats["eigenvalues"][1]
    result = {
        "map": grid.name, "objective": eigen.objective, "seed": seed, "states": grid.n_states,
        "transitions": data.size, "obs": obs, "cosine": cosine, "seconds": stats["seconds"],
        "steps": stats["steps"], "lambda2": exact.lambda2, "multiplicity": exact.multiplicity,
        "lambda2_estimate": estimate,
        "lambda3_over_lambda2": float(eigenvalues[2] / eigenvalues[1]),
        "cosine_v2_v3": eigenspace_cosine(values, vectors[:, 1:3]),
    }
    if output is not None:
        out = Path(output)
        f.save(out)
        atomic_write_csv(out / "eigenfunction.csv", ["row", "col", "f"],
                         [[int(row), int(col), repr(float(value))]
                          for (row, col), value in zip(grid.cells, values, strict=True)])
        atomic_write_json(out / "config.json", {
            "command": "eigen", "map": grid.name, "obs": obs, "seed": seed,
            "eigen": to_dict(eigen), "sample": to_dict(sample), "result": result})
    return result


def run_coverage(grid: GridMap, *, n_options: int = 1, steps: int = 100, seeds: int = 5,
                 seed: int = 0, walks: int = 10, eigen: EigenConfig = EigenConfig(),
                 option: OptionConfig = OptionConfig(),
                 discovery: DiscoveryConfig = DiscoveryConfig(),
                 progress: bool = False) -> dict:
    """The paper's Figure 4 protocol on a grid, over seeds seed .. seed + seeds - 1."""
    if n_options < 1:
        raise ValueError(f"--options must be at least 1, got {n_options}")
    if steps < 1 or walks < 2:
        raise ValueError("--steps must be positive and --walks at least 2")
    if seeds < 1:
        raise ValueError(f"--seeds must be at least 1, got {seeds}")
    without, with_options = [], []
    for s in range(seed, seed + seeds):
        found = discover_grid_options(grid, n_options, eigen=eigen, option=option,
                                      discovery=discovery, seed=s, progress=progress)
        a, b = coverage_pair(grid, tuple(d.option for d in found), steps,
                             np.random.default_rng([s, 1]), walks)
        without.append(a)
        with_options.append(b)
    mean_without, ci_without = mean_ci95(without)
    mean_with, ci_with = mean_ci95(with_options)
    return {
        "map": grid.name, "options": n_options, "steps": steps, "seeds": list(range(seed,
                                                                                  seed + seeds)),
        "coverage_without": mean_without, "coverage_without_ci95": list(ci_without),
        "coverage_with": mean_with, "coverage_with_ci95": list(ci_with),
        "per_seed_without": without, "per_seed_with": with_options,
        "k": option.k, "orient": option.orient,
    }


def run_cover_time(grid: GridMap, *, method: str = "none", n_options: int = 0,
                   walks: int = 1000, max_steps: int = 60_000, seed: int = 0,
                   eigen: EigenConfig = EigenConfig(), option: OptionConfig = OptionConfig(),
                   discovery: DiscoveryConfig = DiscoveryConfig(start="uniform"),
                   progress: bool = False) -> dict:
    """Cover time of a random walk over primitives plus the options a method finds."""
    if method == "none":
        if n_options:
            raise ValueError(f"--method none takes no options, got --options {n_options}: "
                             "drop --options or choose covering or dco")
        options = ()
    elif method == "covering":
        options = covering_options(grid, n_options).options
    elif method == "dco":
        if n_options < 1:
            raise ValueError(f"--method dco needs --options of at least 1, got {n_options}")
        found = discover_grid_options(grid, n_options, eigen=eigen, option=option,
                                      discovery=discovery, seed=seed, progress=progress)
        options = tuple(d.option for d in found)
    else:
        raise ValueError(f"unknown method {method!r}: choose none, covering or dco")
    measured = cover_time(grid, options, n_walks=walks, max_steps=max_steps, seed=seed)
    # lambda_2 of D - A with the options' edges; undefined for options that are not point options
    lambda2 = augmented_lambda2(grid, options)
    bound = None if lambda2 is None else cover_time_bound(grid.n_states, lambda2)
    return {
        "map": grid.name, "method": method, "options": len(options), "seed": seed,
        "cover_time_mean": measured.mean, "cover_time_ci95": list(measured.ci95),
        "walks": measured.n_walks, "censored": measured.n_censored, "max_steps": max_steps,
        "lambda2": lambda2, "eq1_bound": bound, "k": option.k if method == "dco" else None,
    }
