"""Experiments: declarative sweeps over seeds, a crash-safe results store, reports.

    from covering.experiments import Sweep, run_sweep, write_report
    sweep = Sweep(name="eigen-demo", task="eigen", seeds=range(3),
                  axes={"eigen.objective": ["gdo", "allo"]})
    run_sweep(sweep, "runs/eigen-demo", backend="local")
    write_report("runs/eigen-demo", compare="eigen.objective:gdo")

The same through the CLI: `covering sweep SPEC --out DIR`, then `covering report DIR`.
"""

from covering.experiments.registry import RunContext, Task, get_task
from covering.experiments.report import load_results, write_report
from covering.experiments.runner import run_sweep
from covering.experiments.spec import Run, SpecError, Sweep, expand, load_sweep
from covering.experiments.store import StoreError

__all__ = ["Run", "RunContext", "SpecError", "StoreError", "Sweep", "Task", "expand",
           "get_task", "load_results", "load_sweep", "run_sweep", "write_report"]
