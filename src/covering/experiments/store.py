"""The results store: one directory per run, complete or absent, and one sweep at a time.

    DIR/sweep.json              the spec with its base resolved, and every run id
    DIR/.lock                   held (flock) by the sweep writing DIR; a second one is refused
    DIR/.partial/<run-id>/      a run in progress; it moves to DIR/<run-id>/ when it ends
    DIR/<run-id>/config.json    task, resolved config, seed, axis labels, package version
    DIR/<run-id>/metrics.csv    the task's declared columns, one row per record
    DIR/<run-id>/summary.json   summary metrics; written last, so its presence means complete
    DIR/<run-id>/log.txt        what the task logged
    DIR/<run-id>/traceback.txt  only for a run that raised (it has no summary.json)

A run directory moves into place with one rename, after summary.json is written, so a sweep
killed at any moment leaves finished runs whole and the rest in .partial, which --resume clears
and reruns from the start.
"""

from __future__ import annotations

import contextlib
import datetime
import fcntl
import os
import platform
import shutil
import time
import traceback
from pathlib import Path

from covering import __version__
from covering.blas import VARIABLE as BLAS_VARIABLE
from covering.blas import cpu_model
from covering.config import from_dict
from covering.experiments.registry import RunContext, get_task
from covering.io import (
    CheckpointError,
    atomic_write_csv,
    atomic_write_json,
    atomic_write_text,
    read_json,
)

THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
              "NUMBA_NUM_THREADS": "1"}


class StoreError(ValueError):
    """A results directory that cannot be used as asked; the message says what to do."""


def is_complete(run_dir: Path) -> bool:
    """A run is complete when its summary.json exists and parses (a damaged one is rerun)."""
    try:
        return isinstance(read_json(run_dir / "summary.json"), dict)
    except CheckpointError:
        return False


class ResultsStore:
    def __init__(self, root: str | Path):
        self.root = Path(root)

    @contextlib.contextmanager
    def lock(self):
        """Hold DIR/.lock for the whole sweep; refuse if another process holds it."""
        self.root.mkdir(parents=True, exist_ok=True)
        handle = open(self.root / ".lock", "a+")  # noqa: SIM115 - held for the sweep
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "unknown"
            handle.close()
            raise StoreError(f"{self.root} is being written by another sweep ({holder}); wait "
                             "for it to finish or choose another --out") from None
        try:
            handle.seek(0)
            handle.truncate()
            handle.write(f"pid {os.getpid()} on {platform.node()}\n")
            handle.flush()
            yield self
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()

    def prepare(self, sweep_record: dict, run_ids: list[str], resume: bool) -> list[str]:
        """Check DIR may take this sweep, record it, clear unfinished runs; returns the ids of
        the runs already complete. A spec extended with new points (an added agent, say)
        takes the folder of its earlier self: each earlier run keeps its id, and only the new
        ones run. So does a spec that drops points none of whose runs finished (they move to
        a spec of their own, say): every finished run in DIR must be one of this spec's."""
        record = {**sweep_record, "runs": run_ids}
        path = self.root / "sweep.json"
        done = [r for r in run_ids if is_complete(self.root / r)]
        if path.is_file():
            previous = read_json(path)
            dropped = set(previous.get("runs", [])) - set(run_ids)
            finished_elsewhere = [r for r in dropped if is_complete(self.root / r)]
            if previous.get("name") != record["name"] or finished_elsewhere:
                raise StoreError(f"{self.root} holds results of another sweep "
                                 f"({previous.get('name')!r}, {len(previous.get('runs', []))} "
                                 "runs) or of an edited spec: choose another --out")
            if done and not resume:
                raise StoreError(f"{self.root} already holds {len(done)} finished runs of this "
                                 "sweep: pass --resume to run the rest, or choose another --out")
        elif any(p.is_dir() and not p.name.startswith(".") for p in self.root.iterdir()):
            raise StoreError(f"{self.root} is not empty and holds no sweep.json: choose an "
                             "empty or new --out")
        shutil.rmtree(self.root / ".partial", ignore_errors=True)
        for rid in run_ids:  # failed runs are rerun from the start
            if (self.root / rid).is_dir() and not is_complete(self.root / rid):
                shutil.rmtree(self.root / rid)
        atomic_write_json(path, record)
        return done

    def copy_finished(self, run_ids: list[str], sources: list[Path]) -> list[str]:
        """Copy each of `run_ids` finished in one of `sources` (the first that has it) into
        place, whole, with one rename; returns the ids copied."""
        copied = []
        for run_id in run_ids:
            source = next((d / run_id for d in sources if is_complete(d / run_id)), None)
            if source is None or source.resolve() == (self.root / run_id).resolve():
                continue
            staging = self.partial_dir(run_id)
            shutil.rmtree(staging, ignore_errors=True)
            shutil.copytree(source, staging)
            os.replace(staging, self.root / run_id)
            copied.append(run_id)
        return copied

    def partial_dir(self, run_id: str) -> Path:
        return self.root / ".partial" / run_id

    def finalize(self, run_id: str, error: str | None = None) -> Path:
        """Move a finished (or failed) run into place with one rename. A failed run whose
        worker died before it wrote anything gets a directory holding the error."""
        source, target = self.partial_dir(run_id), self.root / run_id
        if error is not None and not (source / "traceback.txt").is_file():
            atomic_write_text(source / "traceback.txt", error + "\n")
        if not source.is_dir():
            raise StoreError(f"run {run_id} wrote no directory at {source}: with a Ray cluster "
                             "--out must be on a filesystem every node shares")
        if target.exists():
            shutil.rmtree(target)
        os.replace(source, target)
        return target


def _write_metrics(path: Path, columns: tuple[str, ...], rows: list[dict]) -> None:
    atomic_write_csv(path, columns, [[repr(float(row[c])) if isinstance(row[c], float) else row[c]
                                      for c in columns] for row in rows])


def execute_run(task_name: str, config_dict: dict, seed: int, run_id: str, labels: dict,
                run_dir: str, cache_dir: str | None = None) -> dict:
    """Run one task into `run_dir` (a .partial directory) and return a short outcome.

    Runs in a worker (process pool or Ray) or in-process; torch is held to one thread, so
    results do not depend on the backend. Exceptions are kept in traceback.txt, not raised.
    `cache_dir` is the discovery cache the run reads and fills (None: no cache)."""
    import torch

    directory = Path(run_dir)
    directory.mkdir(parents=True, exist_ok=True)
    atomic_write_json(directory / "config.json", {
        "run_id": run_id, "task": task_name, "seed": seed, "labels": labels,
        "config": config_dict, "version": __version__})
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    started = time.perf_counter()
    with open(directory / "log.txt", "w") as log:
        try:
            task = get_task(task_name)
            ctx = RunContext(task.columns, log, directory, cache_dir)
            metrics = task.run(from_dict(task.config, config_dict), seed, ctx)
            if not isinstance(metrics, dict):
                raise TypeError(f"task {task_name} returned {type(metrics).__name__}, not a dict "
                                "of summary metrics")
            seconds = time.perf_counter() - started
            metrics = _plain(metrics)
            timing = {k: metrics.pop(k) for k in task.timing if k in metrics}
            _write_metrics(directory / "metrics.csv", task.columns, ctx.rows)
            atomic_write_json(directory / "summary.json", {
                "run_id": run_id, "seed": seed, "labels": labels, "metrics": metrics,
                "timing": {**timing, "wall_seconds": seconds},
                "finished": datetime.datetime.now().isoformat(timespec="seconds"),
                "host": platform.node(), "cpu": cpu_model(),
                "openblas_coretype": os.environ.get(BLAS_VARIABLE)})
        except Exception as err:  # kept with the run; the sweep goes on
            text = traceback.format_exc()
            log.write(text)
            atomic_write_text(directory / "traceback.txt", text)
            (directory / "summary.json").unlink(missing_ok=True)
            error = f"{type(err).__name__}: {err}".splitlines()[0]
            return {"run_id": run_id, "ok": False, "error": error}
        finally:
            torch.set_num_threads(threads)
    key = metrics.get(task.key) if task.key else None
    return {"run_id": run_id, "ok": True, "key": key, "seconds": seconds}


def _plain(value):
    """numpy scalars and arrays as Python numbers and lists, so any task's summary is JSON."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):  # numpy scalar or array
        return value.tolist()
    return value


ARCHIVED = (".json", ".csv", ".txt")


def archive_runs(root: str | Path, dest: str | Path) -> int:
    """Copy the finished runs of results folder `root` into `dest`, their text files only
    (configs, metrics, summaries, logs: no weights or arrays), with the sweep's sweep.json,
    so that `dest` is a results folder that `covering report` reads and `--resume` extends.
    A run already in `dest` is replaced by its latest copy. Returns the runs copied."""
    root, dest = Path(root), Path(dest)
    if not (root / "sweep.json").is_file():
        raise StoreError(f"{root} holds no sweep.json: give the --out folder of a sweep")
    count = 0
    for run_dir in sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")):
        if not is_complete(run_dir):
            continue
        staging = dest / ".partial" / run_dir.name
        shutil.rmtree(staging, ignore_errors=True)
        for path in run_dir.rglob("*"):
            if path.is_file() and path.suffix in ARCHIVED:
                target = staging / path.relative_to(run_dir)
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(path, target)
        if (dest / run_dir.name).exists():
            shutil.rmtree(dest / run_dir.name)
        os.replace(staging, dest / run_dir.name)
        count += 1
    shutil.rmtree(dest / ".partial", ignore_errors=True)
    shutil.copy2(root / "sweep.json", dest / "sweep.json")
    return count
