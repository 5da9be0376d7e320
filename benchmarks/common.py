"""What every benchmark shares: running jobs in worker processes and recording results."""

from __future__ import annotations

import datetime
import os
import platform
import sys
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

DEFAULT_WORKERS = min(2, os.cpu_count() or 1)


def run_jobs(fn, jobs: list[tuple], workers: int):
    """Yield fn(*job) for each job as it finishes, in worker processes (spawned, so torch and
    numba start clean); each worker should set one thread for torch."""
    from concurrent.futures import as_completed

    with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
        futures = [pool.submit(fn, *job) for job in jobs]
        for future in as_completed(futures):
            yield future.result()


def write_results(path: str, **payload) -> None:
    """Write results as JSON with the command, date and machine that produced them."""
    from covering.io import atomic_write_json

    atomic_write_json(path, {
        "command": " ".join(["python", *sys.argv]), "date": datetime.date.today().isoformat(),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                    "python": platform.python_version()},
        **payload})
