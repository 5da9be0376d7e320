"""Discovered options on disk: what `covering discover` writes and the agent loads.

    DIR/options.json                 format, package version, environment, basis, how the
                                     policies were learned (learner, reward, discount), and per
                                     option its threshold, k, duration cap and dataset size
    DIR/option-<i>/eigenfunction.*   f, oriented (safetensors weights + JSON)
    DIR/option-<i>/policy.safetensors  the option policy: linear Q weights, the Q table of a
                                     grid of cells, a DDPG actor, a double DQN's Q-network,
                                     or the Q-network over f's conv trunk of an option
                                     learned from images (`policy_kind`)
    DIR/option-<i>/avoid.safetensors   where the option does not start beyond its termination
                                     set, where it has such a region: the data's traps
                                     (`covering.traps.TrapRegion`)

Loading checks the format, the package version and the environment, so options are never
silently used where they were not made. Nothing is unpickled.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

import covering
from covering.config import DDPGConfig, DQNConfig, QConfig, from_dict, to_dict
from covering.eigenfunction import Eigenfunction
from covering.features import FourierBasis
from covering.io import CheckpointError, atomic_write_json, load_tensors, read_json, save_tensors
from covering.learners.aggregated_q import CellGreedyPolicy, GridCells
from covering.learners.ddpg import DDPG, ActorPolicy
from covering.learners.dqn import DoubleDQN, NetworkGreedyPolicy
from covering.learners.qlearning import LinearGreedyPolicy, LinearQ
from covering.options import DiscoveredOption, threshold_option
from covering.traps import TrapRegion

FORMAT = "covering/options-v2"


def save_options(directory: str | Path, found, *, env: str, basis: FourierBasis | None,
                 policy: dict, extra: dict | None = None) -> None:
    """Write discovered options (`covering.options.DiscoveredOption`s) to `directory`.

    `policy` says how the option policies were learned (learner, reward, gamma, ...): the
    options' own settings, not the agent's. `basis` is the linear policies' Fourier basis
    (None where the policies need none: cells, DDPG actors)."""
    directory = Path(directory)
    entries = []
    for i, d in enumerate(found):
        d.eigenfunction.save(directory / f"option-{i}")
        kind, tensors, described = policy_tensors(d.option.policy)
        save_tensors(directory / f"option-{i}" / "policy.safetensors", tensors)
        entry = {"threshold": d.option.threshold, "k": d.option.k,
                 "inclusive": d.option.inclusive, "max_steps": d.option.max_steps,
                 "data_size": d.data_size, "seconds": d.seconds,
                 "policy_kind": kind, **described}
        if d.option.avoid is not None:
            entry["avoid"] = save_region(directory / f"option-{i}" / "avoid.safetensors",
                                         d.option.avoid)
        entries.append(entry)
    # options.json last: a directory without it is incomplete and is refused on load
    atomic_write_json(directory / "options.json", {
        "format": FORMAT, "version": covering.__version__, "env": env,
        "basis": None if basis is None else basis.to_dict(), "policy": dict(policy),
        "options": entries, **(extra or {})})


def save_region(path: Path, region) -> dict:
    """Write a `TrapRegion` (an option's `avoid`) as tensors; returns what else rebuilds it."""
    if not isinstance(region, TrapRegion):
        raise ValueError(f"an option's avoid region saves only as a TrapRegion, got "
                         f"{type(region).__name__}: build it with covering.traps")
    save_tensors(path, {"mean": torch.as_tensor(region.mean),
                        "scale": torch.as_tensor(region.scale),
                        "centres": torch.as_tensor(region.centres),
                        "trapped": torch.as_tensor(region.trapped, dtype=torch.uint8)})
    return {"kind": "traps",
            "columns": None if region.columns is None else list(region.columns)}


def load_region(path: Path, entry: dict) -> TrapRegion:
    """The `TrapRegion` `save_region` wrote."""
    if entry.get("kind") != "traps":
        raise ValueError(f"unknown avoid region kind {entry.get('kind')!r}")
    tensors = load_tensors(path)
    columns = entry.get("columns")
    return TrapRegion(tensors["mean"].numpy().astype(np.float64),
                      tensors["scale"].numpy().astype(np.float64),
                      tensors["centres"].numpy().astype(np.float64),
                      tensors["trapped"].numpy().astype(bool),
                      None if columns is None else tuple(map(int, columns)))


def policy_tensors(policy) -> tuple[str, dict[str, torch.Tensor], dict]:
    """An option policy as its kind, its tensors and what else rebuilds it (JSON)."""
    from covering.atari_discovery import TrunkPolicy

    if isinstance(policy, TrunkPolicy):   # the trunk is f's, saved beside it
        dqn = policy.head.dqn
        return "trunk-dqn", dict(dqn.online.state_dict()), {
            "dqn": to_dict(dqn.config), "features": dqn.obs_dim, "n_actions": dqn.n_actions}
    if isinstance(policy, NetworkGreedyPolicy):
        dqn = policy.dqn
        return "dqn", dict(dqn.online.state_dict()), {
            "dqn": to_dict(dqn.config), "obs_dim": dqn.obs_dim, "n_actions": dqn.n_actions}
    if isinstance(policy, ActorPolicy):
        ddpg = policy.ddpg
        low, high = (b.tolist() for b in ddpg.action_bounds)
        return "ddpg-actor", dict(ddpg.actor.state_dict()), {
            "ddpg": to_dict(ddpg.config), "obs_dim": ddpg.obs_dim, "action_low": low,
            "action_high": high,
            "columns": None if policy.columns is None else list(policy.columns)}
    if isinstance(policy, CellGreedyPolicy):
        cells = policy.cells
        return "cells", {"q": torch.as_tensor(policy.q)}, {
            "cells": {"low": list(cells.low), "high": list(cells.high), "bins": list(cells.bins)}}
    return "linear", {"weights": torch.as_tensor(policy.q.weights)}, {}


def load_policy(entry: dict, tensors: dict[str, torch.Tensor], basis: FourierBasis | None,
                gamma: float, f: Eigenfunction | None = None):
    """The policy `policy_tensors` wrote (options saved before kinds existed are linear), for
    the option whose eigenfunction is `f`."""
    kind = entry.get("policy_kind", "linear")
    if kind in ("dqn", "trunk-dqn"):
        width = int(entry["features" if kind == "trunk-dqn" else "obs_dim"])
        dqn = DoubleDQN(width, int(entry["n_actions"]), from_dict(DQNConfig, entry["dqn"]),
                        obs_low=np.zeros(width), obs_high=np.ones(width),
                        generator=torch.Generator().manual_seed(0))
        try:
            dqn.online.load_state_dict(tensors)
        except RuntimeError as err:
            raise ValueError(str(err).splitlines()[0]) from None
        if kind == "dqn":
            return NetworkGreedyPolicy(dqn)
        if f is None:
            raise ValueError("an image option's policy runs over f's conv trunk: give its f")
        from covering.atari_discovery import Trunk, TrunkPolicy

        return TrunkPolicy(Trunk(f), NetworkGreedyPolicy(dqn))
    if kind == "ddpg-actor":
        dim = int(entry["obs_dim"])
        ddpg = DDPG(-np.ones(dim), np.ones(dim), np.asarray(entry["action_low"]),
                    np.asarray(entry["action_high"]), from_dict(DDPGConfig, entry["ddpg"]),
                    generator=torch.Generator().manual_seed(0))
        try:
            ddpg.actor.load_state_dict(tensors)
        except RuntimeError as err:
            raise ValueError(str(err).splitlines()[0]) from None
        columns = entry.get("columns")
        return ActorPolicy(ddpg, columns=None if columns is None else tuple(map(int, columns)))
    if kind == "cells":
        cells = entry["cells"]
        return CellGreedyPolicy(GridCells(tuple(cells["low"]), tuple(cells["high"]),
                                          tuple(int(b) for b in cells["bins"])),
                                tensors["q"].numpy().astype(np.float64))
    if basis is None:
        raise ValueError("a linear option policy needs the basis, and options.json has none")
    weights = tensors["weights"]
    return LinearGreedyPolicy(LinearQ(basis, weights.shape[0], QConfig(order=basis.order,
                                                                       gamma=gamma),
                                      weights.numpy().astype(np.float64)))


def load_options(directory: str | Path, *, env) -> tuple:
    """The options saved in `directory`, for environment `env` (its name or id, or the
    environment itself), ready for `covering.OptionsWrapper` or an agent. The metadata comes
    with `load_discovered`."""
    found, _ = load_discovered(directory, env=env)
    return tuple(d.option for d in found)


def saved_env_name(env) -> str:
    """The name options saved for `env` carry: `env` itself where it is a name or id;
    otherwise the environment's own (`options_name`: Pinball's configuration, the point
    task) or its registered id."""
    if isinstance(env, str):
        return env
    inner = getattr(env, "unwrapped", env)
    if hasattr(inner, "options_name"):
        return inner.options_name
    spec = getattr(env, "spec", None)
    if spec is None:
        raise ValueError(f"{env!r} has no registered id to match saved options with: make it "
                         "with gymnasium.make, or pass env= the id its options were saved for")
    return spec.id


def load_discovered(directory: str | Path, *, env: str) -> tuple[list[DiscoveredOption], dict]:
    """The `DiscoveredOption`s saved in `directory` (options with their f), and the metadata;
    `env` as for `load_options`."""
    directory = Path(directory)
    env = saved_env_name(env)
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
        basis = None if meta["basis"] is None else FourierBasis.from_dict(meta["basis"])
        gamma = float(meta["policy"]["gamma"])
        found = []
        for i, entry in enumerate(meta["options"]):
            f = Eigenfunction.load(directory / f"option-{i}")
            policy = load_policy(entry, load_tensors(directory / f"option-{i}" /
                                                     "policy.safetensors"), basis, gamma, f=f)
            cap = entry["max_steps"]
            avoid = entry.get("avoid")
            if avoid is not None:
                avoid = load_region(directory / f"option-{i}" / "avoid.safetensors", avoid)
            option = threshold_option(f, float(entry["threshold"]), policy,
                                      k=float(entry["k"]), inclusive=bool(entry["inclusive"]),
                                      max_steps=None if cap is None else int(cap), avoid=avoid)
            found.append(DiscoveredOption(option, f, int(entry["data_size"]),
                                          float(entry["seconds"])))
    except CheckpointError:
        raise
    except (KeyError, TypeError, ValueError) as err:
        raise CheckpointError(f"{directory}/options.json is inconsistent ({err}): the files are "
                              "corrupted; discover the options again") from None
    return found, meta
