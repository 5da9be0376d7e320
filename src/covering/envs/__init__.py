"""Environments: grid worlds, Pinball, the MuJoCo point tasks and three Atari games.

Importing `covering` registers them with Gymnasium under the `covering/` namespace.
"""

from gymnasium.envs.registration import register, registry

from covering.envs.gridmap import GridMap, MapError, bundled_maps, load_map, parse_map

__all__ = ["GridMap", "MapError", "bundled_maps", "load_map", "parse_map", "register_envs"]


def register_envs() -> None:
    """Register `covering/Grid-v0`, the Pinball ids, the point tasks and the Atari games
    (idempotent)."""
    if "covering/Grid-v0" not in registry:
        register(id="covering/Grid-v0", entry_point="covering.envs.grid:GridEnv")
    # Pinball (covering.envs.pinball): the paper's domain, then one id per bundled .cfg file,
    # spelt out here so that `import covering` does not import numba.
    pinball_ids = {
        "covering/Pinball-v0": "pinball_medium_gp1",
        "covering/PinballMediumGp1-v0": "pinball_medium_gp1",
        "covering/PinballMedium-v0": "pinball_medium",
        "covering/PinballSimpleSingle-v0": "pinball_simple_single",
        "covering/PinballHardSingle-v0": "pinball_hard_single",
        "covering/PinballBox-v0": "pinball_box",
        "covering/PinballEmpty-v0": "pinball_empty",
    }
    for env_id, config in pinball_ids.items():
        if env_id not in registry:
            # 1000 steps: the paper's offline trajectories (its online episodes are 500).
            register(id=env_id, entry_point="covering.envs.pinball.env:PinballEnv",
                     vector_entry_point="covering.envs.pinball.vector:PinballVectorEnv",
                     max_episode_steps=1000, kwargs={"config": config})

    # The point tasks (covering.envs.point): 2000 steps, the paper's offline episodes.
    for env_id, task in (("covering/PointMaze-v0", "maze"), ("covering/PointPush-v0", "push"),
                         ("covering/PointFall-v0", "fall")):
        if env_id not in registry:
            register(id=env_id, entry_point="covering.envs.point.env:PointEnv",
                     max_episode_steps=2000, kwargs={"task": task})

    # Atari (covering.envs.atari, needs ale-py): ALE v5 with DQN's preprocessing and the
    # player's position in `info`.
    from covering.envs.atari import GAMES, atari_env_id

    for game in GAMES:
        env_id = atari_env_id(game)
        if env_id not in registry:
            register(id=env_id, entry_point="covering.envs.atari:make_atari",
                     kwargs={"game": game})


register_envs()
