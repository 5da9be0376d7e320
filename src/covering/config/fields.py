"""The machinery every config shares: fields with help text, one-line validation errors,
dicts in and out (JSON, TOML, the CLI), and the choice sets more than one domain uses."""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import field

# covering.options.build_option
ORIENTATIONS = ("away", "toward", "none", "farthest", "distant", "latest")
# and the one that also needs walks over primitives alone (Pinball discovery samples them)
WALK_ORIENTATIONS = (*ORIENTATIONS, "farthest-primitive")
TRAP_ORIENTATIONS = (*ORIENTATIONS, "latest-untrapped")
"""The orientations of options built where the data's traps are found (the point tasks)."""
BUILD_ORIENTATIONS = tuple(dict.fromkeys((*WALK_ORIENTATIONS, *TRAP_ORIENTATIONS)))
"""Every orientation `covering.options.build_option` takes."""
OPTION_REWARDS = ("goal", "pseudo")   # covering.options.build_option


def arg(default, help: str, **kwargs):
    """A dataclass field with its CLI help text."""
    return field(default=default, metadata={"help": help, **kwargs})


class ConfigError(ValueError):
    """A configuration value out of range; the message names the field and the fix."""


def require(ok: bool, message: str) -> None:
    if not ok:
        raise ConfigError(message)


def require_percentile(k: float) -> None:
    require(0 <= k <= 100 and math.isfinite(k), f"percentile k must be in [0, 100], got {k}")


def require_choice(name: str, value, choices) -> None:
    require(value in choices, f"{name} must be one of {', '.join(choices)}, got {value!r}")


PINBALL_METHODS = ("flat", "base-pretrained", "dco", "dco-online", "diayn")


def require_agent_fields(run) -> None:
    """The fields every task with an agent has: method, options, episodes, max_steps."""
    require_choice("method", run.method, PINBALL_METHODS)
    require(run.options >= 0, f"options must be >= 0, got {run.options}")
    require(run.method == "flat" or run.options > 0,
             f"method {run.method} needs options >= 1")
    require(run.episodes > 0, f"episodes must be positive, got {run.episodes}")
    require(run.max_steps > 0, f"max_steps must be positive, got {run.max_steps}")


def to_dict(config) -> dict:
    """A JSON-ready dict of a config (nested configs become dicts, tuples lists, inf a string)."""
    out = {}
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value):
            value = to_dict(value)
        elif isinstance(value, tuple):
            value = list(value)
        elif isinstance(value, float) and math.isinf(value):
            value = "inf" if value > 0 else "-inf"
        out[f.name] = value
    return out


ADDED_SETTINGS = {"discovery.policy_inputs": "observation", "discovery.action_repeat": 1,
                  "ddpg.success_share": 0.0,
                  "ddpg.success_horizon": 500, "ddpg.return_bound": False, "ddpg.bc_alpha": 0.0,
                  "option_steps": 0, "online.option_interval": 2000, "online.data": "all",
                  "online.keep": "all", "discovery.traps": "kept",
                  "discovery.trap_inputs": "positions", "discovery.trap_clusters": 200,
                  "discovery.trap_tolerance": 0.2, "discovery.trap_dwell": 100,
                  "discovery.initiation": "complement", "discovery.later_k": -1.0,
                  "discovery.later_f_inputs": "same", "discovery.later_orient": "same",
                  "discovery.first_data": "all", "discovery.later_data": "all",
                  "discovery.later_restart": "never",
                  "discovery.first_policy_fits": 1, "discovery.later_ends": "one",
                  "discovery.later_opening": "none", "discovery.later_walk": "options"}
"""Settings added after results made without them existed (run ids, cached options), each by
its dotted path with the value that reproduces those results."""


METHOD_TABLES = {"diayn": ("diayn",)}
"""Tables of a run's config that only some methods read, by the methods: left out of ids and
keys for the others, so that runs made before the table existed keep their ids."""


def settled(data: dict, prefix: str = "") -> dict:
    """`data` (a config as `to_dict` gives it, at dotted path `prefix`) as ids and cache keys
    hold it: each of `ADDED_SETTINGS` left out while it has its old value, so an id or key
    made before the setting existed still matches."""
    kept = {}
    for name, value in data.items():
        path = f"{prefix}{name}"
        if not prefix and name in METHOD_TABLES and data.get("method") not in METHOD_TABLES[name]:
            continue
        if isinstance(value, dict):
            inner = settled(value, f"{path}.")
            if inner or not value:   # a table of added settings alone goes with them
                kept[name] = inner
        elif path not in ADDED_SETTINGS or ADDED_SETTINGS[path] != value:
            kept[name] = value
    return kept


def from_dict(cls, data: dict):
    """Inverse of `to_dict`: nested dicts become nested configs, missing fields keep their
    defaults, ints given for float fields become floats; unknown keys are an error."""
    if not isinstance(data, dict):
        raise ConfigError(f"{cls.__name__} must be given as a table of fields, got {data!r}")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = set(data) - names
    if unknown:
        raise ConfigError(f"unknown {cls.__name__} fields: {', '.join(sorted(unknown))} "
                          f"(known: {', '.join(sorted(names))})")
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, value in data.items():
        kind = hints[name]
        if dataclasses.is_dataclass(kind):
            value = from_dict(kind, value)
        elif isinstance(value, list):
            value = tuple(value)
        elif value in ("inf", "-inf"):
            value = math.inf if value == "inf" else -math.inf
        elif kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        elif kind is int and isinstance(value, float) and value.is_integer():
            value = int(value)
        if kind is bool and not isinstance(value, bool):
            raise ConfigError(f"{cls.__name__}.{name} must be true or false, got {value!r}")
        if kind is int and (isinstance(value, bool) or not isinstance(value, int)):
            raise ConfigError(f"{cls.__name__}.{name} must be an integer, got {value!r}")
        if kind is float and (isinstance(value, bool) or not isinstance(value, float)):
            raise ConfigError(f"{cls.__name__}.{name} must be a number, got {value!r}")
        if kind is str and not isinstance(value, str):
            raise ConfigError(f"{cls.__name__}.{name} must be a string, got {value!r}")
        kwargs[name] = value
    try:
        return cls(**kwargs)
    except TypeError as err:  # a value of the wrong type that validation could not compare
        raise ConfigError(f"{cls.__name__}: {err}") from None


def merge_fields(into: dict, overrides: dict, where: str = "") -> dict:
    """`into` (a `to_dict` result) with nested `overrides` applied; unknown fields fail."""
    out = dict(into)
    for key, value in overrides.items():
        if key not in out:
            raise ConfigError(f"{where + key!r} is not a field (fields there: "
                              f"{', '.join(sorted(out))})")
        out[key] = merge_fields(out[key], value, f"{where}{key}.") \
            if isinstance(value, dict) and isinstance(out[key], dict) else value
    return out


def with_values(config, values: dict):
    """`config` with dotted fields replaced, e.g. {"eigen.objective": "allo", "map": "x"}."""
    data = to_dict(config)
    for path, value in values.items():
        node = data
        parts = path.split(".")
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                raise ConfigError(f"{path!r} is not a field of {type(config).__name__}: "
                                  f"{part!r} is not a nested configuration")
            node = node[part]
        if parts[-1] not in node:
            raise ConfigError(f"{path!r} is not a field of {type(config).__name__} "
                              f"(fields there: {', '.join(sorted(node))})")
        if isinstance(value, dict) and isinstance(node[parts[-1]], dict):
            value = merge_fields(node[parts[-1]], value, f"{path}.")  # keep the fields not named
        node[parts[-1]] = value
    return from_dict(type(config), data)
