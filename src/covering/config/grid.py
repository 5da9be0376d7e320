"""Grid worlds: sampling, options, discovery, and the runs of the eigen, coverage and cover-time
tasks."""

from __future__ import annotations

from dataclasses import dataclass

from covering.config.fields import (
    ORIENTATIONS,
    arg,
    require,
    require_choice,
    require_percentile,
)
from covering.config.learners import EigenConfig


@dataclass(frozen=True)
class GridSampleConfig:
    """How transitions are sampled on a grid for learning f."""

    transitions: int = arg(50_000, "number of transitions to sample")
    walk_length: int = arg(50, "steps per random walk (each starts in a random free cell)")

    def __post_init__(self):
        require(self.transitions > 0, f"transitions must be positive, got {self.transitions}")
        require(self.walk_length > 0, f"walk_length must be positive, got {self.walk_length}")


@dataclass(frozen=True)
class OptionConfig:
    """How an option is built from f (Algorithm 1)."""

    k: float = arg(30.0, "percentile of f over the dataset's states below which the option "
                         "terminates (0-100)")
    orient: str = arg("away", "sign of f: away puts the termination set away from the "
                              "behaviour's start states (f at the starts above the median), "
                              "toward the opposite, none keeps the sign training gave, "
                              "farthest takes the set the behaviour enters later, distant the "
                              "end of f farther in f from the starts",
                      choices=ORIENTATIONS)
    gamma: float = arg(0.99, "discount of the option policy's Q-learning")
    alpha: float = arg(0.1, "step size of the option policy's tabular Q-learning")
    sweeps: int = arg(30, "passes of off-policy Q-learning over the dataset")

    def __post_init__(self):
        require_percentile(self.k)
        require_choice("orient", self.orient, ORIENTATIONS)
        require(0 <= self.gamma < 1, f"gamma must be in [0, 1), got {self.gamma}")
        require(0 < self.alpha <= 1, f"alpha must be in (0, 1], got {self.alpha}")
        require(self.sweeps > 0, f"sweeps must be positive, got {self.sweeps}")


@dataclass(frozen=True)
class DiscoveryConfig:
    """How the behaviour samples H before each option is built."""

    trajectories: int = arg(20, "trajectories sampled before each option")
    trajectory_length: int = arg(500, "primitive steps per trajectory")
    start: str = arg("fixed", "where trajectories start: fixed (the map's start cell) or "
                              "uniform (a random free cell)", choices=("fixed", "uniform"))
    obs: str = arg("xy", "observation kind f is learned on", choices=("xy", "onehot", "image"))

    def __post_init__(self):
        require(self.trajectories > 0, f"trajectories must be positive, got {self.trajectories}")
        require(self.trajectory_length > 0,
                 f"trajectory_length must be positive, got {self.trajectory_length}")


@dataclass(frozen=True)
class EigenRunConfig:
    """One eigenfunction-quality run: sample walks on a map, learn f, compare it with the exact
    Fiedler vector (the `eigen` task of `covering sweep`, and `covering eigen`)."""

    map: str = arg("GridRoom-16", "a bundled map name or a path to a map file")
    obs: str = arg("xy", "observation kind f is learned on", choices=("xy", "onehot", "image"))
    sample: GridSampleConfig = arg(GridSampleConfig(), "how transitions are sampled")
    eigen: EigenConfig = arg(EigenConfig(), "how f is learned")

    def __post_init__(self):
        require(bool(self.map), "map must name a bundled map or a map file")
        require(self.obs in ("xy", "onehot", "image"),
                 f"obs must be xy, onehot or image, got {self.obs!r}")


@dataclass(frozen=True)
class CoverageRunConfig:
    """One seed of the Figure 4 protocol on a grid (the `coverage` task, `covering coverage`):
    discover options, then compare cells visited by walks without and with them."""

    map: str = arg("fourroom", "a bundled map name or a path to a map file")
    options: int = arg(1, "options to discover")
    steps: int = arg(100, "steps per walk")
    walks: int = arg(10, "walks per measurement")
    discovery: DiscoveryConfig = arg(DiscoveryConfig(), "how the behaviour samples H")
    eigen: EigenConfig = arg(EigenConfig(), "how f is learned")
    option: OptionConfig = arg(OptionConfig(), "how an option is built from f")

    def __post_init__(self):
        require(self.options >= 1, f"options must be at least 1, got {self.options}")
        require(self.steps >= 1 and self.walks >= 2,
                 f"steps must be positive and walks at least 2, got {self.steps}, {self.walks}")


COVER_TIME_METHODS = ("none", "covering", "dco")


@dataclass(frozen=True)
class CoverTimeRunConfig:
    """Cover time of a uniformly random walk over primitives plus the first m options of a
    method, for each m in `options` (the `cover-time` task, `covering cover-time`)."""

    map: str = arg("fourroom", "a bundled map name or a path to a map file")
    method: str = arg("dco", "none, exact tabular covering options, or deep covering options",
                      choices=COVER_TIME_METHODS)
    options: tuple[int, ...] = arg((1, 2, 4), "option counts m to measure (dco: the first m "
                                              "of one discovery run; none: ignored)")
    walks: int = arg(1000, "Monte Carlo walks per measurement")
    max_steps: int = arg(60_000, "step cap per walk; walks that hit it are censored")
    discovery: DiscoveryConfig = arg(DiscoveryConfig(start="uniform"), "dco: how H is sampled")
    eigen: EigenConfig = arg(EigenConfig(), "dco: how f is learned")
    option: OptionConfig = arg(OptionConfig(), "dco: how an option is built from f")

    def __post_init__(self):
        require_choice("method", self.method, COVER_TIME_METHODS)
        require(self.method == "none" or (len(self.options) > 0 and min(self.options) >= 1),
                 f"options must list counts >= 1, got {self.options}")
        require(self.walks >= 2 and self.max_steps >= 1,
                 f"walks must be >= 2 and max_steps >= 1, got {self.walks}, {self.max_steps}")
