"""Safe files: atomic writes (temp file, then rename), JSON metadata, safetensors weights."""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load as load_safetensors_bytes
from safetensors.torch import save as save_safetensors_bytes

_UMASK = os.umask(0)
os.umask(_UMASK)


class CheckpointError(ValueError):
    """A saved file that is missing, corrupted or made for something else."""


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write `data` to `path` so that readers see the old file or the new one, never a part."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the usual permissions
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise



def save_arrays(directory: str | Path, arrays: dict) -> None:
    """Each array as `directory/<name>.npy`, written atomically, without pickles."""
    import io

    import numpy as np

    for name, array in arrays.items():
        buffer = io.BytesIO()
        np.save(buffer, array, allow_pickle=False)
        atomic_write_bytes(Path(directory) / f"{name}.npy", buffer.getvalue())

def load_arrays(directory: str | Path) -> dict:
    """The arrays `save_arrays` wrote to `directory`, by name (never unpickled)."""
    import numpy as np

    directory = Path(directory)
    if not directory.is_dir():
        raise CheckpointError(f"{directory} is missing: run the experiment that writes it first")
    try:
        return {path.stem: np.load(path, allow_pickle=False)
                for path in sorted(directory.glob("*.npy"))}
    except ValueError as err:
        raise CheckpointError(f"{directory} holds an unreadable array ({err}): the files are "
                              "corrupted; run the experiment again") from None


def atomic_write_text(path: str | Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_csv(path: str | Path, columns, rows) -> None:
    """A CSV file of a header row `columns` and `rows`, written atomically."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows(rows)
    atomic_write_text(path, buffer.getvalue())


def atomic_write_json(path: str | Path, obj: Any) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


def read_json(path: str | Path) -> Any:
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path} is missing: save the object first, or check the path")
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise CheckpointError(f"{path} is not valid JSON ({err}): the file is corrupted, "
                              "save it again") from None


def save_tensors(path: str | Path, tensors: dict[str, torch.Tensor]) -> None:
    contiguous = {k: v.detach().cpu().contiguous() for k, v in tensors.items()}
    atomic_write_bytes(path, save_safetensors_bytes(contiguous))


def load_tensors(path: str | Path) -> dict[str, torch.Tensor]:
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path} is missing: save the object first, or check the path")
    try:
        return load_safetensors_bytes(path.read_bytes())
    except (SafetensorError, ValueError, RuntimeError) as err:
        raise CheckpointError(f"{path} is not a valid safetensors file ({err}): the file is "
                              "corrupted, save it again") from None


def read_checkpoint(directory: Path, name: str, fmt: str, what: str,
                    fix: str) -> tuple[dict, dict[str, torch.Tensor]]:
    """The metadata and tensors saved as DIR/NAME.json and DIR/NAME.safetensors, refused with
    a one-line message unless the JSON says format `fmt` (`what` names the object, `fix` says
    what to do)."""
    meta = read_json(directory / f"{name}.json")
    if not isinstance(meta, dict) or meta.get("format") != fmt:
        raise CheckpointError(f"{directory} does not hold {what} saved by covering (format "
                              f"{fmt}); {fix}")
    return meta, load_tensors(directory / f"{name}.safetensors")
