"""The scripts in benchmarks/, loaded as modules for the tests that check them."""

import importlib.util
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def load_benchmark(name: str):
    """benchmarks/<name>.py as a module. A script that imports `common` at run time needs
    BENCHMARKS on sys.path, as when it runs as a script (`monkeypatch.syspath_prepend`)."""
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
