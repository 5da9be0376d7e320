"""Discovered options on disk: what `covering discover` writes and the agent loads.

    DIR/options.json                 format, package version, environment, basis, Q config,
                                     and per option its threshold, k and dataset size
    DIR/option-<i>/eigenfunction.*   f, oriented (safetensors weights + JSON)
    DIR/option-<i>/policy.safetensors  the option policy's linear Q weights

Loading checks the format, the package version and the environment, so options are never
silently used where they were not made. Nothing is unpickled.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

import covering
from covering.config import QConfig, from_dict, to_dict
from covering.eigenfunction import Eigenfunction
from covering.features import FourierBasis
from covering.io import CheckpointError, atomic_write_json, load_tensors, read_json, save_tensors
from covering.learners.qlearning import LinearGreedyPolicy, LinearQ
from covering.options import Option, threshold_option

FORMAT = "covering/options-v1"


def save_options(directory: str | Path, found, *, env: str, basis: FourierBasis,
                 q: QConfig, extra: dict | None = None) -> None:
    """Write discovered options (`covering.discovery.DiscoveredOption`s) to `directory`."""
    directory = Path(directory)
    entries = []
    for i, d in enumerate(found):
        d.eigenfunction.save(directory / f"option-{i}")
        save_tensors(directory / f"option-{i}" / "policy.safetensors",
                     {"weights": torch.as_tensor(d.option.policy.q.weights)})
        entries.append({"threshold": d.option.threshold, "k": d.option.k,
                        "inclusive": d.option.inclusive, "data_size": d.data_size,
                        "seconds": d.seconds})
    # options.json last: a directory without it is incomplete and is refused on load
    atomic_write_json(directory / "options.json", {
        "format": FORMAT, "version": covering.__version__, "env": env,
        "basis": basis.to_dict(), "q": to_dict(q), "options": entries, **(extra or {})})


def load_options(directory: str | Path, *, env: str) -> tuple[tuple[Option, ...], dict]:
    """The options saved in `directory` for environment `env`, and their metadata."""
    directory = Path(directory)
    meta = read_json(directory / "options.json")
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise CheckpointError(f"{directory} does not hold options saved by covering ({FORMAT}): "
                              "give the directory `covering discover --out` wrote")
    if meta.get("version") != covering.__version__:
        raise CheckpointError(f"{directory} was written by covering {meta.get('version')}, this "
                              f"is {covering.__version__}: discover the options again")
    if meta.get("env") != env:
        raise CheckpointError(f"{directory} holds options for {meta.get('env')!r}, not {env!r}: "
                              "use options discovered in this environment")
    try:
        basis = FourierBasis.from_dict(meta["basis"])
        q = from_dict(QConfig, meta["q"])
        options = []
        for i, entry in enumerate(meta["options"]):
            f = Eigenfunction.load(directory / f"option-{i}")
            weights = load_tensors(directory / f"option-{i}" / "policy.safetensors")["weights"]
            policy = LinearGreedyPolicy(LinearQ(basis, weights.shape[0], q,
                                                weights.numpy().astype(np.float64)))
            options.append(threshold_option(f, float(entry["threshold"]), policy,
                                            k=float(entry["k"]),
                                            inclusive=bool(entry["inclusive"])))
    except CheckpointError:
        raise
    except (KeyError, TypeError, ValueError) as err:
        raise CheckpointError(f"{directory}/options.json is inconsistent ({err}): the files are "
                              "corrupted; discover the options again") from None
    return tuple(options), meta
