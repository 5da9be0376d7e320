"""Frozen configuration dataclasses, one per component; defaults live here and only here.

Every field carries its help text in `metadata["help"]`; the CLI is generated from these
classes (`covering.cliargs`), and the resolved configuration is saved next to every result.
Values are validated on construction, so bad input fails early with a one-line message.

    fields     the machinery: `arg`, `ConfigError`, dicts in and out, shared choice sets
    learners   the eigenfunction, Fourier Q-learning, double DQN, DDPG
    diayn      DIAYN's pretraining and its SAC skill learner
    grid       grid worlds: sampling, options, discovery, the eigen/coverage/cover-time runs
    pinball    Pinball discovery and runs
    point      the MuJoCo point tasks' discovery and runs

Everything is imported from `covering.config` itself.
"""

from covering.config.diayn import POINT_DIAYN, DIAYNConfig, SACConfig
from covering.config.fields import (
    ADDED_SETTINGS,
    BUILD_ORIENTATIONS,
    OPTION_REWARDS,
    ORIENTATIONS,
    PINBALL_METHODS,
    TRAP_ORIENTATIONS,
    WALK_ORIENTATIONS,
    ConfigError,
    arg,
    from_dict,
    merge_fields,
    settled,
    to_dict,
    with_values,
)
from covering.config.grid import (
    COVER_TIME_METHODS,
    CoverageRunConfig,
    CoverTimeRunConfig,
    DiscoveryConfig,
    EigenRunConfig,
    GridSampleConfig,
    OptionConfig,
)
from covering.config.learners import OBJECTIVES, DDPGConfig, DQNConfig, EigenConfig, QConfig
from covering.config.online import ONLINE_DATA, ONLINE_KEEP, OnlineConfig
from covering.config.pinball import (
    F_INPUTS,
    OPTION_LEARNERS,
    PinballDiscoveryConfig,
    PinballRunConfig,
)
from covering.config.point import (
    POINT_F_INPUTS,
    POINT_TASKS,
    PointDiscoveryConfig,
    PointRunConfig,
)

__all__ = [
    "ADDED_SETTINGS", "BUILD_ORIENTATIONS", "COVER_TIME_METHODS", "F_INPUTS", "OBJECTIVES",
    "ONLINE_DATA", "ONLINE_KEEP",
    "OPTION_LEARNERS", "OPTION_REWARDS", "ORIENTATIONS", "PINBALL_METHODS", "POINT_DIAYN",
    "POINT_F_INPUTS", "POINT_TASKS", "TRAP_ORIENTATIONS", "WALK_ORIENTATIONS", "ConfigError",
    "CoverTimeRunConfig",
    "CoverageRunConfig", "DDPGConfig", "DIAYNConfig", "DQNConfig", "DiscoveryConfig",
    "EigenConfig", "EigenRunConfig", "GridSampleConfig", "OnlineConfig", "OptionConfig",
    "PinballDiscoveryConfig", "PinballRunConfig", "PointDiscoveryConfig", "PointRunConfig",
    "QConfig", "SACConfig", "arg", "from_dict", "merge_fields", "settled", "to_dict",
    "with_values",
]
