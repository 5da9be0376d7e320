"""The Atari games: preprocessing, determinism, and the player's RAM position checked against
the rendered frames."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

pytest.importorskip("ale_py")

from covering.envs.atari import (  # noqa: E402
    GAMES,
    PlayerInfo,
    ale_env,
    amidar_slot,
    game,
    make_atari,
)


def sprite_centres(name: str, steps: int = 300, seed: int = 0):
    """Random play in the raw game (4 frames a step, no sticky actions): per step where the
    player's sprite is on screen, the centre of its bounding box (found by its colour within
    the playing field) and where the RAM says it is."""
    spec = GAMES[name]
    env = ale_env(name, frameskip=4, repeat_action_probability=0.0)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    found, said = [], []
    for _ in range(steps):
        frame, _, terminated, truncated, _ = env.step(int(rng.integers(env.action_space.n)))
        if terminated or truncated:
            frame, _ = env.reset()
        mask = np.all(frame == spec.colour, axis=2)
        mask[:spec.rows[0]] = mask[spec.rows[1]:] = False
        ys, xs = np.nonzero(mask)
        if len(xs):
            found.append(((xs.min() + xs.max()) / 2, (ys.min() + ys.max()) / 2))
            said.append(spec.screen_xy(env.unwrapped.ale.getRAM()))
    env.close()
    return np.array(found), np.array(said)


@pytest.mark.parametrize("name", sorted(GAMES))
def test_ram_position_is_where_the_sprite_is_drawn(name):
    found, said = sprite_centres(name)
    assert len(found) >= 270   # the sprite is on screen in nearly every frame
    error = np.abs(found - said)
    assert np.mean(np.all(error <= 2.5, axis=1)) >= 0.95, np.percentile(error, 95, axis=0)
    # the player moves, so the check sees more than one place
    assert np.ptp(found, axis=0).min() >= 5


def test_amidar_player_slot_is_the_one_without_bit_0x20():
    ram = np.zeros(128, dtype=np.uint8)
    ram[73:80] = 0x20
    ram[73 + 4] = 0x04
    ram[66 + 4], ram[59 + 4] = 100, 50
    assert amidar_slot(ram) == 4
    assert GAMES["amidar"].screen_xy(ram) == (112.0, 60.0)


def test_montezuma_y_counts_up_the_screen():
    ram = np.zeros(128, dtype=np.uint8)
    ram[42], ram[43] = 77, 235
    assert GAMES["montezuma"].screen_xy(ram) == (79.5, 82.5)
    ram[43] = 148
    assert GAMES["montezuma"].screen_xy(ram)[1] == 169.5


@pytest.mark.parametrize("name", sorted(GAMES))
def test_preprocessed_game_passes_check_env(name):
    env = make_atari(name)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # the checker's note that it checks a wrapped env: the wrappers are what is checked
        warnings.filterwarnings("ignore", message=".*different from the unwrapped version")
        check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=0)
    assert obs.shape == (4, 84, 84) and obs.dtype == np.uint8
    assert info["xy"].shape == (2,) and ("room" in info) == (name == "montezuma")
    env.close()


def test_one_seed_gives_one_episode():
    def play(seed):
        env = make_atari("mspacman")
        obs, info = env.reset(seed=seed)
        frames, places = [obs], [info["xy"]]
        for action in np.random.default_rng(3).integers(env.action_space.n, size=40):
            obs, _, _, _, info = env.step(int(action))
            frames.append(obs)
            places.append(info["xy"])
        return np.array(frames), np.array(places)

    first, second, other = play(5), play(5), play(6)
    np.testing.assert_array_equal(first[0], second[0])
    np.testing.assert_array_equal(first[1], second[1])
    assert not np.array_equal(first[0], other[0])


def test_registered_ids_make_the_preprocessed_games():
    import covering  # noqa: F401  (registers the ids)

    env = gym.make("covering/Amidar-v0")
    obs, info = env.reset(seed=0)
    assert obs.shape == (4, 84, 84) and "xy" in info
    env.close()


def test_bad_input_gets_a_one_line_error(tmp_path, monkeypatch):
    with pytest.raises(ValueError, match="unknown game 'pong': choose one of montezuma"):
        game("pong")
    with pytest.raises(ValueError, match="amidar, the games with a RAM position map"):
        PlayerInfo(gym.make("CartPole-v1"), "pong")    # a game whose position is not mapped
    with pytest.raises(ValueError, match="repeat_action_probability must lie in"):
        make_atari("amidar", repeat_action_probability=1.5)
    monkeypatch.setenv("ALE_ROMS_DIR", str(tmp_path))
    with pytest.raises(FileNotFoundError, match="the ROM of Amidar is missing"):
        make_atari("amidar")
