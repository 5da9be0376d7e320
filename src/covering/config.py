"""Frozen configuration dataclasses, one per component; defaults live here and only here.

Every field carries its help text in `metadata["help"]`; the CLI is generated from these
classes (`covering.cliargs`), and the resolved configuration is saved next to every result.
Values are validated on construction, so bad input fails early with a one-line message.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

OBJECTIVES = ("gdo", "ggdo", "allo")


def arg(default, help: str, **kwargs):
    """A dataclass field with its CLI help text."""
    return field(default=default, metadata={"help": help, **kwargs})


class ConfigError(ValueError):
    """A configuration value out of range; the message names the field and the fix."""


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise ConfigError(message)


@dataclass(frozen=True)
class EigenConfig:
    """How f, the Laplacian eigenfunction, is learned from transitions."""

    objective: str = arg("gdo", "objective: gdo (the paper's, errata fixed), ggdo or allo",
                         choices=OBJECTIVES)
    d: int = arg(3, "number of eigenfunctions, the constant one included; gdo with d = 2 is "
                    "the paper's Eq. 5, with d > 2 f is the smoothest learned direction "
                    "(Rayleigh-Ritz), which is robust to a small gap lambda_3 - lambda_2")
    eta: float = arg(2.0, "repulsion weight of gdo/ggdo (the paper's Lagrange multiplier), "
                          "relative to the Rayleigh quotient of f unless eta_scale is fixed")
    eta_scale: str = arg("rayleigh", "rayleigh: eta (and ALLO's barrier) times a running "
                                     "estimate of f's Rayleigh quotient; fixed: as given (the "
                                     "paper: fixed eta = 1)", choices=("rayleigh", "fixed"))
    hidden: tuple[int, ...] = arg((128, 128), "hidden layer widths of the MLP")
    lr: float = arg(2e-3, "Adam learning rate")
    batch_size: int = arg(512, "transitions (and repulsive states) per minibatch")
    train_steps: int = arg(4000, "gradient steps of training")
    pair_discount: float = arg(0.99, "pairs (s_t, s_t+j) with j ~ Geometric(1 - discount); "
                                    "0 uses consecutive transitions only")
    barrier_init: float = arg(2.0, "ALLO: initial barrier coefficient b")
    barrier_lr: float = arg(1.0, "ALLO: barrier growth rate")
    dual_lr: float = arg(0.01, "ALLO: dual-variable ascent rate")
    max_seconds: float = arg(math.inf, "stop training after this many seconds")

    def __post_init__(self):
        _require(self.objective in OBJECTIVES,
                 f"objective must be one of {', '.join(OBJECTIVES)}, got {self.objective!r}")
        _require(self.d >= 2, f"d must be at least 2 (the constant and f), got {self.d}")
        _require(self.eta > 0 and math.isfinite(self.eta),
                 f"eta must be a positive number, got {self.eta}")
        _require(self.eta_scale in ("rayleigh", "fixed"),
                 f"eta_scale must be rayleigh or fixed, got {self.eta_scale!r}")
        _require(len(self.hidden) >= 1 and all(h > 0 for h in self.hidden),
                 f"hidden must list positive layer widths, got {self.hidden}")
        _require(self.lr > 0, f"lr must be positive, got {self.lr}")
        _require(self.batch_size > 0, f"batch_size must be positive, got {self.batch_size}")
        _require(self.train_steps > 0, f"train_steps must be positive, got {self.train_steps}")
        _require(0 <= self.pair_discount < 1,
                 f"pair_discount must be in [0, 1), got {self.pair_discount}")
        _require(self.barrier_init > 0, f"barrier_init must be positive, got {self.barrier_init}")
        _require(self.barrier_lr >= 0 and self.dual_lr >= 0,
                 f"barrier_lr and dual_lr must be >= 0, got {self.barrier_lr}, {self.dual_lr}")
        _require(self.max_seconds > 0, f"max_seconds must be positive, got {self.max_seconds}")


@dataclass(frozen=True)
class GridSampleConfig:
    """How transitions are sampled on a grid for learning f."""

    transitions: int = arg(50_000, "number of transitions to sample")
    walk_length: int = arg(50, "steps per random walk (each starts in a random free cell)")

    def __post_init__(self):
        _require(self.transitions > 0, f"transitions must be positive, got {self.transitions}")
        _require(self.walk_length > 0, f"walk_length must be positive, got {self.walk_length}")


@dataclass(frozen=True)
class OptionConfig:
    """How an option is built from f (Algorithm 1)."""

    k: float = arg(30.0, "percentile of f over the dataset's states below which the option "
                         "terminates (0-100)")
    orient: str = arg("away", "sign of f: away puts the termination set away from the "
                              "behaviour's start states (f at the starts above the median), "
                              "toward the opposite, none keeps the sign training gave",
                      choices=("away", "toward", "none"))
    gamma: float = arg(0.99, "discount of the option policy's Q-learning")
    alpha: float = arg(0.1, "step size of the option policy's tabular Q-learning")
    sweeps: int = arg(30, "passes of off-policy Q-learning over the dataset")

    def __post_init__(self):
        _require(0 <= self.k <= 100 and math.isfinite(self.k),
                 f"percentile k must be in [0, 100], got {self.k}")
        _require(self.orient in ("away", "toward", "none"),
                 f"orient must be away, toward or none, got {self.orient!r}")
        _require(0 <= self.gamma < 1, f"gamma must be in [0, 1), got {self.gamma}")
        _require(0 < self.alpha <= 1, f"alpha must be in (0, 1], got {self.alpha}")
        _require(self.sweeps > 0, f"sweeps must be positive, got {self.sweeps}")


@dataclass(frozen=True)
class DiscoveryConfig:
    """How the behaviour samples H before each option is built."""

    trajectories: int = arg(20, "trajectories sampled before each option")
    trajectory_length: int = arg(500, "primitive steps per trajectory")
    start: str = arg("fixed", "where trajectories start: fixed (the map's start cell) or "
                              "uniform (a random free cell)", choices=("fixed", "uniform"))
    obs: str = arg("xy", "observation kind f is learned on", choices=("xy", "onehot", "image"))

    def __post_init__(self):
        _require(self.trajectories > 0, f"trajectories must be positive, got {self.trajectories}")
        _require(self.trajectory_length > 0,
                 f"trajectory_length must be positive, got {self.trajectory_length}")



def to_dict(config) -> dict:
    """A JSON-ready dict of a config (tuples become lists, inf becomes a string)."""
    out = {}
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if isinstance(value, tuple):
            value = list(value)
        if isinstance(value, float) and math.isinf(value):
            value = "inf"
        out[f.name] = value
    return out


def from_dict(cls, data: dict):
    """Inverse of `to_dict`; unknown keys are an error."""
    names = {f.name: f for f in dataclasses.fields(cls)}
    unknown = set(data) - set(names)
    if unknown:
        raise ConfigError(f"unknown {cls.__name__} fields: {', '.join(sorted(unknown))}")
    kwargs = {}
    for name, value in data.items():
        if isinstance(value, list):
            value = tuple(value)
        if value == "inf":
            value = math.inf
        kwargs[name] = value
    return cls(**kwargs)
