"""Pinball (Konidaris & Barto 2009), the deep covering options paper's main domain.

`config` parses .cfg files, `physics` holds the numba kernels (one ball, N balls), `env` and
`vector` the Gymnasium environments (`covering/Pinball-v0` and one id per bundled file),
`render` the frames. The physics is specified in specs/pinball.md.
"""

from covering.envs.pinball.config import (
    Geometry,
    PinballConfig,
    PinballConfigError,
    bundled_configs,
    load_config,
    parse_config,
)
from covering.envs.pinball.env import REWARD_SCHEMES, PinballEnv, RewardScheme
from covering.envs.pinball.physics import step, step_ball, step_batch
from covering.envs.pinball.vector import PinballVectorEnv

__all__ = ["REWARD_SCHEMES", "Geometry", "PinballConfig", "PinballConfigError", "PinballEnv",
           "PinballVectorEnv", "RewardScheme", "bundled_configs", "load_config", "parse_config",
           "step", "step_ball", "step_batch"]
