"""Environments: grid worlds (and, in later issues, Pinball, MuJoCo point tasks, Atari).

Importing `covering` registers them with Gymnasium under the `covering/` namespace.
"""

from gymnasium.envs.registration import register, registry

from covering.envs.gridmap import GridMap, MapError, bundled_maps, load_map, parse_map

__all__ = ["GridMap", "MapError", "bundled_maps", "load_map", "parse_map", "register_envs"]


def register_envs() -> None:
    """Register `covering/Grid-v0` (idempotent)."""
    if "covering/Grid-v0" not in registry:
        register(id="covering/Grid-v0", entry_point="covering.envs.grid:GridEnv")


register_envs()
