"""Frozen configuration dataclasses, one per component; defaults live here and only here.

Every field carries its help text in `metadata["help"]`; the CLI is generated from these
classes (`covering.cliargs`), and the resolved configuration is saved next to every result.
Values are validated on construction, so bad input fails early with a one-line message.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field

OBJECTIVES = ("gdo", "ggdo", "allo")
ORIENTATIONS = ("away", "toward", "none", "farthest")   # covering.options.build_option
# and the one that also needs walks over primitives alone (Pinball discovery samples them)
WALK_ORIENTATIONS = (*ORIENTATIONS, "farthest-primitive")
OPTION_REWARDS = ("goal", "pseudo")   # covering.options.build_option


def arg(default, help: str, **kwargs):
    """A dataclass field with its CLI help text."""
    return field(default=default, metadata={"help": help, **kwargs})


class ConfigError(ValueError):
    """A configuration value out of range; the message names the field and the fix."""


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise ConfigError(message)


def _require_choice(name: str, value, choices) -> None:
    _require(value in choices, f"{name} must be one of {', '.join(choices)}, got {value!r}")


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
        _require_choice("objective", self.objective, OBJECTIVES)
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
                              "toward the opposite, none keeps the sign training gave, "
                              "farthest takes the set the behaviour enters later",
                      choices=ORIENTATIONS)
    gamma: float = arg(0.99, "discount of the option policy's Q-learning")
    alpha: float = arg(0.1, "step size of the option policy's tabular Q-learning")
    sweeps: int = arg(30, "passes of off-policy Q-learning over the dataset")

    def __post_init__(self):
        _require(0 <= self.k <= 100 and math.isfinite(self.k),
                 f"percentile k must be in [0, 100], got {self.k}")
        _require_choice("orient", self.orient, ORIENTATIONS)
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



@dataclass(frozen=True)
class QConfig:
    """Linear Q-learning over a Fourier basis (the paper's Appendix A.1 values)."""

    order: int = arg(3, "order of the Fourier basis ((order + 1)^dim features)")
    alpha: float = arg(0.1, "step size; feature i learns at alpha / ||c_i||")
    gamma: float = arg(0.99, "discount")
    epsilon: float = arg(0.05, "exploration rate of epsilon-greedy")
    normalised: bool = arg(True, "divide each step by max(1, sum_i (alpha_i / alpha) phi_i^2) "
                                 "so an update moves Q(s, a) at most alpha of the way to its "
                                 "target; plain steps diverge with 256 features")

    def __post_init__(self):
        _require(0 <= self.order <= 8, f"Fourier order must be in 0..8, got {self.order}")
        _require(0 < self.alpha <= 1, f"alpha must be in (0, 1], got {self.alpha}")
        _require(0 <= self.gamma < 1, f"gamma must be in [0, 1), got {self.gamma}")
        _require(0 <= self.epsilon <= 1, f"epsilon must be in [0, 1], got {self.epsilon}")


@dataclass(frozen=True)
class DQNConfig:
    """Double DQN (van Hasselt et al. 2016); defaults are the paper's high-level network and
    settings for the point tasks (Appendix A.2): 2 x 400 with batch norm, Adam 1e-4, batch 64,
    a target network that tracks at rate 0.001 per step, epsilon 0.05."""

    hidden: tuple[int, ...] = arg((400, 400), "hidden layer widths of the Q-network")
    batch_norm: bool = arg(True, "batch normalisation before each hidden ReLU")
    lr: float = arg(1e-4, "Adam learning rate")
    batch_size: int = arg(64, "transitions per update")
    tau: float = arg(0.001, "target network update rate per step (1 copies the online net)")
    gamma: float = arg(0.99, "discount")
    epsilon: float = arg(0.05, "exploration rate of epsilon-greedy")
    train_steps: int = arg(20000, "updates of an offline fit (Algorithm 1, line 6)")
    huber: bool = arg(True, "Huber loss on the TD error (squared error when False)")

    def __post_init__(self):
        _require(len(self.hidden) >= 1 and all(h > 0 for h in self.hidden),
                 f"hidden must list positive layer widths, got {self.hidden}")
        _require(self.lr > 0, f"lr must be positive, got {self.lr}")
        _require(self.batch_size > 1, f"batch_size must be at least 2, got {self.batch_size}")
        _require(0 < self.tau <= 1, f"tau must be in (0, 1], got {self.tau}")
        _require(0 <= self.gamma < 1, f"gamma must be in [0, 1), got {self.gamma}")
        _require(0 <= self.epsilon <= 1, f"epsilon must be in [0, 1], got {self.epsilon}")
        _require(self.train_steps > 0, f"train_steps must be positive, got {self.train_steps}")


@dataclass(frozen=True)
class DDPGConfig:
    """DDPG (Lillicrap et al. 2016) for the point tasks' option policies. The paper uses "the
    same hyperparameters as Wu et al. (2019)", whose appendix we could not read; these are a
    proxy from HIRO's configs (`efficient-hrl` base_uvf.gin, train_uvf.gin;
    ../shared/specs/learners.md): actor 2 x 300, critic 300 on the state, the action joined,
    then 300; Adam 1e-4 (actor) and 1e-3 (critic); batch 100; gamma 0.99; tau 0.001;
    Gaussian exploration 0.1 of the action range's half-width (HIRO's Point config)."""

    actor_hidden: tuple[int, ...] = arg((300, 300), "hidden layer widths of the actor")
    critic_hidden: tuple[int, int] = arg((300, 300), "the critic's layer on the state, then "
                                                     "its layer on (that, action)")
    actor_lr: float = arg(1e-4, "Adam learning rate of the actor")
    critic_lr: float = arg(1e-3, "Adam learning rate of the critic")
    batch_size: int = arg(100, "transitions per update")
    gamma: float = arg(0.99, "discount")
    tau: float = arg(0.001, "target networks' update rate per step")
    exploration_noise: float = arg(0.1, "std of the Gaussian exploration noise, as a fraction "
                                        "of the action range's half-width")
    target_noise: float = arg(0.0, "TD3-style target smoothing: std of the noise added to the "
                                   "target action (fraction of the half-width; 0: none)")
    target_noise_clip: float = arg(0.5, "clip of the target noise (fraction of the half-width)")
    train_steps: int = arg(20000, "updates of an offline fit (Algorithm 1, line 6)")

    def __post_init__(self):
        _require(len(self.actor_hidden) >= 1 and all(h > 0 for h in self.actor_hidden),
                 f"actor_hidden must list positive layer widths, got {self.actor_hidden}")
        _require(len(self.critic_hidden) == 2 and all(h > 0 for h in self.critic_hidden),
                 f"critic_hidden must be two positive widths, got {self.critic_hidden}")
        _require(self.actor_lr > 0 and self.critic_lr > 0,
                 f"learning rates must be positive, got {self.actor_lr} and {self.critic_lr}")
        _require(self.batch_size > 1, f"batch_size must be at least 2, got {self.batch_size}")
        _require(0 <= self.gamma < 1, f"gamma must be in [0, 1), got {self.gamma}")
        _require(0 < self.tau <= 1, f"tau must be in (0, 1], got {self.tau}")
        for name in ("exploration_noise", "target_noise", "target_noise_clip"):
            value = getattr(self, name)
            _require(value >= 0 and math.isfinite(value),
                     f"{name} must be a non-negative number, got {value}")
        _require(self.train_steps > 0, f"train_steps must be positive, got {self.train_steps}")


POINT_F_INPUTS = ("without-time", "observation", "position")


@dataclass(frozen=True)
class PointDiscoveryConfig:
    """Offline discovery in the point tasks (the paper's Section 4.1): per option, episodes of
    the uniform random behaviour over primitives and the options so far, f (eta 1 in the
    paper), the termination set at the k-th percentile, and a DDPG option policy."""

    episodes: int = arg(200, "episodes sampled before each option")
    steps: int = arg(2000, "steps per episode")
    k: float = arg(10.0, "percentile of f below which an option terminates (0-100)")
    orient: str = arg("away", "sign of f: away (termination set away from the start), toward, "
                              "none or farthest", choices=ORIENTATIONS)
    option_reward: str = arg("goal", "reward of the option policies: goal (+1 on entering the "
                                     "termination set, terminal there; targets clipped to "
                                     "[0, 1]) or pseudo (the paper's f(s) - f(s'))",
                             choices=OPTION_REWARDS)
    max_option_steps: int = arg(500, "cap on one option run, in primitive steps (0: no cap)")
    f_inputs: str = arg("without-time", "what f is learned over: the observation without its "
                                        "time feature (the default: from a fixed start, time "
                                        "is what a random walk changes most slowly, and a set "
                                        "of late states cannot be reached), the whole "
                                        "observation, or the position (x, y) alone",
                        choices=POINT_F_INPUTS)

    def __post_init__(self):
        _require_choice("f_inputs", self.f_inputs, POINT_F_INPUTS)
        _require(self.episodes > 0 and self.steps > 0,
                 f"episodes and steps must be positive, got {self.episodes} and {self.steps}")
        _require(0 <= self.k <= 100 and math.isfinite(self.k),
                 f"percentile k must be in [0, 100], got {self.k}")
        _require_choice("orient", self.orient, ORIENTATIONS)
        _require_choice("option_reward", self.option_reward, OPTION_REWARDS)
        _require(self.max_option_steps >= 0,
                 f"max_option_steps must be >= 0 (0: no cap), got {self.max_option_steps}")


@dataclass(frozen=True)
class EigenRunConfig:
    """One eigenfunction-quality run: sample walks on a map, learn f, compare it with the exact
    Fiedler vector (the `eigen` task of `covering sweep`, and `covering eigen`)."""

    map: str = arg("GridRoom-16", "a bundled map name or a path to a map file")
    obs: str = arg("xy", "observation kind f is learned on", choices=("xy", "onehot", "image"))
    sample: GridSampleConfig = arg(GridSampleConfig(), "how transitions are sampled")
    eigen: EigenConfig = arg(EigenConfig(), "how f is learned")

    def __post_init__(self):
        _require(bool(self.map), "map must name a bundled map or a map file")
        _require(self.obs in ("xy", "onehot", "image"),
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
        _require(self.options >= 1, f"options must be at least 1, got {self.options}")
        _require(self.steps >= 1 and self.walks >= 2,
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
        _require_choice("method", self.method, COVER_TIME_METHODS)
        _require(self.method == "none" or (len(self.options) > 0 and min(self.options) >= 1),
                 f"options must list counts >= 1, got {self.options}")
        _require(self.walks >= 2 and self.max_steps >= 1,
                 f"walks must be >= 2 and max_steps >= 1, got {self.walks}, {self.max_steps}")


OPTION_LEARNERS = ("fitted-q", "sgd", "cells")
F_INPUTS = {"state": None, "position": (0, 1)}   # -> the observation columns f reads


@dataclass(frozen=True)
class PinballDiscoveryConfig:
    """Offline discovery in Pinball (the paper's Section 4.1 and Appendix A.1)."""

    trajectories: int = arg(100, "trajectories sampled before each option")
    trajectory_length: int = arg(1000, "steps per trajectory")
    k: float = arg(30.0, "percentile of f below which an option terminates (0-100)")
    orient: str = arg("away", "sign of f: away (termination set away from the start), toward, "
                              "none, farthest (the set the behaviour's trajectories enter "
                              "later: away from the start and from earlier options' sets), or "
                              "farthest-primitive (the set that walks over primitives alone "
                              "enter later)",
                      choices=WALK_ORIENTATIONS)
    option_learner: str = arg("fitted-q", "how option policies are learned off-policy: "
                                          "fitted-q (fitted Q-iteration, exact ridge least "
                                          "squares over the Fourier basis), sgd (one-step "
                                          "Q-learning, `passes` sweeps) or cells (Q-iteration "
                                          "over a 20 x 20 x 3 x 3 grid of cells)",
                              choices=OPTION_LEARNERS)
    option_reward: str = arg("goal", "reward of the option policies: goal (+1 on entering the "
                                     "termination set, terminal there) or pseudo (the paper's "
                                     "Algorithm 1 line 6, f(s) - f(s')); see "
                                     "docs/results/option_learner.md", choices=OPTION_REWARDS)
    option_gamma: float = arg(0.99, "discount of the option policies. With the pseudo-reward "
                                    "use 0.9: it telescopes, so its action gap shrinks with "
                                    "1 - gamma (docs/results/option_gamma.md), and fitted-q "
                                    "on it diverges at 0.99")
    ridge: float = arg(1e-3, "fitted-q: ridge of each action's least squares, times its "
                             "sample count")
    passes: int = arg(10, "sgd: passes of off-policy Q-learning over the sampled transitions")
    max_option_steps: int = arg(200, "cap on one option run, in primitive steps, in "
                                     "sampling, in the agent and in Figure 4 (0: no cap)")
    f_inputs: str = arg("state", "what f (and so each termination set) is learned over: state "
                                 "(x, y, xdot, ydot), as the paper, or position (x, y) alone, "
                                 "so a set is a region at any speed "
                                 "(docs/results/later_options.md)", choices=tuple(F_INPUTS))

    def __post_init__(self):
        _require(0 <= self.option_gamma < 1,
                 f"option_gamma must be in [0, 1), got {self.option_gamma}")
        _require(self.trajectories > 0, f"trajectories must be positive, got {self.trajectories}")
        _require(self.trajectory_length > 0,
                 f"trajectory_length must be positive, got {self.trajectory_length}")
        _require(0 <= self.k <= 100 and math.isfinite(self.k),
                 f"percentile k must be in [0, 100], got {self.k}")
        _require_choice("orient", self.orient, WALK_ORIENTATIONS)
        _require_choice("option_learner", self.option_learner, OPTION_LEARNERS)
        _require_choice("option_reward", self.option_reward, OPTION_REWARDS)
        _require(self.ridge > 0 and math.isfinite(self.ridge),
                 f"ridge must be a positive number, got {self.ridge}")
        _require(self.passes > 0, f"passes must be positive, got {self.passes}")
        _require_choice("f_inputs", self.f_inputs, F_INPUTS)
        _require(self.max_option_steps >= 0,
                 f"max_option_steps must be >= 0 (0: no cap), got {self.max_option_steps}")

    @property
    def option_cap(self) -> int | None:
        """The duration cap of an option, None for none."""
        return self.max_option_steps or None

    @property
    def f_columns(self) -> tuple[int, ...] | None:
        """The observation columns f is learned over (None: all of them)."""
        return F_INPUTS[self.f_inputs]


PINBALL_METHODS = ("flat", "base-pretrained", "dco")


def _require_agent_fields(run) -> None:
    """The fields every task with an agent has: method, options, episodes, max_steps."""
    _require_choice("method", run.method, PINBALL_METHODS)
    _require(run.options >= 0, f"options must be >= 0, got {run.options}")
    _require(run.method == "flat" or run.options > 0,
             f"method {run.method} needs options >= 1")
    _require(run.episodes > 0, f"episodes must be positive, got {run.episodes}")
    _require(run.max_steps > 0, f"max_steps must be positive, got {run.max_steps}")


@dataclass(frozen=True)
class PinballRunConfig:
    """One Pinball run: discover options (dco) or pretrain on the reward (base-pretrained),
    then learn the task for `episodes` episodes (the `pinball` task of `covering sweep`)."""

    method: str = arg("dco", "flat (primitives only), base-pretrained (flat, first trained on "
                             "the reward for as many episodes as discovery sampled) or dco",
                      choices=PINBALL_METHODS)
    options: int = arg(3, "options to discover (dco); base-pretrained pretrains for "
                          "options x trajectories episodes")
    env: str = arg("pinball_medium_gp1", "Pinball configuration: bundled name or .cfg path")
    episodes: int = arg(100, "episodes of learning the task")
    max_steps: int = arg(1000, "time limit of an episode (truncation, not termination)")
    discovery: PinballDiscoveryConfig = arg(PinballDiscoveryConfig(), "offline discovery")
    eigen: EigenConfig = arg(EigenConfig(eta=1.0), "how f is learned (the paper: eta = 1)")
    q: QConfig = arg(QConfig(), "Fourier Q-learning of the agent and the option policies")

    def __post_init__(self):
        _require_agent_fields(self)


POINT_TASKS = ("maze", "push", "fall")


@dataclass(frozen=True)
class PointRunConfig:
    """One run of the point tasks offline (the paper's Section 4.1, Figure 3f-h): options
    discovered first (dco), then a double-DQN high level over a fixed set of primitive actions
    plus the options learns the task."""

    task: str = arg("maze", "maze (PointMaze), push (PointPush) or fall (PointFall)",
                    choices=POINT_TASKS)
    method: str = arg("dco", "flat (primitives only), base-pretrained (flat, first trained on "
                             "the task for options x discovery episodes) or dco",
                      choices=PINBALL_METHODS)
    options: int = arg(3, "options to discover (dco); base-pretrained pretrains for "
                          "options x discovery.episodes episodes")
    observe_block: bool = arg(True, "observe the block's (x, y, z) in PointPush and PointFall "
                                    "(PointMaze has none): without it the state of the task, "
                                    "and so f, cannot see whether the block has moved")
    episodes: int = arg(100, "episodes of learning the task")
    max_steps: int = arg(2000, "time limit of an episode (truncation, not termination)")
    discovery: PointDiscoveryConfig = arg(PointDiscoveryConfig(), "offline discovery")
    eigen: EigenConfig = arg(EigenConfig(eta=1.0), "how f is learned (the paper: eta = 1)")
    dqn: DQNConfig = arg(DQNConfig(), "the high level's double DQN (the paper's Appendix A.2)")
    ddpg: DDPGConfig = arg(DDPGConfig(), "the option policies' DDPG (proxy settings)")
    replay: int = arg(200_000, "transitions the high level's replay holds")

    def __post_init__(self):
        _require_choice("task", self.task, POINT_TASKS)
        _require_agent_fields(self)
        _require(self.replay >= self.dqn.batch_size,
                 f"replay must hold at least a minibatch ({self.dqn.batch_size}), got "
                 f"{self.replay}")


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
