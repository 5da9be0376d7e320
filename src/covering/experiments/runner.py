"""`covering sweep`: run every run of a spec on a backend, into a crash-safe results store.

Backends yield each run's outcome as it finishes:
- serial: in this process, one after another (for debugging);
- local: a pool of spawned worker processes, one thread each (default: one per CPU);
- ray: Ray tasks of one CPU each, on a local Ray instance or the cluster at `address`.
Every backend calls the same `execute_run`, so one spec gives the same numbers on each.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

from tqdm import tqdm

from covering.blas import blas_env
from covering.experiments.registry import get_task
from covering.experiments.spec import Run, Sweep, expand, sweep_to_dict
from covering.experiments.store import THREAD_ENV, ResultsStore, execute_run

BACKENDS = ("local", "ray", "serial")


@dataclass(frozen=True)
class SweepOutcome:
    out: Path
    total: int
    skipped: int          # already complete before this call (--resume)
    finished: list[str]   # run ids completed by this call
    failed: dict          # run id -> one-line error
    reused: tuple = ()    # run ids copied, finished, from the folders of `reuse`


def _jobs(runs: list[Run], store: ResultsStore, cache: Path | None) -> list[tuple]:
    return [(r.task, r.config_dict(), r.seed, r.run_id, r.labels, str(store.partial_dir(r.run_id)),
             None if cache is None else str(cache)) for r in runs]


SEED_BLOCK = 5


def dispatch_order(runs: list[Run], seeds) -> list[Run]:
    """Runs in blocks of SEED_BLOCK seeds, each block point by point: a sweep cut short has
    every point for its first seeds (the 5-seed tables), and within a block the runs that
    share discoveries (dco-1, dco-2, dco-3 of one seed) rarely run at the same time."""
    rank = {seed: i for i, seed in enumerate(seeds)}
    return sorted(runs, key=lambda r: rank[r.seed] // SEED_BLOCK)


def default_cache(out: str | Path) -> Path:
    """The discovery cache beside a sweep's results, shared by the sweeps of one folder:
    runs/pinball-offline and runs/pinball-k both use runs/discovery-cache."""
    return Path(out).resolve().parent / "discovery-cache"


def _serial(jobs: list[tuple], workers: int, address: str | None) -> Iterator[dict]:
    for job in jobs:
        yield execute_run(*job)


@contextlib.contextmanager
def _thread_env():
    """One thread per worker for torch, numpy's BLAS and numba, inherited by spawned workers."""
    saved = {k: os.environ.get(k) for k in THREAD_ENV}
    os.environ.update(THREAD_ENV)
    try:
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def _failed(job: tuple, err: BaseException) -> dict:
    return {"run_id": job[3], "ok": False, "error": f"{type(err).__name__}: {err}"}


def _local(jobs: list[tuple], workers: int, address: str | None) -> Iterator[dict]:
    with _thread_env():  # spawned workers start (at submit) with one thread for every library
        pool = ProcessPoolExecutor(workers, mp_context=get_context("spawn"))
        futures = {pool.submit(execute_run, *job): job for job in jobs}
    try:
        for future in as_completed(futures):
            try:
                yield future.result()
            except Exception as err:  # a worker died (killed, out of memory) or could not run
                yield _failed(futures[future], err)
    except BaseException:
        # Ctrl-C or an error in the sweep: stop the workers now instead of letting every
        # queued run finish; their unfinished runs stay in .partial for --resume.
        for process in list(getattr(pool, "_processes", {}).values()):
            process.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def _ray(jobs: list[tuple], workers: int, address: str | None) -> Iterator[dict]:
    try:
        import ray
    except ImportError:
        raise RuntimeError("the ray backend needs Ray: pip install 'covering-options[ray]' "
                           "(or use --backend local)") from None
    started_here = not ray.is_initialized()
    if started_here:
        ray.init(address=address, num_cpus=None if address else workers,
                 include_dashboard=False, log_to_driver=False, configure_logging=False,
                 runtime_env={"env_vars": {**THREAD_ENV, **blas_env()}})
    try:
        remote = ray.remote(num_cpus=1)(execute_run)
        pending = {remote.remote(*job): job for job in jobs}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            job = pending.pop(ready[0])
            try:
                yield ray.get(ready[0])
            except Exception as err:  # a Ray task that failed or could not run
                yield _failed(job, err)
    finally:
        for ref in pending:  # on an interrupt, stop what is still queued on a shared cluster
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
        if started_here:
            ray.shutdown()


_BACKEND_FUNCTIONS = {"serial": _serial, "local": _local, "ray": _ray}


def _line(outcome: dict, key: str) -> str:
    if not outcome["ok"]:
        return f"FAILED {outcome['run_id']}: {outcome['error']}"
    value = outcome.get("key")
    shown = f"{value:.4g}" if isinstance(value, float) else value
    metric = f": {key} {shown}" if key else ""
    return f"done   {outcome['run_id']}{metric} ({outcome['seconds']:.1f} s)"


def run_sweep(sweep: Sweep, out: str | Path, *, backend: str = "local",
              workers: int | None = None, resume: bool = False, address: str | None = None,
              progress: bool = True, cache: str | Path | None | bool = True,
              reuse: tuple = (), seeds: tuple | None = None) -> SweepOutcome:
    """Run every run of `sweep` not yet complete in `out`; failures are kept and listed.
    `seeds` runs only those of the sweep's seeds, the folder still recording the whole sweep,
    so the others can follow in later calls with seeds of their own or none.

    `cache` is the discovery cache's folder: True for `default_cache(out)`, False or None for
    none. With Ray on several nodes it must be on a filesystem they share, like `out`.
    `reuse` names other results folders: a run finished there under the same id (the same
    task, config, seed and labels, so the same numbers) is copied in instead of run."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}: choose {', '.join(BACKENDS)}")
    workers = (os.cpu_count() or 1) if workers is None else workers
    if workers < 1:
        raise ValueError(f"--workers must be at least 1, got {workers}")
    if address is not None and backend != "ray":
        raise ValueError("--address is for --backend ray")
    task = get_task(sweep.task)
    every_run = expand(sweep)
    if seeds is not None:
        unknown = sorted(set(seeds) - set(sweep.seeds))
        if unknown:
            raise ValueError(f"--seeds {unknown} are not among the spec's seeds "
                             f"{list(sweep.seeds)}: choose from those")
    runs = [r for r in every_run if seeds is None or r.seed in seeds]
    cache = default_cache(out) if cache is True else (Path(cache) if cache else None)
    store = ResultsStore(out)
    finished, failed = [], {}
    with store.lock():
        done = set(store.prepare(sweep_to_dict(sweep), [r.run_id for r in every_run], resume))
        done = [r.run_id for r in runs if r.run_id in done]
        reused = store.copy_finished([r.run_id for r in runs if r.run_id not in set(done)],
                                     [Path(d) for d in reuse])
        done = [*done, *reused]
        todo = dispatch_order([r for r in runs if r.run_id not in set(done)], sweep.seeds)
        bar = tqdm(total=len(runs), initial=len(done), unit="run", desc=sweep.name,
                   disable=not progress, dynamic_ncols=True)
        outcomes = _BACKEND_FUNCTIONS[backend](_jobs(todo, store, cache), workers, address)
        for outcome in outcomes:
            store.finalize(outcome["run_id"], error=outcome.get("error"))
            if outcome["ok"]:
                finished.append(outcome["run_id"])
            else:
                failed[outcome["run_id"]] = outcome["error"]
            bar.update(1)
            if progress:
                bar.write(_line(outcome, task.key))
        bar.close()
        with contextlib.suppress(OSError):
            store.partial_dir("x").parent.rmdir()  # empty once every run has moved into place
    return SweepOutcome(Path(out), len(runs), len(done) - len(reused), finished, failed,
                        tuple(reused))
