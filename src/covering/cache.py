"""A disk cache of discovered options and their eigenfunctions, shared by runs and sweeps.

dco-1, dco-2 and dco-3 of one seed discover the same first options, and so does every k of
Table 1 up to the learned f. So each is computed once and read back after:

    ROOT/eigenfunctions/<key>/   f as learned (before orientation), `Eigenfunction.save`
    ROOT/options/<key>/          one option with its oriented f, `save_options`
    ROOT/skills/<key>/           DIAYN's skills of one seed, `covering.diayn.Skills.save`
    ROOT/*/<key>/key.json        what the key was made of, for people

A key is the SHA-256 of everything the entry depends on (`entry_key`): the environment, the
sampling, the eigenfunction settings, the seed, the option's index and the key of the option
before it (so a key pins the whole chain of earlier options), and for an option its own
settings, with the package version. An entry appears with one rename of a complete temporary
directory, so a reader never sees half an entry; when two workers (local processes or Ray
tasks) compute one entry at once, the first rename wins and the other's copy is dropped. On
one machine a lock file per key (flock) makes the second worker wait for the first one's entry
instead of computing it again. An entry that fails to load is reported, removed and computed
again.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

import covering
from covering.eigenfunction import Eigenfunction
from covering.io import CheckpointError, atomic_write_json
from covering.options import DiscoveredOption


def entry_key(parts: dict) -> str:
    """A stable key for a JSON-ready dict of what an entry depends on."""
    text = json.dumps({**parts, "version": covering.__version__}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def option_key(parts: dict) -> str:
    """The key of a cached option; discovery chains each option's parts to the one before."""
    return entry_key({"kind": "option", **parts})


class DiscoveryCache:
    """Get-or-compute access to cached eigenfunctions and options under `root`."""

    def __init__(self, root: str | Path, log: Callable[[str], None] | None = None):
        self.root = Path(root)
        self.log = log or (lambda message: None)
        self.hits = 0
        self.misses = 0

    def _path(self, kind: str, key: str) -> Path:
        return self.root / kind / key

    def _publish(self, target: Path, parts: dict, write: Callable[[Path], None]) -> None:
        target.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}."))
        try:
            write(staging)
            atomic_write_json(staging / "key.json", parts)
            try:
                os.rename(staging, target)   # atomic; refused when the entry already exists
            except OSError:
                if not target.is_dir():
                    raise
        finally:
            shutil.rmtree(staging, ignore_errors=True)

    def _load(self, kind: str, key: str, load: Callable[[Path], object], hit: bool = True):
        path = self._path(kind, key)
        if not path.is_dir():
            return None
        try:
            value = load(path)
        except CheckpointError as err:
            self.log(f"cache entry {path} is damaged ({err}); computing it again")
            shutil.rmtree(path, ignore_errors=True)
            return None
        self.hits += int(hit)
        return value

    @contextlib.contextmanager
    def _computing(self, kind: str, key: str):
        """Hold ROOT/kind/.locks/<key> while an entry is computed (a no-op where the
        filesystem has no flock: the atomic rename still keeps entries whole)."""
        folder = self.root / kind / ".locks"
        folder.mkdir(parents=True, exist_ok=True)
        with open(folder / key, "a") as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX)
            except OSError:
                pass
            yield

    def _get(self, kind: str, key: str, parts: dict, load, compute, write):
        cached = self._load(kind, key, load)
        if cached is not None:
            return cached
        with self._computing(kind, key):
            cached = self._load(kind, key, load)   # another worker may have made it meanwhile
            if cached is not None:
                return cached
            self.misses += 1
            value = compute()
            self._publish(self._path(kind, key), parts, lambda path: write(value, path))
        return self._load(kind, key, load, hit=False) or value

    def eigenfunction(self, parts: dict, compute: Callable[[], Eigenfunction]) -> Eigenfunction:
        """The cached f for `parts`, or `compute()`, stored and read back."""
        key = entry_key({"kind": "eigenfunction", **parts})
        return self._get("eigenfunctions", key, parts, Eigenfunction.load, compute,
                         lambda f, path: f.save(path))

    def option(self, parts: dict, env: str, compute: Callable[[], DiscoveredOption],
               save_kwargs: dict) -> DiscoveredOption:
        """The cached option for `parts` (in environment `env`), or `compute()`, stored with
        `save_options(..., **save_kwargs)` (basis, policy) and read back."""
        from covering.saved_options import load_discovered, save_options

        key = option_key(parts)

        def load(path: Path) -> DiscoveredOption:
            return load_discovered(path, env=env)[0][0]

        def write(option: DiscoveredOption, path: Path) -> None:
            save_options(path, [option], env=env, **save_kwargs)

        return self._get("options", key, parts, load, compute, write)

    def skills(self, parts: dict, env: str, compute):
        """The cached DIAYN skills for `parts` (learned in `env`), or `compute()`, stored
        and read back: diayn-1, diayn-2 and diayn-3 of one seed pretrain once."""
        from covering.diayn import Skills

        key = entry_key({"kind": "skills", **parts})
        return self._get("skills", key, parts, lambda path: Skills.load(path, env=env),
                         compute, lambda skills, path: skills.save(path))
