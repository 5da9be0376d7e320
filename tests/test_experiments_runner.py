"""The sweep runner: crash safety with --resume, identical backends, failures, one writer."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from covering.cli import main
from covering.experiments import StoreError, Sweep, expand, load_results, load_sweep, run_sweep
from covering.experiments.report import markdown
from covering.experiments.store import ResultsStore

TINY = {"sample": {"transitions": 1000, "walk_length": 20},
        "eigen": {"train_steps": 40, "batch_size": 32, "hidden": [8]}}


def tiny_sweep(name="tiny", maps=("GridMaze-19", "fourroom"), seeds=(0, 1), steps=40):
    base = {**TINY, "eigen": {**TINY["eigen"], "train_steps": steps}}
    return Sweep(name=name, task="eigen", seeds=seeds, base=base,
                 axes={"map": list(maps), "eigen.objective": ["gdo", "allo"]},
                 report={"compare": "eigen.objective:gdo"})


def snapshot(out: Path) -> dict:
    """Every run's metrics and learning curve: what must not depend on how the sweep ran."""
    results = load_results(out)
    return {r["run_id"]: (r["metrics"], (r["dir"] / "metrics.csv").read_text())
            for r in results.runs}


def report_text(out: Path) -> str:
    return markdown(load_results(out), compare=("eigen.objective", "gdo"), include_timing=False)


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "sweep"
    outcome = run_sweep(tiny_sweep(), out, backend="serial", progress=False)
    assert outcome.failed == {} and len(outcome.finished) == 8
    return out


def test_store_layout(serial_run):
    runs = expand(tiny_sweep())
    for run in runs:
        run_dir = serial_run / run.run_id
        assert {p.name for p in run_dir.iterdir()} == {"config.json", "metrics.csv",
                                                       "summary.json", "log.txt"}
        config = json.loads((run_dir / "config.json").read_text())
        assert config["config"]["eigen"]["train_steps"] == 40 and config["seed"] == run.seed
        rows = (run_dir / "metrics.csv").read_text().splitlines()
        assert rows[0] == "step,loss" and len(rows) == 2   # 40 steps, windows of 100
    assert not (serial_run / ".partial").exists()
    sweep = json.loads((serial_run / "sweep.json").read_text())
    assert sweep["runs"] == [r.run_id for r in runs]


def test_local_backend_matches_serial(serial_run, tmp_path):
    out = tmp_path / "local"
    run_sweep(tiny_sweep(), out, backend="local", workers=2, progress=False)
    assert snapshot(out) == snapshot(serial_run)
    assert report_text(out) == report_text(serial_run)


def test_ray_backend_matches_serial(serial_run, tmp_path):
    pytest.importorskip("ray", reason="ray is not installed: pip install 'covering-options[ray]'")
    out = tmp_path / "ray"
    run_sweep(tiny_sweep(), out, backend="ray", workers=2, progress=False)
    assert snapshot(out) == snapshot(serial_run)


def test_sigkill_then_resume_gives_the_uninterrupted_report(tmp_path):
    sweep = tiny_sweep(name="killed", seeds=(0, 1, 2), steps=600)
    reference = tmp_path / "reference"
    run_sweep(sweep, reference, backend="serial", progress=False)
    spec = tmp_path / "killed.toml"
    spec.write_text('name = "killed"\ntask = "eigen"\nseeds = [0, 1, 2]\n'
                    '[base]\nsample = { transitions = 1000, walk_length = 20 }\n'
                    'eigen = { train_steps = 600, batch_size = 32, hidden = [8] }\n'
                    '[axes]\nmap = ["GridMaze-19", "fourroom"]\n'
                    '"eigen.objective" = ["gdo", "allo"]\n'
                    '[report]\ncompare = "eigen.objective:gdo"\n')
    out = tmp_path / "out"
    command = [sys.executable, "-m", "covering.cli", "sweep", str(spec), "--out", str(out),
               "--backend", "serial", "--no-progress"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        done = [p for p in out.glob("*/summary.json")] if out.exists() else []
        if len(done) >= 2:
            break
        time.sleep(0.02)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    finished_before = len(list(out.glob("*/summary.json")))
    assert 2 <= finished_before < 12, "the sweep must be killed mid-way"
    # every run directory in place is complete; the one in flight stayed in .partial
    assert all((d / "summary.json").is_file() for d in out.iterdir()
               if d.is_dir() and not d.name.startswith(".") )
    with pytest.raises(StoreError, match="pass --resume"):
        run_sweep(sweep, out, backend="serial", progress=False)
    outcome = run_sweep(sweep, out, backend="serial", resume=True, progress=False)
    assert outcome.skipped == finished_before and len(outcome.finished) == 12 - finished_before
    assert report_text(out) == report_text(reference)
    assert snapshot(out) == snapshot(reference)


def test_a_failing_run_is_kept_and_the_sweep_goes_on(tmp_path, capsys):
    out = tmp_path / "fail"
    sweep = tiny_sweep(name="fails", maps=("fourroom", "no-such-map"), seeds=(0,))
    outcome = run_sweep(sweep, out, backend="serial", progress=False)
    assert len(outcome.finished) == 2 and len(outcome.failed) == 2
    for run_id, error in outcome.failed.items():
        assert "no-such-map" in run_id and "no-such-map" in error
        assert "Traceback" in (out / run_id / "traceback.txt").read_text()
        assert not (out / run_id / "summary.json").exists()
    text = markdown(load_results(out), include_timing=False)
    assert "2 of 4 runs complete, 2 failed" in text and "## Failed runs" in text
    # --resume reruns the failed runs (and they fail again, still reported)
    again = run_sweep(sweep, out, backend="serial", resume=True, progress=False)
    assert again.skipped == 2 and set(again.failed) == set(outcome.failed)


def test_one_writer_at_a_time(tmp_path):
    out = tmp_path / "busy"
    with ResultsStore(out).lock(), pytest.raises(StoreError, match="another sweep"):
        run_sweep(tiny_sweep(), out, backend="serial", progress=False)


def test_another_sweep_cannot_write_into_a_results_dir(serial_run):
    with pytest.raises(StoreError, match="another sweep|edited spec"):
        run_sweep(tiny_sweep(seeds=(0,)), serial_run, backend="serial", resume=True,
                  progress=False)


def test_an_extended_spec_keeps_the_runs_there_and_runs_only_the_new_points(tmp_path):
    out = tmp_path / "extended"
    first = run_sweep(tiny_sweep(maps=("fourroom",), seeds=(0,)), out, backend="serial",
                      progress=False)
    before = {rid: (out / rid / "summary.json").read_text() for rid in first.finished}
    wider = tiny_sweep(maps=("fourroom", "GridMaze-19"), seeds=(0,))
    outcome = run_sweep(wider, out, backend="serial", resume=True, progress=False)
    assert outcome.skipped == 2 and len(outcome.finished) == 2
    assert set(outcome.finished).isdisjoint(before)
    assert all((out / rid / "summary.json").read_text() == text for rid, text in before.items())
    assert json.loads((out / "sweep.json").read_text())["runs"] == [
        r.run_id for r in expand(wider)]


def test_an_added_setting_at_its_old_value_keeps_run_ids(monkeypatch):
    from covering.config import ADDED_SETTINGS, settled
    from covering.experiments.spec import run_id

    config = {"eigen": {"objective": "gdo", "lr": 0.001}, "map": "fourroom"}
    before = run_id("eigen", config, 0, {})
    monkeypatch.setitem(ADDED_SETTINGS, "eigen.lr", 0.001)
    assert settled(config) == {"eigen": {"objective": "gdo"}, "map": "fourroom"}
    assert run_id("eigen", config, 0, {}) != before   # the field is left out of the hash
    assert run_id("eigen", config, 0, {}) == run_id(
        "eigen", {"eigen": {"objective": "gdo"}, "map": "fourroom"}, 0, {})
    other = {**config, "eigen": {"objective": "gdo", "lr": 0.01}}
    assert run_id("eigen", other, 0, {}) != run_id("eigen", config, 0, {})


def test_cli_sweep_and_report(tmp_path, capsys):
    spec = tmp_path / "cli.py"
    spec.write_text("from covering.experiments import Sweep\n"
                    "SWEEP = Sweep(name='cli', task='eigen', seeds=(0, 1), base="
                    + repr(TINY) + ", axes={'eigen.objective': ['gdo', 'allo']})\n")
    out = tmp_path / "cli-out"
    assert main(["sweep", str(spec), "--out", str(out), "--backend", "serial",
                 "--no-progress"]) == 0
    assert "4 runs in" in capsys.readouterr().out
    assert main(["report", str(out), "--compare", "eigen.objective:gdo"]) == 0
    text = capsys.readouterr().out
    assert "## cosine" in text and "Welch t-test" in text and "| allo |" in text
    assert (out / "report.md").read_text() == text
    assert (out / "plots" / "loss_vs_step.png").stat().st_size > 1000


@pytest.mark.parametrize("argv, message", [
    (["sweep", "nope.toml", "--out", "x"], "not found"),
    (["report", "."], "holds no sweep.json"),
])
def test_cli_errors_are_one_line(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("covering: error:") and message in err and "\n" not in err


def test_ctrl_c_stops_local_workers_at_once_and_resume_finishes(tmp_path):
    spec = tmp_path / "interrupted.toml"
    spec.write_text('name = "interrupted"\ntask = "eigen"\nseeds = [0, 1]\n'
                    '[base]\nsample = { transitions = 1000, walk_length = 20 }\n'
                    'eigen = { train_steps = 3000, batch_size = 32, hidden = [8] }\n')
    out = tmp_path / "out"
    process = subprocess.Popen(
        [sys.executable, "-m", "covering.cli", "sweep", str(spec), "--out", str(out),
         "--workers", "2", "--no-progress"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list((out / ".partial").glob("*/log.txt")):
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    interrupted = time.monotonic()
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130 and time.monotonic() - interrupted < 10
    assert "interrupted; finished runs are kept" in err.decode()
    assert "Traceback" not in err.decode()
    outcome = run_sweep(load_sweep(spec), out, backend="serial", resume=True,
                        progress=False)
    assert outcome.total == 2 and len(outcome.finished) + outcome.skipped == 2


def test_a_damaged_summary_is_reported_and_rerun(serial_run, tmp_path):
    import shutil

    out = tmp_path / "damaged"
    shutil.copytree(serial_run, out)
    victim = expand(tiny_sweep())[0].run_id
    (out / victim / "summary.json").write_text("{truncated")
    results = load_results(out)
    assert [f["run_id"] for f in results.failed] == [victim]
    assert "damaged" in results.failed[0]["error"]
    outcome = run_sweep(tiny_sweep(), out, backend="serial", resume=True, progress=False)
    assert outcome.finished == [victim] and outcome.skipped == 7
    assert snapshot(out) == snapshot(serial_run)


# --- tasks defined outside the package (module:attribute) -------------------------------------

def _numpy_task(config, seed, ctx):
    import numpy as np

    for step in range(3):
        ctx.record(step=np.int64(step), loss=np.float64(0.5) / (step + 1))
    if config.map == "raise-late":
        return ["not", "a", "dict"]
    return {"cosine": np.float64(0.25), "states": np.int64(7), "curve": np.arange(2)}


def _make_numpy_task():
    from covering.config import EigenRunConfig
    from covering.experiments import Task

    return Task("numpy", EigenRunConfig, _numpy_task, columns=("step", "loss"), key="cosine",
                curves=(("step", "loss"),))


NUMPY_TASK = _make_numpy_task()


def test_numpy_values_and_bad_returns_from_a_users_task(tmp_path):
    sweep = Sweep(name="user", task="test_experiments_runner:NUMPY_TASK", seeds=(0,),
                  axes={"map": ["fine", "raise-late"]})
    outcome = run_sweep(sweep, tmp_path / "user", backend="serial", progress=False)
    assert len(outcome.finished) == 1 and len(outcome.failed) == 1
    (error,) = outcome.failed.values()
    assert "returned list, not a dict" in error
    (run,) = load_results(tmp_path / "user").runs
    assert run["metrics"] == {"cosine": 0.25, "states": 7, "curve": [0, 1]}
    assert (run["dir"] / "metrics.csv").read_text() == (
        "step,loss\n0,0.5\n1,0.25\n2,0.16666666666666666\n")


def test_runs_are_dispatched_in_blocks_of_five_seeds_point_by_point():
    from covering.experiments.runner import dispatch_order

    sweep = tiny_sweep(maps=("fourroom",), seeds=tuple(range(7)))
    order = [(r.labels["eigen.objective"], r.seed) for r in dispatch_order(expand(sweep),
                                                                            sweep.seeds)]
    assert order == ([("gdo", s) for s in range(5)] + [("allo", s) for s in range(5)]
                     + [("gdo", 5), ("gdo", 6), ("allo", 5), ("allo", 6)])


def test_an_archive_keeps_the_text_of_finished_runs_and_resumes(tmp_path, capsys):
    out = tmp_path / "runs"
    run_sweep(tiny_sweep(maps=("fourroom",), seeds=(0,)), out, backend="serial", progress=False)
    some_run = next(p for p in out.iterdir() if p.is_dir() and not p.name.startswith("."))
    (some_run / "weights.safetensors").write_bytes(b"\0" * 64)
    (out / ".partial" / "unfinished").mkdir(parents=True)
    assert main(["archive", str(out), str(tmp_path / "kept")]) == 0
    assert "2 finished runs copied" in capsys.readouterr().out
    kept = tmp_path / "kept"
    assert sorted(p.name for p in kept.iterdir()) == sorted(
        p.name for p in out.iterdir() if not p.name.startswith("."))
    assert not list(kept.rglob("*.safetensors")) and not (kept / ".partial").exists()
    assert snapshot(kept) == snapshot(out) and report_text(kept) == report_text(out)
    # the archive is a results folder: --resume finds every run done, and runs the new ones
    outcome = run_sweep(tiny_sweep(maps=("fourroom",), seeds=(0, 1)), kept, backend="serial",
                        resume=True, progress=False)
    assert outcome.skipped == 2 and len(outcome.finished) == 2


def test_cli_seeds_runs_some_seeds_first_and_the_rest_resume(tmp_path, capsys):
    spec = tmp_path / "tiny.toml"
    spec.write_text('name = "tiny-seeds"\ntask = "eigen"\nseeds = [0, 1]\n'
                    '[base]\nsample = { transitions = 1000, walk_length = 20 }\n'
                    'eigen = { train_steps = 20, batch_size = 32, hidden = [8] }\n'
                    '[axes]\nmap = ["fourroom"]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--seeds", "1", "--backend", "serial",
                 "--no-progress"]) == 0
    assert [r["seed"] for r in load_results(out).runs] == [1]
    capsys.readouterr()
    assert main(["sweep", str(spec), "--out", str(out), "--seeds", "0", "--resume",
                 "--backend", "serial", "--no-progress"]) == 0   # the other part, as a part
    assert "1 runs in" in capsys.readouterr().out
    assert sorted(r["seed"] for r in load_results(out).runs) == [0, 1]
    assert main(["sweep", str(spec), "--out", str(out), "--resume", "--backend", "serial",
                 "--no-progress"]) == 0
    assert "2 already done, 0 finished now" in capsys.readouterr().out
    assert main(["sweep", str(spec), "--out", str(tmp_path / "x"), "--seeds", "7"]) == 2
    assert "--seeds [7] are not among the spec's seeds [0, 1]" in capsys.readouterr().err


def test_a_spec_may_drop_points_that_never_finished(tmp_path):
    out = tmp_path / "narrowed"
    wide = tiny_sweep(maps=("fourroom", "GridMaze-19"), seeds=(0,))
    kept = [r.run_id for r in expand(wide) if r.labels["map"] == "fourroom"]
    # a sweep killed after its fourroom runs: the GridMaze-19 ones never finished
    run_sweep(tiny_sweep(maps=("fourroom",), seeds=(0,)), out, backend="serial", progress=False)
    record = json.loads((out / "sweep.json").read_text())
    record["runs"] = [r.run_id for r in expand(wide)]
    (out / "sweep.json").write_text(json.dumps(record))
    narrow = tiny_sweep(maps=("fourroom",), seeds=(0,))
    outcome = run_sweep(narrow, out, backend="serial", resume=True, progress=False)
    assert outcome.skipped == 2 and json.loads((out / "sweep.json").read_text())["runs"] == kept
    # a finished run outside the spec still refuses it
    with pytest.raises(StoreError, match="edited spec"):
        run_sweep(tiny_sweep(maps=("fourroom",), seeds=(1,)), out, backend="serial",
                  resume=True, progress=False)


def test_reuse_copies_runs_finished_elsewhere_under_the_same_id(tmp_path, capsys):
    first = tmp_path / "first"
    run_sweep(tiny_sweep(name="first", maps=("fourroom",), seeds=(0,)), first, backend="serial",
              progress=False)
    wider = tiny_sweep(name="wider", maps=("fourroom",), seeds=(0, 1))
    out = tmp_path / "wider"
    outcome = run_sweep(wider, out, backend="serial", progress=False, reuse=(first,))
    assert sorted(outcome.reused) == sorted(p.name for p in first.iterdir()
                                            if p.is_dir() and not p.name.startswith("."))
    assert len(outcome.finished) == 2 and outcome.skipped == 0
    kept = {r: v for r, v in snapshot(out).items() if r in outcome.reused}
    assert kept == snapshot(first)
