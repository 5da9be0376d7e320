"""The grid-world tasks: eigenfunction quality, coverage (Figure 4 on grids) and cover time."""

from __future__ import annotations

from covering.config import CoverageRunConfig, CoverTimeRunConfig, EigenRunConfig
from covering.experiments.registry import RunContext, Task, register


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


register(Task("eigen", EigenRunConfig, eigen_task, columns=("step", "loss"), key="cosine",
              metrics=("cosine", "cosine_v2_v3"), timing=("seconds",),
              curves=(("step", "loss"),)))
register(Task("coverage", CoverageRunConfig, coverage_task, columns=(), key="coverage_gain",
              metrics=("coverage_without", "coverage_with", "coverage_gain")))
register(Task("cover-time", CoverTimeRunConfig, cover_time_task,
              columns=("options", "cover_time_mean", "ci_low", "ci_high", "censored",
                       "lambda2"),
              key=None))
