"""What the benchmarks share: recording results with the command, date and machine.

Sweeps over seeds go through the experiment runner (`covering sweep`), not through here."""

from __future__ import annotations

import datetime
import os
import platform
import sys


def write_results(path: str, **payload) -> None:
    """Write results as JSON with the command, date and machine that produced them."""
    from covering.io import atomic_write_json

    atomic_write_json(path, {
        "command": " ".join(["python", *sys.argv]), "date": datetime.date.today().isoformat(),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                    "python": platform.python_version()},
        **payload})
