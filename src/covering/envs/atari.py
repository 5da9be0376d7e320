"""Atari on ale-py: Montezuma's Revenge, MsPacman and Amidar, preprocessed as DQN has them, with
the player's position read from RAM (the paper's Section 4.3 and Appendix A.3).

`make_atari(game)` builds the ALE v5 game (sticky actions at 0.25, Machado et al. 2018) and the
standard preprocessing: up to 30 no-op starts, each action repeated for 4 frames with the last
two max-pooled, 84 x 84 greyscale, 4 frames stacked, so an observation is uint8 of shape
(4, 84, 84). A life lost does not end the episode. Every `reset` and `step` adds to `info`:

- `xy`: the centre of the player's sprite in the game's own 160 x 210 frame (x to the right, y
  down), which is where the figures draw it;
- `ram_xy`: the RAM bytes it comes from;
- `room`: Montezuma's room number.

The RAM addresses (`../shared/specs/learners.md`) and the offsets from RAM units to pixels were
read off rendered frames: random play, the player's sprite found by its colour, the offsets
the median over frames, and `tests/test_atari.py` checks them the same way. Montezuma's
y runs upward in RAM. Amidar keeps 7 sprite slots and its player is the slot whose type byte
lacks bit 0x20 (OC_Atari), so its slot is found per frame.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np


def montezuma_xy(ram: np.ndarray) -> tuple[int, int]:
    """Panama Joe's x and y bytes: ram[42] and ram[43] (y counts up the screen)."""
    return int(ram[42]), int(ram[43])


def mspacman_xy(ram: np.ndarray) -> tuple[int, int]:
    """Ms. Pac-Man's x and y bytes: ram[10] and ram[16]."""
    return int(ram[10]), int(ram[16])


def amidar_slot(ram: np.ndarray) -> int:
    """Which of Amidar's 7 sprite slots is the player: the one whose type byte ram[73 + i]
    lacks bit 0x20 (the first, should two)."""
    is_player = (np.asarray(ram[73:80]) & 0x20) == 0
    return int(np.argmax(is_player))


def amidar_xy(ram: np.ndarray) -> tuple[int, int]:
    """The player's x and y bytes, ram[66 + i] and ram[59 + i] for its slot i."""
    slot = amidar_slot(ram)
    return int(ram[66 + slot]), int(ram[59 + slot])


@dataclass(frozen=True)
class Game:
    """One game: its ALE and ROM names, how to read the player's RAM position, and the affine
    map from those bytes to the sprite's centre in the 160 x 210 frame,
    (x_scale * x + x_offset, y_scale * y + y_offset). `colour` is the RGB of the player's
    sprite, which the test finds it by, and `rows` the frame rows of the playing field."""

    ale_name: str
    rom: str
    ram_xy: Callable[[np.ndarray], tuple[int, int]]
    x_offset: float
    y_offset: float
    y_scale: float
    colour: tuple[int, int, int]
    rows: tuple[int, int]

    def field_rows(self, height: int = 84) -> slice:
        """The playing field's rows in a frame resized to `height` rows (the score and the
        lives left drawn outside it)."""
        return slice(round(self.rows[0] * height / 210), round(self.rows[1] * height / 210))

    def screen_xy(self, ram: np.ndarray) -> tuple[float, float]:
        """The centre of the player's sprite in the game's frame, in pixels."""
        x, y = self.ram_xy(ram)
        return x + self.x_offset, self.y_scale * y + self.y_offset


GAMES = {
    "montezuma": Game("MontezumaRevenge", "montezuma_revenge", montezuma_xy, 2.5, 317.5, -1.0,
                      (210, 182, 86), (45, 210)),
    "mspacman": Game("MsPacman", "ms_pacman", mspacman_xy, -8.5, 5.5, 1.0,
                     (210, 164, 74), (0, 172)),
    "amidar": Game("Amidar", "amidar", amidar_xy, 12.0, 10.0, 1.0,
                   (252, 252, 84), (0, 172)),
}


def game(name: str) -> Game:
    """The game called `name`, or a one-line error naming the games there are (those whose
    player position covering reads from RAM)."""
    if name not in GAMES:
        raise ValueError(f"unknown game {name!r}: choose one of {', '.join(GAMES)}, the games "
                         "with a RAM position map")
    return GAMES[name]


def atari_env_id(name: str) -> str:
    """The Gymnasium id `make_atari(name)` is registered under, e.g. covering/Amidar-v0."""
    return f"covering/{game(name).ale_name}-v0"


def ale_env(name: str, **kwargs) -> gym.Env:
    """The raw ALE v5 environment of game `name`, with one-line errors where ale-py or the
    game's ROM is missing."""
    spec = game(name)
    try:
        import ale_py
        from ale_py import roms
    except ImportError:
        raise ImportError("Atari needs ale-py: pip install 'covering-options[atari]'") from None
    try:
        rom = roms.get_rom_path(spec.rom)
    except OSError:   # the file is not there, or its hash is not the game's
        rom = None
    if rom is None:
        raise FileNotFoundError(f"the ROM of {spec.ale_name} is missing from ale-py: install "
                                f"ale-py >= 0.9, which ships the ROMs (or point ALE_ROMS_DIR "
                                f"at a folder holding {spec.rom}.bin)")
    gym.register_envs(ale_py)
    return gym.make(f"ALE/{spec.ale_name}-v5", **kwargs)


class PlayerInfo(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Adds the player's position (`xy`, `ram_xy`) and, in Montezuma, the room to `info`, read
    from the emulator's RAM after each reset and step."""

    def __init__(self, env: gym.Env, name: str):
        gym.utils.RecordConstructorArgs.__init__(self, name=name)
        gym.Wrapper.__init__(self, env)
        self.game_name, self.game = name, game(name)

    def player_info(self) -> dict:
        ram = self.env.unwrapped.ale.getRAM()
        info = {"xy": np.array(self.game.screen_xy(ram)),
                "ram_xy": np.array(self.game.ram_xy(ram))}
        if self.game_name == "montezuma":
            info["room"] = int(ram[3])
        return info

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return obs, {**info, **self.player_info()}

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, {**info, **self.player_info()}


def make_atari(game: str, *, frame_stack: int = 4, noop_max: int = 30,
               repeat_action_probability: float = 0.25, max_episode_steps: int | None = None,
               render_mode: str | None = None) -> gym.Env:
    """Game `game` (montezuma, mspacman or amidar) as the module docstring describes. Its
    episodes end at the game's end, or after `max_episode_steps` agent steps (4 frames each)."""
    if frame_stack < 1:
        raise ValueError(f"frame_stack must be at least 1, got {frame_stack}")
    if not 0.0 <= repeat_action_probability <= 1.0:
        raise ValueError(f"repeat_action_probability must lie in [0, 1], got "
                         f"{repeat_action_probability}")
    env = ale_env(game, frameskip=1, repeat_action_probability=repeat_action_probability,
                  render_mode=render_mode)
    env = gym.wrappers.AtariPreprocessing(env, noop_max=noop_max, frame_skip=4, screen_size=84,
                                          grayscale_obs=True, terminal_on_life_loss=False)
    env = gym.wrappers.FrameStackObservation(env, frame_stack)
    if max_episode_steps is not None:
        env = gym.wrappers.TimeLimit(env, max_episode_steps)
    return PlayerInfo(env, game)


def first_frame(game: str, seed: int = 0, wait: int = 250) -> np.ndarray:
    """The game's RGB frame (210, 160, 3) after `wait` frames of no-ops from a reset (Amidar
    draws its board only after a while): the background the figures draw positions over."""
    env = ale_env(game, frameskip=1, repeat_action_probability=0.0)
    try:
        frame, _ = env.reset(seed=seed)
        for _ in range(wait):
            frame, *_ = env.step(0)
        return np.asarray(frame)
    finally:
        env.close()
